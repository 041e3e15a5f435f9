// The renderer against closed forms: camera rays, surface points and tangent frames on the
// analytic shapes (checked against their parametrisations by finite differences), directions in
// the tangent frame, the point light's 1/r^2, and a plane seen head-on against btfkit synth.
#include <catch2/catch.hpp>

#include <cmath>

#include "core/direction.hpp"
#include "model/synthesis.hpp"
#include "render/animation.hpp"
#include "render/renderer.hpp"
#include "render_fixture.hpp"

using namespace btfkit;
using namespace btfkit::render;

namespace {

double max_abs_diff(const Image& a, const Image& b) {
  REQUIRE(a.pixels.size() == b.pixels.size());
  double worst = 0;
  for (size_t k = 0; k < a.pixels.size(); ++k) worst = std::max(worst, std::abs(double(a.pixels[k]) - b.pixels[k]));
  return worst;
}

// The texture at continuous texel coordinates, bilinear with wrapping: written out here, apart
// from the renderer's.
float bilinear_wrapped(const Image& tex, double X, double Y, int c) {
  const int x0 = int(std::floor(X)), y0 = int(std::floor(Y));
  const double fx = X - x0, fy = Y - y0;
  auto at = [&](int x, int y) { return double(tex.at(((x % tex.width) + tex.width) % tex.width, ((y % tex.height) + tex.height) % tex.height, c)); };
  return float((1 - fx) * (1 - fy) * at(x0, y0) + fx * (1 - fy) * at(x0 + 1, y0) + (1 - fx) * fy * at(x0, y0 + 1) +
               fx * fy * at(x0 + 1, y0 + 1));
}

// The analytic shapes' parametrisations (render/geometry.hpp), for finite differences.
Eigen::Vector3d cylinder_at(double u, double v) {
  return {0.5 * std::cos(2 * kPi * u), 0.5 * std::sin(2 * kPi * u), v - 0.5};
}
Eigen::Vector3d sphere_at(double u, double v) {
  const double phi = 2 * kPi * u, lat = kPi * v - kPi / 2;
  return 0.5 * Eigen::Vector3d(std::cos(lat) * std::cos(phi), std::cos(lat) * std::sin(phi), std::sin(lat));
}

}  // namespace

TEST_CASE("per-texel synthesis equals the whole-texture synthesis at every texel", "[render][synthesis]") {
  const model::Index texel_rank = GENERATE(0, 10);
  const model::Model m = test::render_test_model(8, 6, texel_rank);
  const model::Synthesizer whole(m);
  const model::TexelSynthesizer texel(m);
  REQUIRE(texel.coefficient_count() == (texel_rank ? 10 : 30));
  std::vector<float> c(size_t(texel.coefficient_count()));
  for (const auto& [view, light] : {std::pair{Eigen::Vector3d(0, 0, 1), m.light_dirs[4]},
                                    std::pair{direction_from_spherical({0.4, 1.0}), direction_from_spherical({0.9, -2.0})},
                                    std::pair{direction_from_spherical({1.4, 0.3}), direction_from_spherical({0.2, 2.5})}}) {
    bool clamped_whole = false, clamped_texel = false;
    const Image img = whole.render(view, light, &clamped_whole);
    texel.coefficients(view, light, c.data(), &clamped_texel);
    CHECK(clamped_whole == clamped_texel);
    double worst = 0;
    for (int y = 0; y < m.height; ++y)
      for (int x = 0; x < m.width; ++x) {
        float out[3];
        texel.texel(x, y, c.data(), out);
        for (int ch = 0; ch < 3; ++ch) worst = std::max(worst, std::abs(double(out[ch]) - img.at(x, y, ch)));
      }
    CHECK(worst < 2e-6);
  }
}

