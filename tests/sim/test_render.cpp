// Image formation: ray marching against a brute-force search, shadows that fall away from the
// light, appearance that changes with view and light.
#include <cmath>
#include <map>

#include <catch2/catch.hpp>

#include "core/direction.hpp"
#include "sim/render.hpp"
#include "sim/scene.hpp"

using namespace btfkit;
using namespace btfkit::sim;
using Eigen::Vector3d;

namespace {

const Scene& pebble_scene() {
  static const Scene scene = [] {
    const Board board = make_ring_board({});
    MaterialOptions m;
    m.spacing_mm = 0.1;
    return Scene(board, make_material(m, board.sample));
  }();
  return scene;
}

Vector3d on_dome(double theta_deg, double phi_deg, double radius = 300) {
  return radius * direction_from_spherical({deg_to_rad(theta_deg), deg_to_rad(phi_deg)});
}

double correlation(const std::vector<double>& a, const std::vector<double>& b) {
  double ma = 0, mb = 0;
  for (size_t i = 0; i < a.size(); ++i) ma += a[i], mb += b[i];
  ma /= double(a.size()), mb /= double(b.size());
  double sab = 0, saa = 0, sbb = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  return sab / std::sqrt(saa * sbb);
}

}  // namespace

TEST_CASE("ray marching finds the first surface point along the ray", "[sim][render]") {
  const Scene& scene = pebble_scene();
  const MaterialField& m = scene.material();
  const Vector3d eye = on_dome(62, 35, 450);
  for (int k = 0; k < 200; ++k) {
    const Vector3d target(-15 + 30 * ((k * 37) % 200) / 200.0, -15 + 30 * ((k * 91) % 200) / 200.0, 0);
    const Vector3d dir = target - eye;
    const auto hit = scene.trace(eye, dir);
    REQUIRE(hit);
    REQUIRE(hit->on_material);
    const Vector3d& p = hit->point;
    CHECK(std::abs(p.z() - m.height(p.x(), p.y())) < 1e-4);  // on the surface
    CHECK((p - eye).normalized().dot(dir.normalized()) > 1 - 1e-12);  // on the ray
    // Brute force: no point before the hit, sampled finely, is below the surface.
    const double t_plane = -eye.z() / dir.z(), t_hit = (p - eye).norm() / dir.norm();
    for (double t = t_plane; t < t_hit - 1e-6; t += (t_hit - t_plane) / 2000 + 1e-9) {
      const Vector3d q = eye + t * dir;
      REQUIRE(q.z() > m.height(q.x(), q.y()) - 1e-4);
    }
  }
}

TEST_CASE("shadows fall on the side away from the light", "[sim][render]") {
  const Scene& scene = pebble_scene();
  const MaterialField& m = scene.material();
  const RectMm w = scene.board().sample;
  // Mean slope towards +x over the shadowed points of the window: for a light low in the +x
  // direction, a point is in shadow where the ground rises towards +x.
  auto shadow_stats = [&](const Vector3d& light, double& fraction) {
    const ShadowMap s = scene.shadow_map(light, 0.2, 0);
    double slope = 0;
    long shadowed = 0, total = 0;
    for (double y = w.y0 + 1; y < w.y1 - 1; y += 0.2)
      for (double x = w.x0 + 1; x < w.x1 - 1; x += 0.2) {
        ++total;
        if (s.at(x, y) > 0.5) continue;
        ++shadowed;
        slope += (m.height(x + 0.15, y) - m.height(x - 0.15, y)) / 0.3;
      }
    fraction = double(shadowed) / double(total);
    return shadowed ? slope / double(shadowed) : 0.0;
  };
  double f_east, f_west, f_top;
  const double slope_east = shadow_stats(on_dome(72, 0), f_east);
  const double slope_west = shadow_stats(on_dome(72, 180), f_west);
  shadow_stats(on_dome(0, 0), f_top);
  INFO("shadowed: east " << f_east << ", west " << f_west << ", overhead " << f_top);
  CHECK(f_east > 0.05);
  CHECK(f_west > 0.05);
  CHECK(f_top < f_east / 5);
  CHECK(slope_east > 0.1);
  CHECK(slope_west < -0.1);
}

