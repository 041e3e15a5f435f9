// Mirror spheres and LED position jitter (light calibration's photos): the reflection law at the
// truth's highlight point, the rendered highlight where the truth puts it, the silhouette against
// the analytic cone, true vs nominal LED positions, and nothing changed without spheres.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <vector>

#include <catch2/catch.hpp>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "core/direction.hpp"
#include "core/image.hpp"
#include "core/session.hpp"
#include "sim/mirror_spheres.hpp"
#include "sim/random.hpp"
#include "sim/render.hpp"
#include "sim/sim_capture.hpp"
#include "support/sim_fixture.hpp"
#include "support/temp_dir.hpp"
#include "truth/ground_truth.hpp"

using namespace btfkit;
using namespace btfkit::sim;
using Catch::Matchers::Contains;
using Eigen::Vector2d;
using Eigen::Vector3d;

namespace {

// One view at the normal, noise-free and sharp, two default spheres, no bloom.
SimConfig sphere_config() {
  SimConfig c = test::small_sim_config();
  c.camera.width = 480;
  c.camera.height = 360;
  c.camera.blur_sigma_px = 0;
  c.sensor.noise = false;
  c.views = {1, 0, {}};
  c.dome.layout = {5, 50, {}};
  c.spheres.emplace();
  c.spheres->bloom_fraction = 0;
  return c;
}

std::map<long, std::string> checksums(const std::filesystem::path& dir) {
  std::map<long, std::string> m;
  for (const auto& f : read_session(dir, {.check_files = true, .verify_checksums = true}).frames) m[f.frame] = f.sha256;
  return m;
}

// Captures `c` and measures each highlight: the centroid of the green values above 1 % of the peak
// within its sphere's disc (the centre's projection, ~ its radius in pixels), which must be below
// full scale. Returns each one's distance from the truth's highlight pixel, in pixels.
std::vector<double> highlight_errors_px(const SimConfig& c, const std::filesystem::path& dir) {
  run_sim_capture(c, dir, {.enabled = false});
  const Session s = read_session(dir);
  const truth::GroundTruth truth = truth::read_ground_truth(dir);
  const double r_px = c.spheres->radius_mm * truth.header.camera.fx / 430;
  std::vector<double> errors;
  for (const FrameRecord& f : s.frames) {
    const truth::FrameTruth& t = truth.frame(f.frame);
    REQUIRE(t.highlights_px.size() == 2);
    REQUIRE(t.sphere_centres_px.size() == 2);
    const Image photo = load_image(s.dir / f.file);
    for (size_t k = 0; k < 2; ++k) {
      REQUIRE(t.sphere_centres_px[k]);
      REQUIRE(t.highlights_px[k]);
      const Vector2d c0 = *t.sphere_centres_px[k];
      auto in_disc = [&](int x, int y) { return (Vector2d(x, y) - c0).norm() < r_px; };
      float peak = 0;
      for (int y = 0; y < photo.height; ++y)
        for (int x = 0; x < photo.width; ++x)
          if (in_disc(x, y)) peak = std::max(peak, photo.at(x, y, 1));
      REQUIRE(peak > 0.1f);
      REQUIRE(peak < 0.999f);
      double sw = 0;
      Vector2d sp(0, 0);
      for (int y = 0; y < photo.height; ++y)
        for (int x = 0; x < photo.width; ++x)
          if (in_disc(x, y) && photo.at(x, y, 1) > 0.01 * peak) {
            sw += photo.at(x, y, 1);
            sp += photo.at(x, y, 1) * Vector2d(x, y);
          }
      errors.push_back((sp / sw - *t.highlights_px[k]).norm());
      UNSCOPED_INFO("frame " << f.frame << " sphere " << k << ": centroid " << (sp / sw).transpose() << ", truth "
                             << t.highlights_px[k]->transpose());
    }
  }
  return errors;
}

}  // namespace

TEST_CASE("mirror spheres: the highlight point obeys the reflection law", "[sim][spheres]") {
  const MirrorSphere s{Vector3d(30, -5, 12.7), 12.7};
  int solved = 0;
  for (int k = 0; k < 200; ++k) {
    const auto u = [&](int i) { return uniform01(hash_combine(std::uint64_t(k), std::uint64_t(i))); };
    const Vector3d eye = 450 * direction_from_spherical({deg_to_rad(60 * u(1)), 2 * kPi * u(2)});
    const Vector3d led = 300 * direction_from_spherical({deg_to_rad(80 * u(3)), 2 * kPi * u(4)});
    const auto p = reflection_point(s, eye, led);
    if (!p) continue;
    ++solved;
    const Vector3d n = (*p - s.centre_mm) / s.radius_mm;
    const Vector3d to_eye = (eye - *p).normalized(), to_led = (led - *p).normalized();
    CHECK(std::abs((*p - s.centre_mm).norm() - s.radius_mm) < 1e-9);
    CHECK(n.cross(to_eye + to_led).norm() / (to_eye + to_led).norm() < 1e-9);  // n bisects them
    CHECK(std::abs(n.dot(to_eye) - n.dot(to_led)) < 1e-9);
    // The mirror sends the camera's ray towards the LED.
    CHECK(reflect(-to_eye, n).dot(to_led) > 1 - 1e-12);
  }
  CHECK(solved > 150);
}

