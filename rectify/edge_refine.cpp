#include "rectify/edge_refine.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Dense>

#include "core/statistics.hpp"
#include "rectify/homography.hpp"
#include "rectify/lens_fold.hpp"
#include "rectify/luminance.hpp"

namespace btfkit::rectify {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

// Bilinear luminance (Rec. 709) of a linear photo.
float sample(const Image& g, double x, double y) {
  const int i = int(std::floor(x)), j = int(std::floor(y));
  const float tx = float(x - i), ty = float(y - j);
  const size_t k = size_t(j) * size_t(g.width) + size_t(i);
  return (luminance_at(g, k) * (1 - tx) + luminance_at(g, k + 1) * tx) * (1 - ty) +
         (luminance_at(g, k + size_t(g.width)) * (1 - tx) + luminance_at(g, k + size_t(g.width) + 1) * tx) * ty;
}

// Homography from tag coordinates ((-1,1), (1,1), (1,-1), (-1,-1)) to the four corners.
Eigen::Matrix3d square_to_quad(const std::array<Vector2d, 4>& c) {
  static const std::vector<Vector2d> tag = {{-1, 1}, {1, 1}, {1, -1}, {-1, -1}};
  return homography_dlt(tag, std::vector<Vector2d>(c.begin(), c.end()));
}

Vector2d apply(const Eigen::Matrix3d& H, const Vector2d& p) { return apply_homography(H, p); }

// Fits v(s) = a + b L((s - e) / w), L the logistic function, to a profile across an edge
// (Gauss-Newton on a, b, e, w); returns e, the edge position along the profile, if the fit is
// sound. Any symmetric edge model locates a symmetrically blurred step without bias; the
// logistic costs one exp per sample.
std::optional<double> fit_edge(const std::vector<double>& s, const std::vector<double>& v, double range) {
  const size_t n = s.size();
  double a = v.front(), b = v.back() - v.front(), e = 0, w = 0.5;
  // A flat profile, relative to its level: a merged HDR photo's values are radiance per microsecond.
  if (!(std::abs(b) > 1e-6 * std::max(std::abs(v.front()), std::abs(v.back())))) return std::nullopt;
  // Start where the profile crosses half way, with the width its steepest step implies (the
  // logistic's slope at its centre is b / 4w): Gauss-Newton then takes about three iterations.
  double steepest = 0;
  for (size_t k = 0; k + 1 < n; ++k) {
    const double rise = (v[k + 1] - v[k]) / (s[k + 1] - s[k]) / b;  // positive along the step
    if (rise > steepest) {
      steepest = rise;
      const double f = (a + 0.5 * b - v[k]) / (v[k + 1] - v[k]);
      e = s[k] + std::clamp(f, 0.0, 1.0) * (s[k + 1] - s[k]);
    }
  }
  if (steepest > 0) w = std::clamp(0.25 / steepest, 0.1, range);
  for (int it = 0; it < 8; ++it) {
    // The normal equations summed by hand: the 10 distinct entries of J^T J (Eigen's generic
    // rank update of a 4 x 4 was a third of the whole refinement's time).
    double A[4][4] = {}, g[4] = {};
    const double inv_w = 1 / w;
    for (size_t k = 0; k < n; ++k) {
      const double z = (s[k] - e) * inv_w;
      const double l = 1 / (1 + std::exp(-z));
      const double dl = l * (1 - l);
      const double r = a + b * l - v[k];
      const double de = -b * dl * inv_w;
      const double J[4] = {1, l, de, de * z};
      for (int i = 0; i < 4; ++i) {
        g[i] += J[i] * r;
        for (int j = 0; j <= i; ++j) A[i][j] += J[i] * J[j];
      }
    }
    Eigen::Matrix4d JtJ;
    Eigen::Vector4d Jtr;
    for (int i = 0; i < 4; ++i) {
      Jtr(i) = g[i];
      for (int j = 0; j <= i; ++j) JtJ(i, j) = JtJ(j, i) = A[i][j];
    }
    JtJ.diagonal() *= 1.0 + 1e-6;
    const Eigen::Vector4d step = JtJ.ldlt().solve(-Jtr);
    if (!step.allFinite()) return std::nullopt;
    a += step(0), b += step(1), e += step(2), w += step(3);
    w = std::clamp(w, 0.1, range);
    // Gauss-Newton converges quadratically here: after a step under 1e-3 px what is left is
    // about 1e-6 px, far below the scatter of edge points.
    if (std::abs(step(2)) < 1e-3) break;
  }
  if (!std::isfinite(e) || std::abs(e) > 0.5 * range) return std::nullopt;
  return e;
}

struct Line {  // n . p = d, |n| = 1
  Vector2d n;
  double d;
};

// Total least squares line through points.
Line tls_line(const std::vector<Vector2d>& pts) {
  Vector2d mean = Vector2d::Zero();
  for (const auto& p : pts) mean += p;
  mean /= double(pts.size());
  Eigen::Matrix2d C = Eigen::Matrix2d::Zero();
  for (const auto& p : pts) C += (p - mean) * (p - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(C);
  const Vector2d n = es.eigenvectors().col(0);
  return {n, n.dot(mean)};
}

// The line through `pts` after one pass of outlier rejection at 3 robust sigmas; `kept` receives
// the indices of the points it was fitted to, `rms` their RMS distance from it.
std::optional<Line> fit_line(const std::vector<Vector2d>& pts, std::vector<size_t>& kept, double& rms) {
  kept.resize(pts.size());
  for (size_t k = 0; k < pts.size(); ++k) kept[k] = k;
  for (int pass = 0; pass < 2; ++pass) {
    if (kept.size() < 5) return std::nullopt;
    std::vector<Vector2d> used;
    for (size_t k : kept) used.push_back(pts[k]);
    const Line line = tls_line(used);
    std::vector<double> dist;
    double sq = 0;
    for (const auto& p : used) dist.push_back(std::abs(line.n.dot(p) - line.d)), sq += dist.back() * dist.back();
    rms = std::sqrt(sq / double(dist.size()));
    if (pass == 1) return line;
    const double limit = std::max(3 * 1.4826 * upper_median(dist), 0.02);
    std::vector<size_t> inliers;
    for (size_t k = 0; k < kept.size(); ++k)
      if (dist[k] <= limit) inliers.push_back(kept[k]);
    kept.swap(inliers);
  }
  return std::nullopt;
}

std::optional<Vector2d> intersect(const Line& a, const Line& b) {
  Eigen::Matrix2d M;
  M << a.n.transpose(), b.n.transpose();
  if (std::abs(M.determinant()) < 1e-9) return std::nullopt;
  return M.inverse() * Eigen::Vector2d(a.d, b.d);
}

}  // namespace

Vector2d undistort_pixel(const CameraModel* camera, const Vector2d& px) {
  if (!camera || camera->distortion.is_zero()) return px;
  return camera->pixel_from_normalized(camera->undistort(camera->normalized_from_pixel(px)));
}

Vector2d distort_pixel(const CameraModel* camera, const Vector2d& px) {
  if (!camera || camera->distortion.is_zero()) return px;
  return camera->pixel_from_normalized(camera->distort(camera->normalized_from_pixel(px)));
}

std::optional<RefinedTag> refine_tag_corners(const Image& grey, const std::array<Vector2d, 4>& start,
                                             int width_at_border, const CameraModel* camera,
                                             const EdgeRefineOptions& o) {
  static const double tag[4][2] = {{-1, 1}, {1, 1}, {1, -1}, {-1, -1}};
  std::array<Vector2d, 4> corners = start;
  RefinedTag out;
  std::vector<double> s, v;  // one profile: positions along the normal, values
  const double fold = fold_radius(camera);
  for (int iteration = 0; iteration < o.iterations; ++iteration) {
    const Eigen::Matrix3d H = square_to_quad(corners);
    const bool last = iteration + 1 == o.iterations;  // edge shifts are measured on the final edges
    std::array<Line, 4> lines, shifted_lines;
    out.edge_points = 0;
    double rms_sum = 0;
    for (int e = 0; e < 4; ++e) {
      const Vector2d t0(tag[e][0], tag[e][1]), t1(tag[(e + 1) % 4][0], tag[(e + 1) % 4][1]);
      const Vector2d mid = 0.5 * (t0 + t1);  // also the outward normal in tag coordinates
      std::vector<Vector2d> edge_points, shifted_points;  // the latter 1 px further out
      Vector2d previous_px(NAN, NAN);                     // the last edge point, distorted
      // Earlier passes only bring the profiles onto the edges: a third of the points does that.
      const int points = last ? o.points_per_edge : std::max(8, o.points_per_edge / 3);
      for (int k = 0; k < points; ++k) {
        const double f = o.edge_margin + (1 - 2 * o.edge_margin) * (k + 0.5) / points;
        const Vector2d q = t0 + f * (t1 - t0);
        const Vector2d p = apply(H, q);
        // One cell outwards: the black border is one cell wide inside, the white one outside.
        const Vector2d p_out = apply(H, q + mid * (2.0 / width_at_border));
        const Vector2d tangent = (apply(H, q + 0.01 * (t1 - t0)) - p).normalized();
        Vector2d n(-tangent.y(), tangent.x());
        if (n.dot(p_out - p) < 0) n = -n;
        const double cell = std::abs(n.dot(p_out - p));
        const double range = std::min(0.45 * cell, o.max_profile_px);
        if (range < 1.0) continue;  // too small to measure reliably
        // Where along the normal is the edge? The corners may come from a decimated image and
        // be a pixel or two off, more than a profile's half-length on a foreshortened tag. Within
        // one cell either side, the border's edge is the only dark-to-light step going outwards
        // (data bits inside step light-to-dark onto the border), so take the steepest rise.
        const double search = std::min(0.9 * cell, o.max_search_px);
        const Vector2d lo = p - (search + range) * n, hi = p + (search + range) * n;
        if (std::min({lo.x(), hi.x(), lo.y(), hi.y()}) < 1 ||
            std::max(lo.x(), hi.x()) > grey.width - 2 || std::max(lo.y(), hi.y()) > grey.height - 2)
          continue;
        double centre = 0, steepest = 0, previous = sample(grey, (p - search * n).x(), (p - search * n).y());
        for (double t = -search + 0.5; t <= search; t += 0.5) {
          const Vector2d x = p + t * n;
          const double value = sample(grey, x.x(), x.y());
          if (value - previous > steepest) steepest = value - previous, centre = t - 0.25;
          previous = value;
        }
        if (steepest <= 0) continue;
        const Vector2d c = p + centre * n;
        const int samples = std::max(12, int(std::ceil(2 * range / 0.3)));
        s.resize(size_t(samples + 1));
        v.resize(size_t(samples + 1));
        for (int m = 0; m <= samples; ++m) {
          s[size_t(m)] = -range + 2 * range * m / samples;
          const Vector2d x = c + s[size_t(m)] * n;
          v[size_t(m)] = sample(grey, x.x(), x.y());
        }
        const auto edge = fit_edge(s, v, range);
        if (!edge) continue;
        // Undistorted from the previous edge point's displacement (the lens changes slowly). A
        // point the lens model cannot undistort (past its fold: rectify/lens_fold.hpp) is skipped.
        const Vector2d px = c + *edge * n;
        const Vector2d guess = edge_points.empty() ? px : edge_points.back() + (px - previous_px);
        const auto undistorted = try_undistort_pixel(camera, px, guess);
        if (!undistorted || !inside_fold(camera, fold, *undistorted)) continue;
        std::optional<Vector2d> shifted;
        if (last) {
          shifted = try_undistort_pixel(camera, px + n, *undistorted + n);
          if (!shifted || !inside_fold(camera, fold, *shifted)) continue;
          shifted_points.push_back(*shifted);
        }
        edge_points.push_back(*undistorted);
        previous_px = px;
      }
      double rms = 0;
      std::vector<size_t> kept;
      const auto line = fit_line(edge_points, kept, rms);
      if (!line) return std::nullopt;
      lines[size_t(e)] = *line;
      if (last) {
        std::vector<Vector2d> shifted;
        for (size_t k : kept) shifted.push_back(shifted_points[k]);
        shifted_lines[size_t(e)] = tls_line(shifted);
      }
      out.edge_points += int(edge_points.size());
      rms_sum += rms * rms;
    }
    out.line_rms_px = std::sqrt(rms_sum / 4);
    // Corner k joins edge k-1 (from corner k-1 to k) and edge k (from k to k+1).
    for (int k = 0; k < 4; ++k) {
      const auto c = intersect(lines[size_t((k + 3) % 4)], lines[size_t(k)]);
      if (!c || !inside_fold(camera, fold, *c)) return std::nullopt;  // past the fold: distort would fold it back
      out.corners_undistorted[size_t(k)] = *c;
      out.corners[size_t(k)] = distort_pixel(camera, *c);
      if (!last) continue;
      const auto shifted = intersect(shifted_lines[size_t((k + 3) % 4)], shifted_lines[size_t(k)]);
      if (!shifted || !inside_fold(camera, fold, *shifted)) return std::nullopt;
      out.edge_shift_px[size_t(k)] = distort_pixel(camera, *shifted) - out.corners[size_t(k)];
    }
    corners = out.corners;
  }
  return out;
}

}  // namespace btfkit::rectify