TEST_CASE("camera rays: the centre looks at the target, the edges at half the field of view", "[render][camera]") {
  CameraSpec c;
  c.eye = {0.3, -2, 1.1};
  c.target = {0.1, 0.2, -0.1};
  c.fov_deg = 40;
  const int W = 64, H = 48;
  const Eigen::Vector3d f = (c.target - c.eye).normalized();
  // Pixel centres are integers: the image's centre is between pixels 31 and 32, 23 and 24.
  CHECK(camera_ray(c, W, H, 31.5, 23.5).dir.dot(f) == Approx(1).margin(1e-12));
  CHECK(angle_between(camera_ray(c, W, H, 31.5, -0.5).dir, f) == Approx(deg_to_rad(20)).margin(1e-12));
  // The top edge is towards `up`, the right edge to the right of it.
  CHECK(camera_ray(c, W, H, 31.5, -0.5).dir.dot(c.up) > f.dot(c.up));
  CHECK((f.cross(c.up)).dot(camera_ray(c, W, H, W - 0.5, 23.5).dir) > 0);
  // Horizontally the same focal length: the right edge at atan(tan(20) W / H).
  CHECK(angle_between(camera_ray(c, W, H, W - 0.5, 23.5).dir, f) ==
        Approx(std::atan(std::tan(deg_to_rad(20)) * W / H)).margin(1e-12));
  c.orthographic = true, c.ortho_height = 2;
  const Ray r = camera_ray(c, W, H, 31.5, -0.5);
  CHECK(r.dir.dot(f) == Approx(1).margin(1e-12));
  CHECK((r.origin - c.eye).norm() == Approx(1).margin(1e-12));
}

TEST_CASE("the plane: surface points, directions and a point light's 1/r^2 against closed forms", "[render][frames]") {
  const auto plane = make_plane();
  const CameraSpec cam = camera_looking_at(*plane, 40, -70);
  RenderOptions o;
  o.width = 40, o.height = 30;
  LightSpec light;
  light.point = true;
  light.position = {0.4, -0.2, 0.9};
  long hits = 0;
  for (int y = 0; y < o.height; y += 3)
    for (int x = 0; x < o.width; x += 3) {
      const PixelShading s = shade_pixel(*plane, cam, light, o, x, y);
      const Ray r = camera_ray(cam, o.width, o.height, x, y);
      const Eigen::Vector3d p = r.origin - r.origin.z() / r.dir.z() * r.dir;
      const bool inside = std::abs(p.x()) <= 0.5 && std::abs(p.y()) <= 0.5;
      REQUIRE(s.hit == inside);
      if (!inside) continue;
      ++hits;
      CHECK((s.point.position - p).norm() < 1e-12);
      CHECK((s.point.uv - Eigen::Vector2d(p.x() + 0.5, p.y() + 0.5)).norm() < 1e-12);
      CHECK((s.view_local - (cam.eye - p).normalized()).norm() < 1e-12);
      CHECK((s.light_local - (light.position - p).normalized()).norm() < 1e-12);
      CHECK(s.irradiance == Approx(light.position.squaredNorm() / (light.position - p).squaredNorm()).epsilon(1e-12));
    }
  CHECK(hits > 20);
  // A light below the surface lights nothing; a camera below sees its back: black.
  light.position.z() = -0.1;
  CHECK(shade_pixel(*plane, cam, light, o, 20, 15).irradiance == 0);
  const PixelShading below = shade_pixel(*plane, camera_looking_at(*plane, 130, -70), LightSpec{}, o, 20, 15);
  CHECK(below.hit);
  CHECK(below.irradiance == 0);
}

