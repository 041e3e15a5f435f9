#include "render/renderer.hpp"

#include <atomic>
#include <cmath>
#include <vector>

#include "core/direction.hpp"
#include "core/error.hpp"
#include "core/parallel.hpp"

namespace btfkit::render {

void CameraSpec::validate() const {
  if (!eye.allFinite() || !target.allFinite() || !up.allFinite()) throw Error("render: the camera must be finite");
  const Eigen::Vector3d f = target - eye;
  if (f.norm() <= 0) throw Error("render: the camera's eye and target are the same point");
  if (f.normalized().cross(up).norm() < 1e-9) throw Error("render: the camera's up vector lies along its view");
  if (!orthographic && !(fov_deg > 0 && fov_deg < 170))
    throw Error("render: the field of view must be between 0 and 170 degrees, not " + std::to_string(fov_deg));
  if (orthographic && !(ortho_height > 0 && std::isfinite(ortho_height)))
    throw Error("render: the orthographic view height must be positive");
}

void LightSpec::validate() const {
  if (point ? !position.allFinite() : !(direction.allFinite() && direction.norm() > 0))
    throw Error("render: the light's position or direction must be finite (and a direction not zero)");
  if (!(power >= 0 && std::isfinite(power))) throw Error("render: the light's power must be >= 0");
}

void RenderOptions::validate() const {
  if (width < 1 || height < 1 || width > 16384 || height > 16384)
    throw Error("render: the image size must be 1 to 16384 pixels a side, not " + std::to_string(width) + "x" +
                std::to_string(height));
  if (!(tile.allFinite() && tile.x() > 0 && tile.y() > 0)) throw Error("render: the tiling must be positive");
  resolve_thread_count(threads);
}

Ray camera_ray(const CameraSpec& c, int width, int height, double x, double y) {
  const Eigen::Vector3d f = (c.target - c.eye).normalized();
  const Eigen::Vector3d right = f.cross(c.up).normalized(), up = right.cross(f);
  // The image plane at unit distance: (x, y) = (0, 0) is the top-left pixel's centre.
  const double half_h = c.orthographic ? c.ortho_height / 2 : std::tan(deg_to_rad(c.fov_deg) / 2);
  const double sx = ((x + 0.5) / width * 2 - 1) * half_h * width / height;
  const double sy = (1 - (y + 0.5) / height * 2) * half_h;
  if (c.orthographic) return {c.eye + sx * right + sy * up, f};
  return {c.eye, (f + sx * right + sy * up).normalized()};
}

CameraSpec camera_looking_at(const Geometry& g, double theta_deg, double phi_deg, double fov_deg, double fill) {
  CameraSpec c;
  c.fov_deg = fov_deg;
  c.target = g.centre();
  const Eigen::Vector3d d = direction_from_spherical({deg_to_rad(theta_deg), deg_to_rad(phi_deg)});
  const double distance = g.radius() / std::sin(deg_to_rad(fov_deg) / 2 * fill);
  c.eye = c.target + distance * d;
  // Looking straight down, "up" in the picture is +y (the texture upright).
  c.up = std::abs(d.z()) > 1 - 1e-9 ? Eigen::Vector3d::UnitY() : Eigen::Vector3d::UnitZ();
  return c;
}

Eigen::Vector2d texel_coordinates(const Eigen::Vector2d& uv, const Eigen::Vector2d& tile, int width, int height) {
  const double u = uv.x() * tile.x(), v = uv.y() * tile.y();
  return {(u - std::floor(u)) * width - 0.5, (1 - (v - std::floor(v))) * height - 0.5};
}

PixelShading shade_pixel(const Geometry& g, const CameraSpec& camera, const LightSpec& light, const RenderOptions& o,
                         int x, int y) {
  PixelShading s;
  const Ray ray = camera_ray(camera, o.width, o.height, x, y);
  const auto hit = g.intersect(ray, 0, INFINITY);
  if (!hit) return s;
  s.hit = true;
  s.point = *hit;
  const SurfacePoint& p = s.point;
  auto local = [&](const Eigen::Vector3d& d) {
    return Eigen::Vector3d(p.tangent.dot(d), p.bitangent.dot(d), p.normal.dot(d));
  };
  s.view_local = local(-ray.dir);
  Eigen::Vector3d to_light = light.direction.normalized();
  double distance = INFINITY, e = 1;
  if (light.point) {
    const Eigen::Vector3d d = light.position - p.position;
    distance = d.norm();
    to_light = d / distance;
    const double power = light.power > 0 ? light.power : (light.position - g.centre()).squaredNorm();
    e = power / (distance * distance);
  }
  s.light_local = local(to_light);
  if (s.view_local.z() <= 0 || s.light_local.z() <= 0) return s;
  if (o.shadows && g.casts_shadows()) {
    // Start off the surface by a little more than the rounding of the hit point.
    const double eps = 1e-6 * (1 + g.radius());
    if (g.occluded({p.position + eps * p.normal, to_light}, eps, distance)) return s;
  }
  s.irradiance = e;
  return s;
}

Image render_frame(const Geometry& g, const model::TexelSynthesizer& m, const CameraSpec& camera, const LightSpec& light,
                   const RenderOptions& o, RenderStats* stats) {
  o.validate();
  camera.validate();
  light.validate();
  Image img(o.width, o.height, m.channels());
  const int channels = m.channels(), W = m.width(), H = m.height();
  const size_t k = size_t(m.coefficient_count());
  std::atomic<long> hits{0}, lit{0}, clamped{0};
  const int workers = std::min(resolve_thread_count(o.threads), o.height);
  std::vector<std::vector<float>> scratch(size_t(workers), std::vector<float>(k + 5 * size_t(channels)));
  parallel_for_workers(size_t(o.height), o.threads, [&](size_t row, int worker) {
    float* c = scratch[size_t(worker)].data();
    float* taps = c + k;  // four texels' channels, then the sum
    long row_hits = 0, row_lit = 0, row_clamped = 0;
    const int y = int(row);
    for (int x = 0; x < o.width; ++x) {
      const PixelShading s = shade_pixel(g, camera, light, o, x, y);
      row_hits += s.hit;
      if (s.irradiance <= 0) continue;
      ++row_lit;
      bool cl = false;
      m.coefficients(s.view_local.normalized(), s.light_local.normalized(), c, &cl);
      row_clamped += cl;
      const Eigen::Vector2d tc = texel_coordinates(s.point.uv, o.tile, W, H);
      const double fx0 = std::floor(tc.x()), fy0 = std::floor(tc.y());
      const float fx = float(tc.x() - fx0), fy = float(tc.y() - fy0);
      // Wrapping: the texture repeats, so the taps past an edge come from the opposite one.
      const int x0 = (int(fx0) % W + W) % W, y0 = (int(fy0) % H + H) % H;
      const int x1 = (x0 + 1) % W, y1 = (y0 + 1) % H;
      m.texel(x0, y0, c, taps);
      m.texel(x1, y0, c, taps + channels);
      m.texel(x0, y1, c, taps + 2 * channels);
      m.texel(x1, y1, c, taps + 3 * channels);
      const float w00 = (1 - fx) * (1 - fy), w10 = fx * (1 - fy), w01 = (1 - fx) * fy, w11 = fx * fy;
      for (int ch = 0; ch < channels; ++ch)
        img.at(x, y, ch) = float(s.irradiance) * (w00 * taps[ch] + w10 * taps[channels + ch] +
                                                  w01 * taps[2 * channels + ch] + w11 * taps[3 * channels + ch]);
    }
    hits += row_hits, lit += row_lit, clamped += row_clamped;
  });
  if (stats) *stats = {hits.load(), lit.load(), clamped.load()};
  return img;
}

}  // namespace btfkit::render
