// Light calibration on the simulator's sphere captures, against its truth: two chrome spheres on
// the board, LEDs 3 mm (1 sigma per axis) off their nominal positions, noise, a black level and
// blooming highlights; one camera at the normal.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <nlohmann/json.hpp>

#include "calibration/light_calibration.hpp"
#include "core/ground_truth.hpp"
#include "core/session.hpp"
#include "sim/sim_capture.hpp"
#include "support/sim_fixture.hpp"

using namespace btfkit;
namespace fs = std::filesystem;

TEST_CASE("light calibration on simulated sphere captures: spheres, LED directions and positions against the truth",
          "[lights][sim]") {
  test::TempDir dir("lights-sim");
  sim::SimConfig c;
  c.camera.width = 1280;
  c.camera.height = 960;
  c.camera.supersampling = 3;
  c.views = {1, 0, {}};
  c.dome.layout = {12, 70, {}};
  c.dome.position_jitter_mm = 3;
  c.sensor.exposure_us = 30000;
  c.sensor.black_level = 0.01;
  c.spheres = sim::SimSpheresConfig{};
  c.truth_texels_per_mm = 1;
  c.truth_supersampling = 1;
  sim::run_sim_capture(c, dir.path / "s", {.enabled = false});
  const Session s = read_session(dir.path / "s");
  const GroundTruth truth = read_ground_truth(dir.path / "s");

  std::vector<calibration::LightPhoto> photos;
  std::map<int, Eigen::Vector3d> nominal;
  for (const auto& f : s.frames) {
    photos.push_back({s.dir / f.file, f.file, f.light, {}});
    nominal[f.light] = f.light_pos_mm;
  }
  calibration::LightCalibrationOptions o;
  o.spheres.radius_mm = 12.7;
  o.spheres.count = 2;
  const calibration::LightCalibration cal =
      calibration::calibrate_lights(photos, s.board, s.header.cameras.front().model, o, &nominal);

  // Sphere centres.
  const nlohmann::json true_spheres = truth.header.extra["spheres"];
  REQUIRE(cal.spheres.size() == 2);
  double worst_sphere = 0;
  for (const auto& f : cal.spheres) {
    double nearest = INFINITY;
    for (const auto& t : true_spheres)
      nearest = std::min(nearest, (f.sphere.centre - Eigen::Vector3d(t["centre_mm"][0], t["centre_mm"][1], t["centre_mm"][2])).norm());
    worst_sphere = std::max(worst_sphere, nearest);
  }
  // LEDs: every one located, with a position; its direction from the sample centre and its position.
  const nlohmann::json true_leds = truth.header.extra["led_positions_mm"];
  REQUIRE(cal.located == 12);
  REQUIRE(cal.positions == 12);
  std::vector<double> pos_err, dir_err, nominal_err;
  for (const auto& l : cal.leds) {
    const Eigen::Vector3d t(true_leds[size_t(l.led)][0], true_leds[size_t(l.led)][1], true_leds[size_t(l.led)][2]);
    pos_err.push_back((*l.position - t).norm());
    dir_err.push_back(std::acos(std::clamp(l.direction.dot(t.normalized()), -1.0, 1.0)) * 180 / M_PI);
    nominal_err.push_back((nominal.at(l.led) - t).norm());
  }
  auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  const double max_dir = *std::max_element(dir_err.begin(), dir_err.end());
  const double max_pos = *std::max_element(pos_err.begin(), pos_err.end());
  std::printf("lights (sim): sphere centres within %.3f mm; LED directions within %.3f deg (median %.3f); positions "
              "median %.2f mm, max %.2f mm (nominal ones: median %.2f mm)\n",
              worst_sphere, max_dir, median(dir_err), median(pos_err), max_pos, median(nominal_err));
  CHECK(worst_sphere < 0.2);
  CHECK(max_dir < 0.5);
  CHECK(median(pos_err) < 3);
  CHECK(median(pos_err) < median(nominal_err));  // the calibration finds where the LEDs really are
}