TEST_CASE("cylinder and sphere: points, uv and tangent frames agree with their parametrisations", "[render][frames]") {
  const bool sphere = GENERATE(false, true);
  const auto shape = sphere ? make_sphere() : make_cylinder();
  auto P = [&](double u, double v) { return sphere ? sphere_at(u, v) : cylinder_at(u, v); };
  const CameraSpec cam = camera_looking_at(*shape, 60, 20);
  RenderOptions o;
  o.width = 48, o.height = 48;
  LightSpec light;
  light.direction = direction_from_spherical({0.7, 0.5});
  long hits = 0;
  for (int y = 1; y < o.height; y += 4)
    for (int x = 1; x < o.width; x += 4) {
      const PixelShading s = shade_pixel(*shape, cam, light, o, x, y);
      const Ray r = camera_ray(cam, o.width, o.height, x, y);
      if (!s.hit) continue;
      ++hits;
      const SurfacePoint& p = s.point;
      const double u = p.uv.x(), v = p.uv.y();
      CHECK((P(u, v) - p.position).norm() < 1e-9);
      CHECK((r.origin + p.t * r.dir - p.position).norm() < 1e-9);
      if (v < 0.02 || v > 0.98) continue;  // the sphere's poles: the azimuth is undefined there
      const double h = 1e-6;
      const Eigen::Vector3d du = (P(u + h, v) - P(u - h, v)).normalized(), dv = (P(u, v + h) - P(u, v - h)).normalized();
      CHECK((p.tangent - du).norm() < 1e-6);
      CHECK((p.bitangent - dv).norm() < 1e-6);
      CHECK((p.normal - p.tangent.cross(p.bitangent)).norm() < 1e-9);
      CHECK((p.normal - (sphere ? Eigen::Vector3d(2 * p.position) : Eigen::Vector3d(2 * p.position.x(), 2 * p.position.y(), 0))).norm() < 1e-9);
      const Eigen::Vector3d to_cam = -r.dir;
      CHECK((s.view_local - Eigen::Vector3d(du.dot(to_cam), dv.dot(to_cam), p.normal.dot(to_cam))).norm() < 1e-5);
      CHECK((s.light_local - Eigen::Vector3d(du.dot(light.direction), dv.dot(light.direction),
                                             p.normal.dot(light.direction))).norm() < 1e-5);
      // The nearest hit: the smaller root of |o + t d - c|^2 = 1/4 (the sphere), written plainly.
      if (sphere) {
        const double b = r.origin.dot(r.dir), c = r.origin.squaredNorm() - 0.25;
        CHECK(p.t == Approx(-b - std::sqrt(b * b - c)).epsilon(1e-12));
      }
    }
  CHECK(hits > 40);
}

TEST_CASE("a plane seen head-on at a sampled view and light reproduces btfkit synth's texture", "[render][synth]") {
  const model::Index texel_rank = GENERATE(0, 12);
  const model::Model m = test::render_test_model(16, 16, texel_rank);
  REQUIRE(m.view_dirs[0] == Eigen::Vector3d(0, 0, 1));  // the pole: the head-on view is sampled
  const model::TexelSynthesizer texel(m);
  const Image truth = model::Synthesizer(m).render(m.view_dirs[0], m.light_dirs[5]);
  const auto plane = make_plane();
  LightSpec light;
  light.direction = m.light_dirs[5];
  RenderOptions o;
  o.width = o.height = 16;
  RenderStats stats;
  // One pixel per texel, centre on centre: the texture itself, to float rounding.
  CHECK(max_abs_diff(render_frame(*plane, texel, test::head_on(), light, o, &stats), truth) < 2e-6);
  CHECK(stats.hits == 256);
  CHECK(stats.lit == 256);
  CHECK(stats.clamped == 0);
  // 40 x 40 pixels: the texture resampled bilinearly (with wrapping at the edges, as tiling does).
  o.width = o.height = 40;
  const Image big = render_frame(*plane, texel, test::head_on(), light, o);
  double worst = 0;
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 40; ++x)
      for (int c = 0; c < 3; ++c)
        worst = std::max(worst, std::abs(double(big.at(x, y, c)) -
                                         bilinear_wrapped(truth, (x + 0.5) / 40 * 16 - 0.5, (y + 0.5) / 40 * 16 - 0.5, c)));
  CHECK(worst < 2e-6);
  // Tiled 2 x 2 on 32 x 32 pixels: every texel four times.
  o.width = o.height = 32;
  o.tile = {2, 2};
  const Image tiled = render_frame(*plane, texel, test::head_on(), light, o);
  worst = 0;
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x < 32; ++x)
      for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(double(tiled.at(x, y, c)) - truth.at(x % 16, y % 16, c)));
  CHECK(worst < 2e-6);
}

