#include "calibration/sphere_detection.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <Eigen/Dense>
#include <Eigen/Geometry>

#include "core/error.hpp"
#include "rectify/rectify_image.hpp"

namespace btfkit::calibration {
using Eigen::Vector2d;
using Eigen::Vector3d;

namespace {

std::string num(double v, const char* fmt = "%.2f") {
  char buf[32];
  std::snprintf(buf, sizeof buf, fmt, v);
  return buf;
}

float lum(const Image& im, int x, int y) { return rectify::luminance_at(im, size_t(y) * size_t(im.width) + size_t(x)); }

// The element at fraction q of the sorted values (q = 0.5: the median); reorders `v`, which must
// not be empty.
template <class T>
T quantile(std::vector<T>& v, double q) {
  const auto k = v.begin() + long(std::min(v.size() - 1, size_t(q * double(v.size()))));
  std::nth_element(v.begin(), k, v.end());
  return *k;
}

// Bilinear sample of a 1-channel image; NaN outside.
double sample(const Image& im, double x, double y) {
  if (!(x >= 0 && y >= 0 && x < im.width - 1 && y < im.height - 1)) return NAN;
  const int x0 = int(x), y0 = int(y);
  const double tx = x - x0, ty = y - y0;
  return (1 - tx) * (1 - ty) * im.at(x0, y0) + tx * (1 - ty) * im.at(x0 + 1, y0) + (1 - tx) * ty * im.at(x0, y0 + 1) +
         tx * ty * im.at(x0 + 1, y0 + 1);
}

// The sphere's image: its centre's projection and apparent radius (a circle: good to a few percent
// off the axis, enough to search and to bound profiles; the fit itself uses exact tangent rays).
struct Disc {
  Vector2d centre;
  double radius;
};
std::optional<Disc> disc_of(const CameraModel& cam, const CameraPose& pose, const Sphere& s) {
  const Vector3d c = pose.R * s.centre + pose.t;
  if (!(c.z() > s.radius)) return std::nullopt;
  const Vector2d px = cam.project(c);
  const double r = 0.5 * (cam.fx + cam.fy) * s.radius / std::sqrt(c.squaredNorm() - s.radius * s.radius);
  return Disc{px, r};
}

Ray pixel_ray(const CameraModel& cam, const CameraPose& pose, const Vector2d& px) {
  return {pose.centre(), (pose.R.transpose() * cam.unproject(px)).normalized()};
}

double distance_to_line(const Vector3d& p, const Ray& r) {
  const Vector3d w = p - r.origin;
  return (w - w.dot(r.dir) * r.dir).norm();
}

}  // namespace

void SphereSearchOptions::validate() const {
  if (!(radius_mm > 0)) throw Error("spheres: radius_mm must be positive");
  if (count < 1 || count > 16) throw Error("spheres: count must be 1..16");
  if (!centres_mm.empty() && int(centres_mm.size()) != count)
    throw Error("spheres: " + std::to_string(centres_mm.size()) + " centres given for " + std::to_string(count) + " spheres");
  if (!(search_step_mm > 0)) throw Error("spheres: search_step_mm must be positive");
  if (profiles < 12) throw Error("spheres: at least 12 silhouette profiles");
  if (median_photos < 1) throw Error("spheres: median_photos must be at least 1");
}

Image median_luminance(const std::vector<const Image*>& photos, int median_photos) {
  if (photos.empty()) throw Error("spheres: no photos");
  std::vector<const Image*> use;
  const size_t n = std::min(photos.size(), size_t(median_photos));
  for (size_t k = 0; k < n; ++k) use.push_back(photos[k * photos.size() / n]);
  const int w = use[0]->width, h = use[0]->height;
  for (const Image* p : use)
    if (p->width != w || p->height != h) throw Error("spheres: the photos differ in size");
  Image out(w, h, 1);
  std::vector<float> v(use.size());
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      for (size_t k = 0; k < use.size(); ++k) v[k] = lum(*use[k], x, y);
      out.at(x, y) = quantile(v, 0.5);
    }
  return out;
}