TEST_CASE("mirror spheres: the rendered highlight lies where the truth puts it", "[sim][spheres]") {
  test::TempDir dir("spheres-highlight");
  SimConfig c = sphere_config();
  c.camera.supersampling = 8;
  c.spheres->led_radius_mm = 20;  // a highlight of ~1.5 px, resolved by 8 x 8 sub-samples
  c.spheres->environment = 0;
  c.sensor.exposure_us = 200;     // the highlight below full scale: its centroid is unclipped
  const std::vector<double> e = highlight_errors_px(c, dir / "s");
  CHECK(e.size() == 10);
  for (double d : e) CHECK(d < 0.15);  // ~0.03 px measured
}

TEST_CASE("mirror spheres: a blurred highlight of a pixel or less is not locked to the pixel grid", "[sim][spheres]") {
  // A lens blurs before the pixels integrate: a highlight smaller than a pixel, blurred, has its
  // centroid where the reflection puts it, not at the centre of the pixel it falls in.
  test::TempDir dir("spheres-locking");
  SimConfig c = sphere_config();
  c.camera.supersampling = 8;
  c.camera.blur_sigma_px = 0.5;
  c.spheres->environment = 0;
  c.sensor.exposure_us = 40;  // below full scale: the centroid is unclipped
  const std::vector<double> e = highlight_errors_px(c, dir / "s");
  CHECK(e.size() == 10);
  // Measured: within 0.060 px, the jittered sub-samples' noise (0.025 px at 16 x 16); blurred
  // after the pixels integrate, within 0.29 px at 8 x 8 and at 16 x 16 alike.
  for (double d : e) CHECK(d < 0.1);
  WARN("highlight centroids within " << *std::max_element(e.begin(), e.end()) << " px of the truth");
}

TEST_CASE("mirror spheres: the silhouette is the sphere's tangent cone", "[sim][spheres]") {
  test::TempDir dir("spheres-silhouette");
  SimConfig c = sphere_config();
  c.dome.layout = {1, 0, {}};
  c.spheres->environment = 10;  // the mirror saturates everywhere; the board never does
  run_sim_capture(c, dir / "s", {.enabled = false});
  const Session s = read_session(dir / "s");
  const truth::GroundTruth truth = truth::read_ground_truth(dir / "s");
  const truth::FrameTruth& t = truth.frame(0);
  const CameraModel& cam = truth.header.camera;
  const Image photo = load_image(s.dir / s.frames[0].file);
  const Vector3d eye = t.pose.centre();
  const auto centres = c.sphere_centres();
  long inside = 0, outside = 0, wrong = 0;
  for (int y = 0; y < photo.height; ++y)
    for (int x = 0; x < photo.width; ++x) {
      const Vector3d ray = (t.pose.R.transpose() * cam.unproject(Vector2d(x, y))).normalized();
      // Angle between the pixel's ray and the nearest cone's edge, in pixels (ray angle x focal).
      double margin = 1e9;
      for (const Vector3d& ctr : centres) {
        const Vector3d to_c = ctr - eye;
        const double alpha = std::acos(std::clamp(ray.dot(to_c.normalized()), -1.0, 1.0));
        const double beta = std::asin(c.spheres->radius_mm / to_c.norm());
        const double m = (alpha - beta) * cam.fx;  // < 0: inside
        if (std::abs(m) < std::abs(margin)) margin = m;
      }
      if (std::abs(margin) < 1.0) continue;  // edge pixels mix both
      const float v = photo.at(x, y, 1);
      if (margin < 0) {
        ++inside;
        wrong += v < 0.999f;
      } else {
        ++outside;
        wrong += v > 0.95f;
      }
    }
  INFO("inside " << inside << ", outside " << outside);
  CHECK(inside > 2000);
  CHECK(outside > 50000);
  CHECK(wrong == 0);
  // The default spheres leave most tags of the ring free.
  CHECK(centres.size() == 2);
}