TEST_CASE("shading follows the light: surfaces facing it brighten", "[sim][render]") {
  const Scene& scene = pebble_scene();
  const MaterialField& m = scene.material();
  TextureFrame tf{scene.board().sample, 2};
  const Vector3d eye = on_dome(0, 0, 450);
  const SampleSet texels = texture_samples(scene, eye, tf, 2, 0);
  const ShadowMap se = scene.shadow_map(on_dome(60, 0), 0.2, 0);
  const ShadowMap sw = scene.shadow_map(on_dome(60, 180), 0.2, 0);
  const double I = kPi * 300 * 300;
  const Image east = texels.shade({on_dome(60, 0), I, &se});
  const Image west = texels.shade({on_dome(60, 180), I, &sw});
  std::vector<double> diff, facing_east;
  for (int r = 0; r < tf.height(); ++r)
    for (int c = 0; c < tf.width(); ++c) {
      const Eigen::Vector2d p = tf.mm_from_texel(c, r);
      diff.push_back(east.at(c, r, 1) - west.at(c, r, 1));
      facing_east.push_back(m.normal(p.x(), p.y()).x());
    }
  const double corr = correlation(diff, facing_east);
  INFO("correlation of (east - west) brightness with the normal's x: " << corr);
  CHECK(corr > 0.6);
}

TEST_CASE("the texture changes with the view, not only in brightness", "[sim][render]") {
  const Scene& scene = pebble_scene();
  TextureFrame tf{scene.board().sample, 2};
  const Vector3d light = on_dome(30, 90);
  const ShadowMap s = scene.shadow_map(light, 0.2, 0);
  const PointLight L{light, kPi * 300 * 300, &s};
  const Image top = texture_samples(scene, on_dome(0, 0, 450), tf, 2, 0).shade(L);
  const Image again = texture_samples(scene, on_dome(0, 0, 450), tf, 2, 0).shade(L);
  const Image side = texture_samples(scene, on_dome(60, 0, 450), tf, 2, 0).shade(L);
  CHECK(top.pixels == again.pixels);  // deterministic
  double mt = 0, ms = 0;
  for (size_t k = 0; k < top.pixels.size(); ++k) mt += top.pixels[k], ms += side.pixels[k];
  double sq = 0;
  for (size_t k = 0; k < top.pixels.size(); ++k) {
    const double d = top.pixels[k] / mt - side.pixels[k] / ms;
    sq += d * d;
  }
  const double rel = std::sqrt(sq / double(top.pixels.size())) / (1.0 / double(top.pixels.size()));
  INFO("relative RMS difference after matching brightness: " << rel);
  CHECK(rel > 0.15);
}

TEST_CASE("built-in materials: relief as documented, below the sheet, varied albedo", "[sim][material]") {
  const std::map<std::string, std::pair<double, double>> relief = {
      {"pebbles", {1.6, 2.0}}, {"coins", {1.2, 1.6}}, {"cloth", {0.25, 0.45}}};
  for (const auto& name : material_names()) {
    if (name == "white") continue;  // the flat reference, below
    MaterialOptions o;
    o.name = name;
    o.spacing_mm = 0.1;
    const MaterialField m = make_material(o, {-20, -20, 20, 20});
    INFO(name);
    CHECK(-m.min_height() >= relief.at(name).first);
    CHECK(-m.min_height() <= relief.at(name).second);
    float top = -1e9f, lo_albedo = 1e9f, hi_albedo = -1e9f;
    for (double y = -20; y <= 20; y += 0.37)
      for (double x = -20; x <= 20; x += 0.37) {
        top = std::max(top, m.height(x, y));
        const float a = m.surface(x, y).albedo.mean();
        lo_albedo = std::min(lo_albedo, a), hi_albedo = std::max(hi_albedo, a);
      }
    CHECK(top <= -o.top_gap_mm + 1e-6);
    CHECK(top > -o.top_gap_mm - 0.2);
    CHECK(hi_albedo > 2 * lo_albedo);  // spatially varying, not a flat colour
  }
  CHECK_THROWS_WITH(make_material({.name = "velvet"}, {-1, -1, 1, 1}),
                    Catch::Matchers::Contains("unknown material 'velvet'"));
}

TEST_CASE("built-in materials: white is a flat, grey Lambertian reference of the configured albedo", "[sim][material]") {
  MaterialOptions o;
  o.name = "white";
  o.spacing_mm = 0.1;
  o.white_albedo = 0.97;
  const MaterialField m = make_material(o, {-20, -20, 20, 20});
  CHECK(m.min_height() == Approx(-o.top_gap_mm).margin(1e-7));
  for (double y = -27; y <= 27; y += 0.73)
    for (double x = -27; x <= 27; x += 0.73) {
      REQUIRE(m.height(x, y) == Approx(-o.top_gap_mm).margin(1e-7));
      REQUIRE(m.normal(x, y).isApprox(Eigen::Vector3f::UnitZ()));
      const SurfacePoint sp = m.surface(x, y);
      REQUIRE(sp.albedo.isApprox(Eigen::Vector3f::Constant(0.97f)));
      REQUIRE(sp.ks.isZero());
    }
  o.white_albedo = 0;
  CHECK_THROWS_WITH(make_material(o, {-1, -1, 1, 1}), Catch::Matchers::Contains("white_albedo"));
}
