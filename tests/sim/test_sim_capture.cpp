// The simulated capture as a whole: a valid session with consistent truth, reproducible whatever
// the thread count, and nothing written for a bad configuration.
#include <cmath>

#include <catch2/catch.hpp>

#include "core/direction.hpp"
#include "core/error.hpp"
#include "core/session.hpp"
#include "sim/sim_capture.hpp"
#include "support/sim_fixture.hpp"
#include "truth/ground_truth.hpp"

using namespace btfkit;
namespace fs = std::filesystem;

TEST_CASE("sim capture: a complete session with ground truth for every frame", "[sim][capture]") {
  test::TempDir dir("capture");
  sim::SimConfig c = test::small_sim_config();
  // Two LEDs on one ring, placed explicitly so the test knows where they are, and moved off
  // their drawn positions by the rig's jitter: the record holds the nominal direction, the truth
  // the true one, and the two differ.
  c.dome.layout = {0, 0, {{50, 2, 15}}};
  c.dome.radius_mm = 250;
  c.dome.position_jitter_mm = 4;
  const auto summary = sim::run_sim_capture(c, dir.path / "s", {.enabled = false});
  CHECK(summary.captured == 6);
  CHECK(summary.planned == 6);
  const Session s = read_session(dir.path / "s", {.check_files = true, .verify_checksums = true});
  const truth::GroundTruth truth = truth::read_ground_truth(dir.path / "s");
  REQUIRE(s.frames.size() == 6);
  REQUIRE(truth.frames.size() == 6);
  CHECK(s.header.views.size() == 3);
  CHECK(s.header.lights.size() == 2);
  for (const auto& rec : s.frames) {
    const truth::FrameTruth& t = truth.frame(rec.frame);
    CHECK(rec.view == int(rec.frame / 2));
    CHECK(rec.light == int(rec.frame % 2));
    // The nominal view is within the rig's jitter of the true one.
    CHECK(rad_to_deg(angle_between(rec.view_dir, t.view_dir)) < 1.0);
    // Light directions from the rig's geometry, computed here: the LED drawn at theta 50 deg,
    // phi 15 + 180 k deg on a 250 mm dome, seen from the sample centre (the origin).
    const double theta = 50 * M_PI / 180, phi = (15 + 180.0 * rec.light) * M_PI / 180;
    const Eigen::Vector3d nominal_pos =
        250 * Eigen::Vector3d(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta));
    const Eigen::Vector3d sample_centre = Eigen::Vector3d::Zero();
    CHECK((rec.light_pos_mm - nominal_pos).norm() < 1e-9);
    CHECK((rec.light_dir - (nominal_pos - sample_centre).normalized()).norm() < 1e-9);
    // The truth: from the sample centre towards where the LED really is (its true position,
    // within the jitter of the drawn one), not the nominal direction copied.
    // The LED's true position as the truth header lists it for the rig (not the frame's record).
    const auto& led = truth.header.extra.at("led_positions_mm").at(size_t(rec.light));
    const Eigen::Vector3d true_pos(led[0].get<double>(), led[1].get<double>(), led[2].get<double>());
    CHECK((t.light_pos_mm - true_pos).norm() < 1e-9);
    const double moved = (t.light_pos_mm - nominal_pos).norm();
    CHECK(moved > 0.1);
    CHECK(moved < 4 * 5.0);  // a few sigma of a 4 mm jitter per axis
    CHECK((t.light_dir - (true_pos - sample_centre).normalized()).norm() < 1e-9);
    CHECK(rad_to_deg(angle_between(t.light_dir, rec.light_dir)) > 0.01);
    CHECK(rad_to_deg(angle_between(t.light_dir, rec.light_dir)) < rad_to_deg(std::asin(20.0 / 250)));
    // H maps the sample centre to where the true pose projects it.
    const Eigen::Vector3d o = t.homography.col(2);
    const Eigen::Vector3d c_cam = t.pose.t;  // the origin in camera coordinates
    const Eigen::Vector2d expected = truth.header.camera.pixel_from_normalized(
        Eigen::Vector2d(c_cam.x() / c_cam.z(), c_cam.y() / c_cam.z()));
    CHECK((Eigen::Vector2d(o.x() / o.z(), o.y() / o.z()) - expected).norm() < 1e-9);
    const Image tex = load_image(truth.dir / t.texture_file);
    CHECK(tex.width == truth.header.texture.width());
    CHECK(tex.height == truth.header.texture.height());
  }
}