TEST_CASE("LED position jitter: nominal in the session, true in the truth and the shading", "[sim][spheres]") {
  test::TempDir dir("led-jitter");
  SimConfig c = test::small_sim_config();
  c.views = {1, 0, {}};
  c.dome.layout = {16, 70, {}};
  c.dome.position_jitter_mm = 3;
  c.sensor.noise = false;
  run_sim_capture(c, dir / "s", {.enabled = false});
  const Session s = read_session(dir / "s");
  const truth::GroundTruth truth = truth::read_ground_truth(dir / "s");
  const auto nominal_dirs = c.dome.layout.directions();
  const auto& true_pos = truth.header.extra.at("led_positions_mm");
  REQUIRE(true_pos.size() == 16);
  double ss = 0;
  for (size_t i = 0; i < 16; ++i) {
    CHECK((s.header.lights[i].position_mm - c.dome.radius_mm * nominal_dirs[i]).norm() < 1e-9);
    const Vector3d p(true_pos[i][0].get<double>(), true_pos[i][1].get<double>(), true_pos[i][2].get<double>());
    ss += (p - s.header.lights[i].position_mm).squaredNorm();
  }
  const double sigma = std::sqrt(ss / 48);
  INFO("per-axis RMS offset " << sigma << " mm");
  CHECK(sigma > 2.0);
  CHECK(sigma < 4.2);
  // The truth's ideal texture is the scene shaded by the LED at its true position.
  const Board board = make_ring_board(c.board);
  const Scene scene(board, make_material(c.material, board.sample));
  for (const FrameRecord& r : s.frames) {
    if (r.frame != 0 && r.frame != 7) continue;
    const long frame = r.frame;
    const truth::FrameTruth& t = truth.frame(frame);
    const Vector3d p(true_pos[size_t(r.light)][0].get<double>(), true_pos[size_t(r.light)][1].get<double>(),
                     true_pos[size_t(r.light)][2].get<double>());
    CHECK((t.light_pos_mm - p).norm() < 1e-12);  // turntable at 0: sample frame = rig frame
    CHECK((r.light_pos_mm - s.header.lights[size_t(r.light)].position_mm).norm() < 1e-12);  // the journal: nominal
    const SampleSet texels = texture_samples(scene, t.pose.centre(), truth.header.texture, c.truth_supersampling, 2);
    const ShadowMap shadows = scene.shadow_map(p, c.shadow_spacing_mm, 2);
    const ShadowMap nominal_shadows = scene.shadow_map(r.light_pos_mm, c.shadow_spacing_mm, 2);
    const double I = c.dome.intensity * kPi * c.dome.radius_mm * c.dome.radius_mm;
    const Image at_true = texels.shade(PointLight{p, I, &shadows});
    const Image at_nominal = texels.shade(PointLight{r.light_pos_mm, I, &nominal_shadows});
    const Image ideal = load_image(truth.dir / t.texture_file);
    const double k = c.sensor.value_per_radiance();
    double err_true = 0, err_nominal = 0, sum = 0;
    for (size_t i = 0; i < ideal.pixels.size(); ++i) {
      err_true += std::abs(ideal.pixels[i] - k * at_true.pixels[i]);
      err_nominal += std::abs(ideal.pixels[i] - k * at_nominal.pixels[i]);
      sum += ideal.pixels[i];
    }
    INFO("frame " << frame << ": relative error at the true position " << err_true / sum << ", at the nominal "
                  << err_nominal / sum);
    CHECK(err_true / sum < 1e-6);
    CHECK(err_nominal / sum > 1e-3);
  }
}

TEST_CASE("mirror spheres: none configured changes nothing", "[sim][spheres]") {
  test::TempDir dir("spheres-none");
  const SimConfig plain = test::small_sim_config();
  SimConfig empty = plain;
  nlohmann::json j = {{"spheres", {{"centres_mm", nlohmann::json::array()}}}, {"lights", {{"position_jitter_mm", 0}}}};
  update_from_json(empty, j);
  REQUIRE(empty.spheres);
  CHECK(empty.sphere_centres().empty());
  run_sim_capture(plain, dir / "plain", {.enabled = false});
  run_sim_capture(empty, dir / "empty", {.enabled = false});
  CHECK(checksums(dir / "plain") == checksums(dir / "empty"));
  const truth::GroundTruth a = truth::read_ground_truth(dir / "plain"), b = truth::read_ground_truth(dir / "empty");
  CHECK(a.header.extra == b.header.extra);
  CHECK_FALSE(a.header.extra.contains("led_positions_mm"));
  for (const auto& [frame, t] : a.frames) {
    CHECK(t.highlights_px.empty());
    CHECK(nlohmann::json(t) == nlohmann::json(b.frame(frame)));
    CHECK(load_image(a.dir / t.texture_file).pixels == load_image(b.dir / b.frame(frame).texture_file).pixels);
  }
  // The stored configuration of a plain run names neither: its session.json is as before.
  const nlohmann::json stored = plain;
  CHECK_FALSE(stored.contains("spheres"));
  CHECK_FALSE(stored["lights"].contains("position_jitter_mm"));
}