namespace {

// One sphere from its coarse position: its silhouette in the median, the centre whose tangent rays
// the edge points are. Throws Error (starting with "spheres: `which`") when that fails.
SphereFit fit_sphere(const Image& median, const CameraModel& cam, const CameraPose& pose, const Sphere& start,
                     bool given, const SphereSearchOptions& o, const std::string& which) {
  const double R = o.radius_mm;
  Sphere s = start;
  SphereFit fit;
  for (int round = 0; round < 3; ++round) {
    const auto d = disc_of(cam, pose, s);
    if (!d) throw Error("spheres: " + which + " is behind the camera");
    // Edge points along radial profiles: where the profile first leaves the sphere's own dark
    // level, located at the level halfway to what lies outside, read 3 px past that first rise
    // where the blurred edge has risen fully (at 2 px it had not, and the spheres came out 0.1 mm
    // too far). A symmetric blur puts the outline at that level, whatever is outside: the board's
    // white, a tag's black ink, the table.
    std::vector<Ray> edges;
    int off = 0;
    std::vector<float> interior_values;
    for (int y = int(d->centre.y() - 0.6 * d->radius); y <= int(d->centre.y() + 0.6 * d->radius); y += 2)
      for (int x = int(d->centre.x() - 0.6 * d->radius); x <= int(d->centre.x() + 0.6 * d->radius); x += 2)
        if (x >= 0 && y >= 0 && x < median.width && y < median.height && (Vector2d(x, y) - d->centre).norm() < 0.6 * d->radius)
          interior_values.push_back(median.at(x, y));
    if (interior_values.empty()) throw Error("spheres: " + which + " is outside the photo");
    const double interior = quantile(interior_values, 0.5);
    // The first round searches widely (the coarse centre is a grid point), later ones near the outline.
    const double lo = round == 0 ? 0.6 : 0.85, hi = round == 0 ? 1.4 : 1.15;
    const double profile_step = 0.25, outside_px = 3;
    for (int p = 0; p < o.profiles; ++p) {
      const double a = 2 * M_PI * p / o.profiles;
      const Vector2d u(std::cos(a), std::sin(a));
      std::vector<double> ts, vs;
      bool leaves = false;
      for (double t = lo * d->radius; t <= hi * d->radius + outside_px; t += profile_step) {
        const Vector2d q = d->centre + t * u;
        const double v = sample(median, q.x(), q.y());
        if (std::isnan(v)) {
          leaves = true;
          break;
        }
        ts.push_back(t);
        vs.push_back(v);
      }
      if (leaves) {
        ++off;
        continue;
      }
      // First sample clearly above the sphere's level (twice it, and a percent of the board's).
      const size_t ahead = size_t(outside_px / profile_step);
      size_t i = 0;
      while (i + ahead < vs.size() && !(vs[i] > 2 * interior + 0.01 * std::max(vs[i + ahead], 1e-6))) ++i;
      if (i + ahead >= vs.size() || i == 0) continue;
      const double outside = vs[i + ahead];
      if (!(outside > 2.5 * interior)) continue;  // too little contrast to place an outline
      const double mid = 0.5 * (interior + outside);
      size_t j = i > ahead ? i - ahead : 0;
      while (j + 1 < i + ahead && !(vs[j + 1] >= mid)) ++j;
      if (!(vs[j] < mid && vs[j + 1] >= mid)) continue;
      const double t = ts[j] + profile_step * (mid - vs[j]) / (vs[j + 1] - vs[j]);
      const Vector2d e = d->centre + t * u;
      edges.push_back(pixel_ray(cam, pose, e));
    }
    if (off > o.profiles / 4)
      throw Error("spheres: " + which + " is partly outside the photo (" + std::to_string(off) + " of " +
                  std::to_string(o.profiles) + " silhouette profiles leave it)");
    if (int(edges.size()) < o.profiles / 2)
      throw Error("spheres: " + which + ": too few silhouette edge points (" + std::to_string(edges.size()) + " of " +
                  std::to_string(o.profiles) + " profiles find an outline near where a sphere of radius " + num(R) +
                  " mm would have it: is radius_mm right?)");
    // The centre whose tangent rays the edges are: distance(centre, ray) = R, Gauss-Newton.
    std::vector<char> use(edges.size(), 1);
    auto solve = [&] {
      for (int it = 0; it < 20; ++it) {
        Eigen::MatrixXd J(edges.size(), 3);
        Eigen::VectorXd r(edges.size());
        for (size_t e = 0; e < edges.size(); ++e) {
          const Vector3d w = s.centre - edges[e].origin;
          const Vector3d perp = w - w.dot(edges[e].dir) * edges[e].dir;
          const double dist = perp.norm();
          r[Eigen::Index(e)] = use[e] ? dist - R : 0;
          J.row(Eigen::Index(e)) = use[e] ? Eigen::RowVector3d((perp / std::max(dist, 1e-12)).transpose())
                                          : Eigen::RowVector3d::Zero();
        }
        const Vector3d step = (J.transpose() * J + 1e-9 * Eigen::Matrix3d::Identity()).ldlt().solve(-J.transpose() * r);
        s.centre += step;
        if (step.norm() < 1e-7) break;
      }
    };
    // Residuals in pixels (mm at the sphere's depth times the focal length over the depth); edge
    // points beyond 3 robust sigmas (a tag's edge next to the sphere) are dropped and it is solved again.
    auto residuals_px = [&] {
      const double px_per_mm = 0.5 * (cam.fx + cam.fy) / (pose.R * s.centre + pose.t).z();
      std::vector<double> res;
      for (const Ray& e : edges) res.push_back(std::abs(distance_to_line(s.centre, e) - R) * px_per_mm);
      return res;
    };
    solve();
    std::vector<double> res = residuals_px();
    for (int pass = 0; pass < 3; ++pass) {  // reject on the current fit's residuals, solve again
      std::vector<double> kept;
      for (size_t e = 0; e < edges.size(); ++e)
        if (use[e]) kept.push_back(res[e]);
      const double limit = std::max(3 * 1.4826 * quantile(kept, 0.5), 0.3);
      for (size_t e = 0; e < edges.size(); ++e) use[e] = res[e] <= limit;
      solve();
      res = residuals_px();
    }
    double sq = 0;
    int n = 0;
    for (size_t e = 0; e < edges.size(); ++e)
      if (use[e]) sq += res[e] * res[e], ++n;
    fit.silhouette_rms_px = std::sqrt(sq / std::max(n, 1));
    fit.edge_points = n;
  }
  if (fit.silhouette_rms_px > 1.5)
    throw Error("spheres: " + which + "'s silhouette fits no sphere of radius " + num(R) + " mm (residual " +
                num(fit.silhouette_rms_px) + " px): is something else dark beside it?");
  // A sphere lies on the board or near it (a given centre: near that): a silhouette whose sphere of
  // this radius would sink into the board, or float well above it, says another radius. (The
  // silhouette fixes the sphere's angular size: a smaller radius brings it nearer the camera.)
  if (s.centre.z() < R - std::max(1.0, 0.1 * R))
    throw Error("spheres: " + which + " with radius " + num(R) + " mm would sink " + num(R - s.centre.z()) +
                " mm into the board: the silhouette says another radius (check radius_mm)");
  if (!given && s.centre.z() > 1.5 * R)
    throw Error("spheres: " + which + " with radius " + num(R) + " mm would float " + num(s.centre.z() - R) +
                " mm above the board: the silhouette says another radius (check radius_mm; a sphere on a stand "
                "needs its centre given)");
  if (given && (s.centre - start.centre).norm() > 0.5 * R)
    throw Error("spheres: " + which + " with radius " + num(R) + " mm is " + num((s.centre - start.centre).norm()) +
                " mm from its given centre: the silhouette says another radius, or another centre");
  fit.sphere = s;
  return fit;
}

}  // namespace