TEST_CASE("sim capture: the ideal texture is what the photo shows at each texel", "[sim][capture]") {
  // Two independent paths: the camera's pixels and the texel rays. Sample the (noise-free) photo
  // where the truth says each texel centre is, and compare with the ideal texture.
  test::TempDir dir("capture-tex");
  sim::SimConfig c = test::small_sim_config();
  c.camera.width = 640;
  c.camera.height = 480;
  c.sensor.noise = false;
  c.camera.blur_sigma_px = 0;
  c.views = {1, 0, {}};
  c.dome.layout = {1, 0, {}};
  c.truth_texels_per_mm = 2;  // a texel covers ~2.4 px: both are averages over similar areas
  sim::run_sim_capture(c, dir.path / "s", {.enabled = false});
  const Session s = read_session(dir.path / "s");
  const truth::GroundTruth truth = truth::read_ground_truth(dir.path / "s");
  const truth::FrameTruth& t = truth.frame(0);
  const Image photo = load_image(s.dir / s.frames[0].file);
  const Image tex = load_image(truth.dir / t.texture_file);
  const CameraModel& cam = truth.header.camera;
  double sum_abs = 0, sum = 0;
  for (int r = 2; r < tex.height - 2; ++r)
    for (int col = 2; col < tex.width - 2; ++col) {
      const Eigen::Vector2d mm = truth.header.texture.mm_from_texel(col, r);
      const Eigen::Vector3d u = t.homography * Eigen::Vector3d(mm.x(), mm.y(), 1);
      const Eigen::Vector2d px = cam.pixel_from_normalized(
          cam.distort(cam.normalized_from_pixel(Eigen::Vector2d(u.x() / u.z(), u.y() / u.z()))));
      const int i = int(std::floor(px.x())), j = int(std::floor(px.y()));
      const double fx = px.x() - i, fy = px.y() - j;
      for (int ch = 0; ch < 3; ++ch) {
        const double v = (photo.at(i, j, ch) * (1 - fx) + photo.at(i + 1, j, ch) * fx) * (1 - fy) +
                         (photo.at(i, j + 1, ch) * (1 - fx) + photo.at(i + 1, j + 1, ch) * fx) * fy;
        sum_abs += std::abs(v - tex.at(col, r, ch));
        sum += tex.at(col, r, ch);
      }
    }
  const double relative = sum_abs / sum;
  INFO("mean |photo - ideal| / mean ideal = " << relative);
  CHECK(relative < 0.05);  // bilinear resampling of a textured surface: ~2.4% measured
}

TEST_CASE("sim capture: identical frames whatever the thread count", "[sim][capture]") {
  test::TempDir dir("capture-threads");
  sim::SimConfig c = test::small_sim_config();
  c.threads = 1;
  sim::run_sim_capture(c, dir.path / "one", {.enabled = false});
  c.threads = 2;
  sim::run_sim_capture(c, dir.path / "two", {.enabled = false});
  c.seed = 2;
  sim::run_sim_capture(c, dir.path / "other", {.enabled = false});
  const Session a = read_session(dir.path / "one"), b = read_session(dir.path / "two"),
                o = read_session(dir.path / "other");
  auto by_frame = [](const Session& s) {
    std::map<long, std::string> m;
    for (const auto& f : s.frames) m[f.frame] = f.sha256;
    return m;
  };
  CHECK(by_frame(a) == by_frame(b));
  CHECK(by_frame(a) != by_frame(o));
}

TEST_CASE("sim capture: a bad configuration writes nothing", "[sim][capture]") {
  test::TempDir dir("capture-bad");
  sim::SimConfig c = test::small_sim_config();
  c.board.family = "tag99h1";
  CHECK_THROWS_WITH(sim::run_sim_capture(c, dir.path / "s", {.enabled = false}),
                    Catch::Matchers::Contains("unknown tag family"));
  CHECK_FALSE(fs::exists(dir.path / "s"));
}