TEST_CASE("a point light's irradiance scales the rendered plane by power over r squared", "[render][light]") {
  const model::Model m = test::render_test_model(16, 16);
  const model::TexelSynthesizer texel(m);
  const auto plane = make_plane();
  RenderOptions o;
  o.width = o.height = 16;
  LightSpec lamp;
  lamp.point = true;
  lamp.position = {0.2, -0.1, 1.5};
  lamp.power = 2;
  const Image b = render_frame(*plane, texel, test::head_on(), lamp, o);
  // Against a directional light along the same direction from the pixel's centre: the same
  // model value, so the ratio is the irradiance, power / r^2.
  for (const auto& [x, y] : {std::pair{3, 4}, std::pair{8, 8}, std::pair{12, 2}}) {
    const Eigen::Vector3d p((x + 0.5) / 16 - 0.5, 0.5 - (y + 0.5) / 16, 0);
    LightSpec sun;
    sun.direction = (lamp.position - p).normalized();
    const Image a = render_frame(*plane, texel, test::head_on(), sun, o);
    for (int c = 0; c < 3; ++c) CHECK(b.at(x, y, c) / a.at(x, y, c) == Approx(2 / (lamp.position - p).squaredNorm()).epsilon(1e-5));
  }
}

TEST_CASE("orbits turn the camera or the light about the vertical axis, one turn over the frames", "[render][orbit]") {
  CameraSpec c;
  LightSpec l;
  const Eigen::Vector3d centre(0, 0, 0.1);
  const auto [c2, l2] = orbit_frame(c, l, centre, Orbit::View, 1, 4);
  CHECK((c2.eye - (centre + Eigen::Vector3d(-(c.eye - centre).y(), (c.eye - centre).x(), (c.eye - centre).z()))).norm() < 1e-12);
  CHECK(l2.direction == l.direction);
  const auto [c3, l3] = orbit_frame(c, l, centre, Orbit::Both, 1, 4);
  CHECK((l3.direction - Eigen::Vector3d(l.direction.y(), -l.direction.x(), l.direction.z())).norm() < 1e-12);
  CHECK((c3.eye - c2.eye).norm() < 1e-12);
  const auto [c4, l4] = orbit_frame(c, l, centre, Orbit::Light, 0, 4);
  CHECK(c4.eye == c.eye);
  CHECK(l4.direction == l.direction);
  CHECK_THROWS_WITH(orbit_frame(c, l, centre, Orbit::Light, 4, 4), Catch::Contains("frame index out of range"));
  CHECK_THROWS_WITH(parse_orbit("around"), Catch::Contains("none, light, view or both, not 'around'"));
}

TEST_CASE("render options refuse sizes, tilings and cameras that make no picture", "[render][options]") {
  RenderOptions o;
  o.width = 0;
  CHECK_THROWS_WITH(o.validate(), Catch::Contains("1 to 16384 pixels a side, not 0x512"));
  o.width = 8, o.tile = {0, 1};
  CHECK_THROWS_WITH(o.validate(), Catch::Contains("tiling must be positive"));
  CameraSpec c;
  c.target = c.eye;
  CHECK_THROWS_WITH(c.validate(), Catch::Contains("eye and target are the same point"));
  c = CameraSpec{};
  c.up = c.target - c.eye;
  CHECK_THROWS_WITH(c.validate(), Catch::Contains("up vector lies along its view"));
}