std::vector<SphereFit> find_spheres(const Image& median, const CameraModel& cam, const CameraPose& pose,
                                    const Board& board, const SphereSearchOptions& o, std::vector<std::string>* left_out) {
  if (median.channels != 1) throw Error("spheres: the median image must be one channel (median_luminance)");
  o.validate();
  const double R = o.radius_mm;
  std::vector<Sphere> start;
  if (!o.centres_mm.empty()) {
    for (const auto& c : o.centres_mm) start.push_back({c, R});
  } else {
    // Coarse: spheres resting on the board (centre at z = R), outside the sample window, where the
    // projected disc is darkest against the ring around it.
    // Over the part of the plane z = R the photo sees (its corners' rays meet it).
    double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
    for (const Vector2d& corner : {Vector2d(0, 0), Vector2d(cam.width - 1, 0), Vector2d(0, cam.height - 1),
                                   Vector2d(cam.width - 1, cam.height - 1)}) {
      const Ray ray = pixel_ray(cam, pose, corner);
      if (!(ray.dir.z() < 0)) throw Error("spheres: the camera does not look down at the board");
      const Vector3d p = ray.origin + (R - ray.origin.z()) / ray.dir.z() * ray.dir;
      x0 = std::min(x0, p.x()), x1 = std::max(x1, p.x()), y0 = std::min(y0, p.y()), y1 = std::max(y1, p.y());
    }
    struct Candidate {
      double score;
      Vector3d centre;
    };
    std::vector<Candidate> candidates;
    for (double y = y0; y <= y1; y += o.search_step_mm)
      for (double x = x0; x <= x1; x += o.search_step_mm) {
        const RectMm& s = board.sample;
        if (x + R > s.x0 && x - R < s.x1 && y + R > s.y0 && y - R < s.y1) continue;  // over the window
        const auto d = disc_of(cam, pose, {{x, y, R}, R});
        if (!d || d->radius < 3) continue;
        double inside = 0, ring = 0;
        int ni = 0, nr = 0;
        bool off = false;
        for (int k = 0; k < 24 && !off; ++k) {
          const double a = 2 * M_PI * k / 24;
          const Vector2d u(std::cos(a), std::sin(a));
          for (double f : {0.35, 0.7}) {
            const double v = sample(median, d->centre.x() + f * d->radius * u.x(), d->centre.y() + f * d->radius * u.y());
            if (std::isnan(v)) off = true;
            inside += v, ++ni;
          }
          const double v = sample(median, d->centre.x() + 1.45 * d->radius * u.x(), d->centre.y() + 1.45 * d->radius * u.y());
          if (std::isnan(v)) off = true;
          ring += v, ++nr;
        }
        if (off) continue;
        inside /= ni, ring /= nr;
        if (ring > 0) candidates.push_back({inside / ring, {x, y, R}});
      }
    std::sort(candidates.begin(), candidates.end(), [](const auto& a, const auto& b) { return a.score < b.score; });
    for (const auto& c : candidates) {
      if (int(start.size()) == o.count) break;
      if (c.score > 0.6) break;  // not markedly darker than around it: not a sphere
      bool apart = true;
      for (const auto& s : start) apart = apart && (s.centre - c.centre).norm() > 2.2 * R;
      if (apart) start.push_back({c.centre, R});
    }
    if (int(start.size()) < o.count) {
      const std::string what = "spheres: found " + std::to_string(start.size()) + " of " + std::to_string(o.count) +
                               " spheres (dark discs of radius " + num(R) +
                               " mm on the board, outside the sample window, wholly in the photo)";
      if (!left_out) throw Error(what);
      left_out->push_back(what);
    }
  }

  std::vector<SphereFit> out;
  for (size_t k = 0; k < start.size(); ++k) {
    try {
      out.push_back(fit_sphere(median, cam, pose, start[k], !o.centres_mm.empty(), o, "sphere " + std::to_string(k)));
    } catch (const Error& e) {
      if (!left_out) throw;
      left_out->push_back(e.what());
    }
  }
  return out;
}


