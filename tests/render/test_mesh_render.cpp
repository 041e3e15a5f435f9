// Meshes through the renderer: two triangles forming a square render like the analytic plane, a
// mesh shadows itself, and the example torus renders with its tangent frames.
#include <catch2/catch.hpp>

#include "render/geometry.hpp"
#include "render/obj_mesh.hpp"
#include "render/renderer.hpp"
#include "render_fixture.hpp"

using namespace btfkit;
using namespace btfkit::render;

namespace {
const std::string kMeshes = std::string(BTFKIT_SOURCE_DIR) + "/examples/meshes/";
}

TEST_CASE("a mesh of two triangles forming a square renders like the plane", "[render][mesh]") {
  const model::Model m = test::render_test_model(16, 16);
  const model::TexelSynthesizer texel(m);
  const auto plane = make_plane();
  const auto square = make_geometry(kMeshes + "square.obj");
  RenderOptions o;
  o.width = 80, o.height = 60;
  o.tile = {2, 1};
  LightSpec light;
  light.point = true;
  light.position = {0.3, -0.6, 0.8};
  const CameraSpec cam = camera_looking_at(*plane, 35, -60);
  RenderStats sp, sm;
  const Image a = render_frame(*plane, texel, cam, light, o, &sp), b = render_frame(*square, texel, cam, light, o, &sm);
  CHECK(sp.hits > 1000);
  // The same pixels on the shape (the square's edges are the plane's: a pixel centre exactly on
  // one could go either way, none is here).
  CHECK(sm.hits == sp.hits);
  CHECK(sm.lit == sp.lit);
  double worst = 0;
  for (size_t k = 0; k < a.pixels.size(); ++k) worst = std::max(worst, std::abs(double(a.pixels[k]) - b.pixels[k]));
  CHECK(worst < 1e-5);
}

TEST_CASE("a mesh shadows itself: a square above the floor darkens the texels below it", "[render][mesh]") {
  // A floor of 1 x 1 and a small square of 0.3 x 0.3 at height 0.2 above its centre.
  const std::string obj =
      "v -0.5 -0.5 0\nv 0.5 -0.5 0\nv 0.5 0.5 0\nv -0.5 0.5 0\n"
      "v -0.15 -0.15 0.2\nv 0.15 -0.15 0.2\nv 0.15 0.15 0.2\nv -0.15 0.15 0.2\n"
      "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\n"
      "f 1/1/1 2/2/1 3/3/1 4/4/1\nf 5/1/1 6/2/1 7/3/1 8/4/1\n";
  const auto mesh = make_mesh(parse_obj(obj, "shadow.obj"));
  const model::Model m = test::render_test_model(8, 8);
  const model::TexelSynthesizer texel(m);
  const CameraSpec cam = test::head_on();
  RenderOptions o;
  o.width = o.height = 100;
  LightSpec light;  // straight above: the shadow is the square's own outline on the floor
  light.direction = {0, 0, 1};
  // Pixel (x, y) sees the floor at ((x + 0.5)/100 - 0.5, 0.5 - (y + 0.5)/100).
  auto floor_pixel = [&](double fx, double fy) { return std::pair{int((fx + 0.5) * 100), int((0.5 - fy) * 100)}; };
  const auto [sx, sy] = floor_pixel(0.2, 0.3);  // outside the shadow, on the floor
  PixelShading lit = shade_pixel(*mesh, cam, light, o, sx, sy);
  CHECK(lit.irradiance == 1);
  CHECK(lit.point.position.z() == Approx(0).margin(1e-12));
  // Tilt the light towards +x: the shadow moves by 0.2 tan(theta) the other way, to -x.
  light.direction = Eigen::Vector3d(std::sin(0.5), 0, std::cos(0.5));
  const double shift = 0.2 * std::tan(0.5);
  for (const double fx : {-0.1, 0.0, 0.1}) {
    // Under the square's top, seen from above: the square itself (lit, at z = 0.2).
    const auto [x0, y0] = floor_pixel(fx, 0.0);
    const PixelShading top = shade_pixel(*mesh, cam, light, o, x0, y0);
    CHECK(top.point.position.z() == Approx(0.2).margin(1e-12));
    CHECK(top.irradiance == 1);
  }
  // Just outside the square on the -x side: shadowed out to x = -0.15 - shift, lit beyond.
  const auto [xs, ys] = floor_pixel(-0.15 - shift * 0.5, 0.0);
  CHECK(shade_pixel(*mesh, cam, light, o, xs, ys).irradiance == 0);
  const auto [xb, yb] = floor_pixel(-0.15 - shift - 0.03, 0.0);
  CHECK(shade_pixel(*mesh, cam, light, o, xb, yb).irradiance == 1);
  const auto [xo, yo] = floor_pixel(0.15 + 0.03, 0.0);  // the side towards the light: lit
  CHECK(shade_pixel(*mesh, cam, light, o, xo, yo).irradiance == 1);
  o.shadows = false;
  CHECK(shade_pixel(*mesh, cam, light, o, xs, ys).irradiance == 1);
}

TEST_CASE("the example torus renders: frames orthonormal at every pixel, and every lit pixel has a value", "[render][mesh]") {
  const auto torus = make_geometry(kMeshes + "torus.obj");
  const model::Model m = test::render_test_model(8, 8);
  const model::TexelSynthesizer texel(m);
  const CameraSpec cam = camera_looking_at(*torus, 50, -90);
  RenderOptions o;
  o.width = o.height = 64;
  LightSpec light;
  long hits = 0;
  for (int y = 0; y < 64; y += 2)
    for (int x = 0; x < 64; x += 2) {
      const PixelShading s = shade_pixel(*torus, cam, light, o, x, y);
      if (!s.hit) continue;
      ++hits;
      const SurfacePoint& p = s.point;
      CHECK(std::abs(p.tangent.norm() - 1) < 1e-9);
      CHECK(std::abs(p.normal.dot(p.tangent)) < 1e-9);
      CHECK(std::abs(p.normal.dot(p.bitangent)) < 1e-9);
      CHECK(std::abs(s.view_local.norm() - 1) < 1e-9);
    }
  CHECK(hits > 200);
  RenderStats stats;
  const Image img = render_frame(*torus, texel, cam, light, o, &stats);
  long nonzero = 0;
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) nonzero += img.at(x, y, 0) != 0;
  CHECK(stats.lit > 500);
  CHECK(nonzero == stats.lit);  // the test model's values are positive
  CHECK(torus->radius() == Approx(0.5).margin(1e-3));  // R + r of make_torus.py
}
