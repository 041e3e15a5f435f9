#include "sim/render.hpp"

#include <algorithm>
#include <cmath>

#include "core/direction.hpp"
#include "core/parallel.hpp"
#include "sim/random.hpp"

namespace btfkit::sim {

using Eigen::Vector3d;
using Eigen::Vector3f;

namespace {

// Adds `value` (per channel) spread by a Gaussian of sigma `sigma_px` centred at (u, v), pixel
// coordinates with pixel centres at integers, integrated over each pixel's box; the weights of the
// window (3 sigma + 1 px) are normalised, and pixels beyond the edges are clamped onto them, as
// gaussian_blur does.
void add_gaussian_spot(Image& img, double u, double v, double sigma_px, const Vector3f& value) {
  const int r = int(std::ceil(3 * sigma_px)) + 1, n = 2 * r + 1;
  const int x0 = int(std::lround(u)), y0 = int(std::lround(v));
  const double k = 1 / (std::sqrt(2.0) * sigma_px);
  std::vector<double> wx(size_t(n) * 2);
  double* wy = wx.data() + n;
  double sx = 0, sy = 0;
  for (int i = 0; i < n; ++i) {
    const double x = x0 - r + i, y = y0 - r + i;
    sx += wx[size_t(i)] = std::erf((x + 0.5 - u) * k) - std::erf((x - 0.5 - u) * k);
    sy += wy[i] = std::erf((y + 0.5 - v) * k) - std::erf((y - 0.5 - v) * k);
  }
  for (int j = 0; j < n; ++j) {
    const int y = std::clamp(y0 - r + j, 0, img.height - 1);
    for (int i = 0; i < n; ++i) {
      const int x = std::clamp(x0 - r + i, 0, img.width - 1);
      const float w = float(wx[size_t(i)] * wy[j] / (sx * sy));
      float* p = &img.pixels[3 * (size_t(y) * size_t(img.width) + size_t(x))];
      for (int c = 0; c < 3; ++c) p[c] += w * value[c];
    }
  }
}

}  // namespace

constexpr float kInvPi = float(1.0 / 3.14159265358979323846);

double Vignetting::at(const Vector3d& ray) const {
  if (power == 0) return 1;
  const double c = std::max(0.0, axis.dot(ray) / ray.norm());
  return std::pow(c, power);
}

SampleSet::SampleSet(const Scene& scene, const Vector3d& eye, int width, int height,
                     int supersampling, const RayFn& ray, int threads, const Vignetting& vignetting)
    : SampleSet(&scene, eye, width, height, supersampling, ray, threads, vignetting) {}

SampleSet SampleSet::white_plane(const Vector3d& eye, int width, int height, int supersampling,
                                 const RayFn& ray, int threads, const Vignetting& vignetting) {
  return SampleSet(nullptr, eye, width, height, supersampling, ray, threads, vignetting);
}

SampleSet::SampleSet(const Scene* scene, const Vector3d& eye, int width, int height,
                     int supersampling, const RayFn& ray, int threads, const Vignetting& vignetting)
    : width_(width), height_(height), samples_per_pixel_(supersampling * supersampling),
      pixels_(size_t(width) * size_t(height)) {
  const int s = supersampling;
  // Rows are traced in parallel into per-row lists, then concatenated in row order.
  std::vector<std::vector<MaterialSample>> rows(static_cast<size_t>(height));
  std::vector<std::vector<MirrorSample>> mirror_rows(static_cast<size_t>(height));
  const MirrorSpheres* mirrors = scene && !scene->mirror_spheres().empty() ? &scene->mirror_spheres() : nullptr;
  if (mirrors) led_radius_mm_ = mirrors->led_radius_mm, environment_ = mirrors->environment;
  parallel_for(size_t(height), threads, [&](size_t yy) {
    const int y = int(yy);
    auto& out = rows[yy];
    for (int x = 0; x < width; ++x) {
      Pixel& px = pixels_[yy * size_t(width) + x];
      int board_count = 0;
      Vector3d board_sum(0, 0, 0);
      px.count = 0;
      for (int b = 0; b < s; ++b)
        for (int a = 0; a < s; ++a) {
          // Jittered within each of the s x s strata: a regular grid would quantise an
          // axis-aligned edge's coverage to 1/s and bias its position by up to 1/(2s) px.
          const std::uint64_t key = hash_combine(hash_combine(std::uint64_t(x), std::uint64_t(y)),
                                                 std::uint64_t(b * s + a));
          const double sx = (a + uniform01(key)) / s - 0.5, sy = (b + uniform01(key ^ 0x632BE59BD9B4E019ull)) / s - 0.5;
          const Vector3d d = ray(x, y, sx, sy);
          const float vig = float(vignetting.at(d));
          if (!scene) {  // the white plane: albedo 1 at z = 0, no specular lobe
            if (d.z() >= 0 || eye.z() <= 0) continue;
            const Vector3d p = eye - eye.z() / d.z() * d;
            MaterialSample ms;
            ms.point = p.cast<float>();
            ms.normal = Vector3f::UnitZ();
            ms.to_eye = (eye - p).normalized().cast<float>();
            ms.diffuse = Vector3f::Constant(vig * kInvPi);
            ms.specular = Vector3f::Zero();
            ms.shininess = 1;
            out.push_back(ms);
            ++px.count;
            continue;
          }
          if (mirrors)  // spheres lie above the sheet: a ray meets one before the sheet
            if (const auto h = nearest_sphere(mirrors->spheres, eye, d)) {
              mirror_rows[yy].push_back({h->point.cast<float>(), reflect(d.normalized(), h->normal).cast<float>(),
                                         float(mirrors->reflectance) * vig, std::uint32_t(yy * size_t(width) + x),
                                         float(sx), float(sy)});
              continue;
            }
          const auto hit = scene->trace(eye, d);
          if (!hit) continue;  // looks above the horizon: black
          const Vector3d& p = hit->point;
          if (!hit->on_material) {
            px.board_reflectance_sum += scene->board_reflectance(p.x(), p.y()) * vig;
            board_sum += p;
            ++board_count;
            continue;
          }
          const MaterialField& m = scene->material();
          const SurfacePoint sp = m.surface(p.x(), p.y());
          MaterialSample ms;
          ms.point = p.cast<float>();
          ms.normal = m.normal(p.x(), p.y());
          ms.to_eye = (eye - p).normalized().cast<float>();
          ms.diffuse = sp.albedo * kInvPi * vig;
          ms.specular = sp.ks * ((sp.shininess + 8) / 8 * kInvPi) * vig;
          ms.shininess = sp.shininess;
          out.push_back(ms);
          ++px.count;
        }
      if (board_count > 0) px.board_point = (board_sum / board_count).cast<float>();
    }
  });
  size_t total = 0;
  for (const auto& r : rows) total += r.size();
  samples_.reserve(total);
  // Samples of a row are in pixel order within the row's list.
  for (int y = 0; y < height; ++y) {
    size_t offset = 0;
    for (int x = 0; x < width; ++x) {
      Pixel& px = pixels_[size_t(y) * width + x];
      px.first = std::uint32_t(samples_.size() + offset);
      offset += px.count;
    }
    samples_.insert(samples_.end(), rows[size_t(y)].begin(), rows[size_t(y)].end());
    std::vector<MaterialSample>().swap(rows[size_t(y)]);
    mirrors_.insert(mirrors_.end(), mirror_rows[size_t(y)].begin(), mirror_rows[size_t(y)].end());
  }
}

Image SampleSet::shade(const PointLight& light, double blur_sigma_px) const {
  Image img(width_, height_, 3);
  const Vector3f L = light.position_mm.cast<float>();
  const float intensity = float(light.intensity);
  const float norm = 1.0f / float(samples_per_pixel_);
  // The beam: cos of the angle off the LED's axis (towards the origin) is w . L/|L|, w the unit
  // vector from the lit point to the LED.
  const float m = light.beam_exponent;
  const Vector3f axis = L.normalized();
  auto beam = [&](const Vector3f& w_unit) {
    if (m == 0) return 1.0f;
    const float c = std::max(0.0f, w_unit.dot(axis));
    return m == 1 ? c : std::pow(c, m);
  };
  for (size_t k = 0; k < pixels_.size(); ++k) {
    const Pixel& px = pixels_[k];
    Vector3f sum(0, 0, 0);
    if (px.board_reflectance_sum > 0) {
      const Vector3f w = L - px.board_point;
      const float r2 = w.squaredNorm(), r = std::sqrt(r2);
      const float cos_i = std::max(0.0f, w.z() / r);
      sum = light.rgb * (px.board_reflectance_sum * kInvPi * intensity * cos_i / r2 * beam(w / r));
    }
    for (std::uint32_t i = px.first; i < px.first + px.count; ++i) {
      const MaterialSample& ms = samples_[i];
      Vector3f w = L - ms.point;
      const float r2 = w.squaredNorm();
      w /= std::sqrt(r2);
      const float cos_i = ms.normal.dot(w);
      if (cos_i <= 0) continue;
      const float vis = light.shadows ? light.shadows->at(ms.point.x(), ms.point.y()) : 1.0f;
      if (vis <= 0) continue;
      const float n_h = std::max(0.0f, ms.normal.dot((w + ms.to_eye).normalized()));
      const Vector3f f = ms.diffuse + ms.specular * std::pow(n_h, ms.shininess);
      sum += f.cwiseProduct(light.rgb) * (intensity * cos_i * vis / r2 * beam(w));
    }
    sum *= norm;
    img.pixels[3 * k + 0] = sum.x();
    img.pixels[3 * k + 1] = sum.y();
    img.pixels[3 * k + 2] = sum.z();
  }
  // Mirror sub-samples: the room's radiance goes into the pixel image with the rest; what an LED
  // adds over it is spread from the sub-sample's own position after the blur (render.hpp).
  struct LedHit {
    double u, v;
    Vector3f value;
  };
  std::vector<LedHit> hits;
  if (!mirrors_.empty()) {
    // The LED as an emitting sphere of radius r: radiant intensity I = radiance x pi r^2, so its
    // radiance is I / (pi r^2) (x colour and beam), bright enough to saturate as a real LED does.
    const double r2 = led_radius_mm_ * led_radius_mm_;
    const float led_radiance = float(light.intensity / (kPi * r2));
    const Eigen::Vector3d Ld = light.position_mm;
    const Vector3f room = Vector3f::Constant(float(environment_));
    for (const MirrorSample& ms : mirrors_) {
      float* px = &img.pixels[3 * size_t(ms.pixel)];
      for (int c = 0; c < 3; ++c) px[c] += ms.weight * room[c] * norm;
      const Eigen::Vector3d oc = Ld - ms.origin.cast<double>(), dir = ms.dir.cast<double>();
      const double t = oc.dot(dir);
      if (t <= 0 || (oc - t * dir).squaredNorm() > r2) continue;
      const Vector3f excess = (light.rgb * (led_radiance * beam(oc.normalized().cast<float>())) - room) * (ms.weight * norm);
      if (blur_sigma_px > 0)
        hits.push_back({double(ms.pixel % std::uint32_t(width_)) + ms.sx, double(ms.pixel / std::uint32_t(width_)) + ms.sy, excess});
      else
        for (int c = 0; c < 3; ++c) px[c] += excess[c];
    }
  }
  gaussian_blur(img, blur_sigma_px);
  for (const LedHit& h : hits) add_gaussian_spot(img, h.u, h.v, blur_sigma_px, h.value);
  return img;
}

UndistortTable::UndistortTable(const CameraModel& c, int threads) : w_(c.width), h_(c.height) {
  n_.resize(size_t(w_ + 2) * size_t(h_ + 2));
  parallel_for(size_t(h_ + 2), threads, [&](size_t j) {
    for (int i = 0; i < w_ + 2; ++i)
      n_[j * size_t(w_ + 2) + i] = c.undistort(c.normalized_from_pixel(Eigen::Vector2d(i - 1, double(j) - 1)));
  });
}

Eigen::Vector2d UndistortTable::at(double px, double py) const {
  const double gx = px + 1, gy = py + 1;
  const int i = std::clamp(int(std::floor(gx)), 0, w_), j = std::clamp(int(std::floor(gy)), 0, h_);
  const double tx = gx - i, ty = gy - j;
  const size_t k = size_t(j) * (w_ + 2) + i;
  return (n_[k] * (1 - tx) + n_[k + 1] * tx) * (1 - ty) + (n_[k + w_ + 2] * (1 - tx) + n_[k + w_ + 3] * tx) * ty;
}

Vector3d optical_axis(const CameraPose& pose) { return pose.R.transpose() * Vector3d::UnitZ(); }

SampleSet camera_samples(const Scene& scene, const CameraModel& camera, const CameraPose& pose,
                         int supersampling, int threads, double vignetting_power) {
  return camera_samples(scene, UndistortTable(camera, threads), pose, supersampling, threads, vignetting_power);
}

SampleSet camera_samples(const Scene& scene, const UndistortTable& table, const CameraPose& pose,
                         int supersampling, int threads, double vignetting_power) {
  const Eigen::Matrix3d Rt = pose.R.transpose();
  return SampleSet(scene, pose.centre(), table.width(), table.height(), supersampling,
                   [&](int x, int y, double sx, double sy) {
                     const Eigen::Vector2d n = table.at(x + sx, y + sy);
                     return Vector3d(Rt * Vector3d(n.x(), n.y(), 1.0));
                   },
                   threads, Vignetting{optical_axis(pose), vignetting_power});
}

namespace {
SampleSet::RayFn texel_rays(const Vector3d& eye, const TextureFrame& frame) {
  return [eye, &frame](int x, int y, double sx, double sy) {
    const Eigen::Vector2d p = frame.mm_from_texel(x + sx, y + sy);
    return Vector3d(Vector3d(p.x(), p.y(), 0.0) - eye);
  };
}
}  // namespace

SampleSet texture_samples(const Scene& scene, const Vector3d& eye, const TextureFrame& frame,
                          int supersampling, int threads, const Vignetting& vignetting) {
  return SampleSet(scene, eye, frame.width(), frame.height(), supersampling, texel_rays(eye, frame), threads, vignetting);
}

SampleSet white_texture_samples(const Vector3d& eye, const TextureFrame& frame, int supersampling, int threads,
                                const Vignetting& vignetting) {
  return SampleSet::white_plane(eye, frame.width(), frame.height(), supersampling, texel_rays(eye, frame), threads,
                                vignetting);
}

void add_bloom(Image& image, double full_scale, double sigma_px, double fraction) {
  if (!(fraction > 0)) return;
  Image excess(image.width, image.height, image.channels);
  bool any = false;
  for (size_t k = 0; k < image.pixels.size(); ++k) {
    const float e = std::max(0.0f, image.pixels[k] - float(full_scale));
    excess.pixels[k] = e * float(fraction);
    any |= e > 0;
  }
  if (!any) return;
  gaussian_blur(excess, sigma_px);
  for (size_t k = 0; k < image.pixels.size(); ++k) image.pixels[k] += excess.pixels[k];
}

void gaussian_blur(Image& image, double sigma) {
  if (sigma <= 0) return;
  const int radius = int(std::ceil(3 * sigma));
  std::vector<float> kernel(static_cast<size_t>(2 * radius + 1));
  float total = 0;
  for (int i = -radius; i <= radius; ++i)
    total += kernel[size_t(i + radius)] = float(std::exp(-0.5 * i * i / (sigma * sigma)));
  for (float& k : kernel) k /= total;
  const int W = image.width, H = image.height, C = image.channels;
  std::vector<float> tmp(image.pixels.size());
  auto pass = [&](const std::vector<float>& src, std::vector<float>& dst, bool horizontal) {
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x)
        for (int c = 0; c < C; ++c) {
          float acc = 0;
          for (int i = -radius; i <= radius; ++i) {
            const int xx = horizontal ? std::clamp(x + i, 0, W - 1) : x;
            const int yy = horizontal ? y : std::clamp(y + i, 0, H - 1);
            acc += kernel[size_t(i + radius)] * src[(size_t(yy) * W + xx) * C + c];
          }
          dst[(size_t(y) * W + x) * C + c] = acc;
        }
  };
  pass(image.pixels, tmp, true);
  pass(tmp, image.pixels, false);
}

}  // namespace btfkit::sim