double disc_contrast(const Image& image, const CameraModel& cam, const CameraPose& pose, const Sphere& s) {
  const auto d = disc_of(cam, pose, s);
  if (!d) return NAN;
  std::vector<float> disc, ring;
  const double outer = 1.6 * d->radius;
  for (int y = int(std::floor(d->centre.y() - outer)); y <= int(std::ceil(d->centre.y() + outer)); ++y)
    for (int x = int(std::floor(d->centre.x() - outer)); x <= int(std::ceil(d->centre.x() + outer)); ++x) {
      const double r = (Vector2d(x, y) - d->centre).norm();
      const bool in_disc = r < 0.6 * d->radius, in_ring = r > 1.3 * d->radius && r < outer;
      if (!in_disc && !in_ring) continue;
      if (x < 0 || y < 0 || x >= image.width || y >= image.height) return NAN;
      (in_disc ? disc : ring).push_back(lum(image, x, y));
    }
  if (disc.empty() || ring.empty()) return NAN;
  // 90th percentiles: the board's white around the sphere (however dim the light, and wherever
  // tags' ink or shadows cover much of the ring), and in the disc, the sphere's reflection of the
  // room (a few pixels of highlight stay below it) or, where it was taken away, the board's white.
  const double ring_level = quantile(ring, 0.9);
  return ring_level > 0 ? quantile(disc, 0.9) / ring_level : NAN;
}

double lit_level(const Image& im) {
  std::vector<float> v;
  for (int y = 0; y < im.height; y += 4)
    for (int x = 0; x < im.width; x += 4) v.push_back(lum(im, x, y));
  return v.empty() ? 0 : quantile(v, 0.9);
}