TEST_CASE("mirror spheres: configuration, defaults and errors", "[sim][spheres][config]") {
  auto parse = [](const nlohmann::json& j) {
    SimConfig c;
    update_from_json(c, j);
    c.validate();
    return c;
  };
  const SimConfig d = parse({{"spheres", nlohmann::json::object()}});
  const auto centres = d.sphere_centres();
  REQUIRE(centres.size() == 2);
  for (const Vector3d& p : centres) {
    CHECK(p.z() == Approx(12.7));
    // Outside the window, on the sheet, clear of the window by the sphere's radius.
    CHECK(std::abs(p.x()) - 12.7 > d.board.sample_width_mm / 2);
  }
  CHECK(centres[0].x() == Approx(-centres[1].x()));
  const SimConfig e = parse({{"spheres", {{"radius_mm", 10}, {"centres_mm", {{30, 30, 10}, {-30, -30, 11}}},
                                          {"bloom", {{"sigma_px", 3}, {"fraction", 0.05}}}}},
                             {"lights", {{"position_jitter_mm", 2}}}});
  SimConfig round;
  update_from_json(round, nlohmann::json(e));
  REQUIRE(round.spheres);
  CHECK(round.sphere_centres() == e.sphere_centres());
  CHECK(round.spheres->bloom_sigma_px == 3);
  CHECK(round.spheres->bloom_fraction == 0.05);
  CHECK(round.dome.position_jitter_mm == 2);
  CHECK_THROWS_WITH(parse({{"spheres", {{"radius", 3}}}}), Contains("unknown field 'spheres.radius'"));
  CHECK_THROWS_WITH(parse({{"spheres", {{"bloom", {{"sigma", 3}}}}}}), Contains("unknown field 'spheres.bloom.sigma'"));
  CHECK_THROWS_WITH(parse({{"spheres", {{"radius_mm", 0}}}}), Contains("spheres.radius_mm"));
  CHECK_THROWS_WITH(parse({{"spheres", {{"centres_mm", {{0, 50, 5}}}}}}), Contains("above the board plane"));
  CHECK_THROWS_WITH(parse({{"spheres", {{"centres_mm", {{0, 50, 13}, {10, 50, 13}}}}}}), Contains("overlaps"));
  CHECK_THROWS_WITH(parse({{"spheres", {{"centres_mm", {{0, 50}}}}}}), Contains("[x, y, z]"));
  nlohmann::json nine = nlohmann::json::array();
  for (int i = 0; i < 9; ++i) nine.push_back({-200 + 30 * i, 60, 12.7});
  CHECK_THROWS_WITH(parse({{"spheres", {{"centres_mm", nine}}}}), Contains("at most 8"));
  CHECK_THROWS_WITH(parse({{"spheres", {{"reflectance", 1.5}}}}), Contains("reflectance"));
  CHECK_THROWS_WITH(parse({{"lights", {{"position_jitter_mm", -1}}}}), Contains("position_jitter_mm"));
}

TEST_CASE("bloom spreads a fraction of the energy above full scale", "[sim][spheres]") {
  Image img(41, 41, 1);
  for (float& v : img.pixels) v = 0.5f;
  Image same = img;
  add_bloom(same, 1.0, 2, 0.1);
  CHECK(same.pixels == img.pixels);  // nothing above full scale
  img.pixels[20 * 41 + 20] = 101;
  add_bloom(img, 1.0, 2, 0.1);
  double added = 0;
  for (size_t i = 0; i < img.pixels.size(); ++i) added += img.pixels[i] - (i == 20 * 41 + 20 ? 101 : 0.5);
  CHECK(added == Approx(10).epsilon(1e-4));  // 0.1 of the 100 above full scale
  CHECK(img.at(18, 20, 0) == Approx(img.at(22, 20, 0)));
  CHECK(img.at(20, 17, 0) > 0.5f);
}

TEST_CASE("truth records: highlights and sphere centres, null when hidden", "[sim][spheres]") {
  truth::FrameTruth t;
  t.texture_file = "textures/000000.exr";
  const nlohmann::json plain = t;
  CHECK_FALSE(plain.contains("highlights_px"));  // older readers and records: absent
  t.highlights_px = {Vector2d(10.25, 20.5), std::nullopt};
  t.sphere_centres_px = {Vector2d(1, 2), Vector2d(3, 4)};
  const nlohmann::json j = t;
  CHECK(j["highlights_px"][1].is_null());
  const truth::FrameTruth back = j.get<truth::FrameTruth>();
  REQUIRE(back.highlights_px.size() == 2);
  CHECK(*back.highlights_px[0] == Vector2d(10.25, 20.5));
  CHECK_FALSE(back.highlights_px[1]);
  CHECK(back.sphere_centres_px == t.sphere_centres_px);
  CHECK(plain.get<truth::FrameTruth>().highlights_px.empty());
}