Highlight find_highlight(const Image& photo, const CameraModel& cam, const CameraPose& pose, const Sphere& s,
                         const HighlightOptions& o) {
  Highlight h;
  const auto d = disc_of(cam, pose, s);
  if (!d) {
    h.note = "the sphere is behind the camera";
    return h;
  }
  const double r = 0.95 * d->radius;
  const int x0 = std::max(0, int(std::floor(d->centre.x() - r))), x1 = std::min(photo.width - 1, int(std::ceil(d->centre.x() + r)));
  const int y0 = std::max(0, int(std::floor(d->centre.y() - r))), y1 = std::min(photo.height - 1, int(std::ceil(d->centre.y() + r)));
  if (x1 <= x0 || y1 <= y0) {
    h.note = "the sphere is outside the photo";
    return h;
  }
  const int W = x1 - x0 + 1, H = y1 - y0 + 1;
  std::vector<float> L(size_t(W) * size_t(H), NAN);
  std::vector<float> inside;
  float peak = 0;
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) {
      if ((Vector2d(x, y) - d->centre).norm() > r) continue;
      const float v = lum(photo, x, y);
      L[size_t(y - y0) * size_t(W) + size_t(x - x0)] = v;
      inside.push_back(v);
      peak = std::max(peak, v);
    }
  const float median = quantile(inside, 0.5);
  if (!(peak >= o.min_contrast * std::max(median, 1e-6f))) {
    h.note = "no highlight (the brightest pixel is " + num(peak / std::max(median, 1e-6f), "%.1f") +
             " x the sphere's median, below " + num(o.min_contrast, "%.0f") + ")";
    return h;
  }
  const float level = float(o.level) * peak;
  std::vector<int> label(L.size(), 0);
  struct Blob {
    double sw = 0, sx = 0, sy = 0;
    int pixels = 0;
  };
  std::vector<Blob> blobs;
  for (size_t start = 0; start < L.size(); ++start) {
    if (label[start] || !(L[start] >= level)) continue;
    blobs.push_back({});
    Blob& b = blobs.back();
    std::vector<size_t> stack{start};
    label[start] = int(blobs.size());
    while (!stack.empty()) {
      const size_t k = stack.back();
      stack.pop_back();
      const int x = int(k % size_t(W)), y = int(k / size_t(W));
      const double w = L[k];
      b.sw += w, b.sx += w * (x + x0), b.sy += w * (y + y0), ++b.pixels;
      const int nx[4] = {x - 1, x + 1, x, x}, ny[4] = {y, y, y - 1, y + 1};
      for (int q = 0; q < 4; ++q) {
        if (nx[q] < 0 || ny[q] < 0 || nx[q] >= W || ny[q] >= H) continue;
        const size_t m = size_t(ny[q]) * size_t(W) + size_t(nx[q]);
        if (!label[m] && L[m] >= level) label[m] = int(blobs.size()), stack.push_back(m);
      }
    }
  }
  std::sort(blobs.begin(), blobs.end(), [](const Blob& a, const Blob& b) { return a.pixels > b.pixels; });
  for (const auto& b : blobs) h.blobs += b.pixels >= o.min_pixels;
  if (blobs.empty() || blobs[0].pixels < o.min_pixels) {
    h.note = "no highlight (fewer than " + std::to_string(o.min_pixels) + " bright pixels)";
    return h;
  }
  h.found = true;
  h.pixels = blobs[0].pixels;
  h.pixel = {blobs[0].sx / blobs[0].sw, blobs[0].sy / blobs[0].sw};
  if (o.refine) {
    // The blob is a pixel or two across, often clipped: its centroid moves by whole pixels as its
    // edge pixels cross the level. A window around it holds the whole highlight with its blur and
    // bloom; the centroid of what rises above the disc's median there is the light's centre of mass.
    const double w = std::max(4.0, 2 * std::sqrt(h.pixels / M_PI) + 3);
    for (int pass = 0; pass < 3; ++pass) {
      double sw = 0, sx = 0, sy = 0;
      for (int y = std::max(y0, int(std::floor(h.pixel.y() - w))); y <= std::min(y1, int(std::ceil(h.pixel.y() + w))); ++y)
        for (int x = std::max(x0, int(std::floor(h.pixel.x() - w))); x <= std::min(x1, int(std::ceil(h.pixel.x() + w))); ++x) {
          const float v = L[size_t(y - y0) * size_t(W) + size_t(x - x0)];
          if (std::isnan(v) || (Vector2d(x, y) - h.pixel).norm() > w) continue;
          const double e = std::max(0.0, double(v) - median);
          sw += e, sx += e * x, sy += e * y;
        }
      if (!(sw > 0)) break;
      h.pixel = {sx / sw, sy / sw};
    }
  }
  if (h.blobs > 1) h.note = std::to_string(h.blobs) + " highlights on the sphere: the largest used";
  return h;
}

}  // namespace btfkit::calibration
