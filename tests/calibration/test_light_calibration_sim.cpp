// Light calibration on the simulator's sphere captures, against its truth: chrome spheres on the
// board, LEDs 3 mm (1 sigma per axis) off their nominal positions, noise, a black level and
// blooming highlights; one camera at the normal.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <nlohmann/json.hpp>

#include "acquisition/rig_file.hpp"
#include "calibration/light_calibration.hpp"
#include "core/json_io.hpp"
#include "sim/sim_capture.hpp"
#include "support/light_sim.hpp"
#include "support/temp_dir.hpp"
#include "truth/ground_truth.hpp"

using namespace btfkit;
namespace fs = std::filesystem;

namespace {

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
  return v[v.size() / 2];
}

struct Errors {
  double worst_sphere = 0, worst_highlight_px = 0;
  std::vector<double> pos, dir, nominal;
  std::vector<bool> poorly_placed;  // flagged: position_sigma_mm beyond the options' bound
  std::vector<double> sigma;        // position_sigma_mm
  std::vector<int> led;
};

// Calibrates the session and compares with its truth.
Errors calibrate_and_compare(const fs::path& session, calibration::LightCalibration* out = nullptr) {
  const Session s = read_session(session);
  const truth::GroundTruth truth = truth::read_ground_truth(session);
  const calibration::SessionLightPhotos in = calibration::session_light_photos(s, -1);
  const CameraModel& cam = s.header.camera(in.camera).model;
  calibration::LightCalibrationOptions o;
  o.spheres.radius_mm = 12.7;
  o.spheres.count = int(truth.header.extra["spheres"].size());
  const calibration::LightCalibration cal = calibration::calibrate_lights(in.photos, s.board, cam, o, &in.nominal);
  Errors e;
  REQUIRE(int(cal.spheres.size()) == o.spheres.count);
  std::vector<int> match;  // the true sphere of each found one
  for (const auto& f : cal.spheres) {
    double nearest = INFINITY;
    int which = 0;
    for (size_t t = 0; t < truth.header.extra["spheres"].size(); ++t) {
      const double d = (f.sphere.centre - test::truth_vec3(truth.header.extra["spheres"][t]["centre_mm"])).norm();
      if (d < nearest) nearest = d, which = int(t);
    }
    e.worst_sphere = std::max(e.worst_sphere, nearest);
    match.push_back(which);
  }
  // Every LED located with a position; its highlights where the truth puts them.
  REQUIRE(cal.located == long(in.photos.size()));
  REQUIRE(cal.positions == long(in.photos.size()));
  const nlohmann::json true_leds = truth.header.extra["led_positions_mm"];
  for (const auto& l : cal.leds) {
    const Eigen::Vector3d t = test::truth_vec3(true_leds[size_t(l.led)]);
    e.pos.push_back((*l.position - t).norm());
    e.dir.push_back(test::angle_deg(l.direction, t));
    e.nominal.push_back((in.nominal.at(l.led) - t).norm());
    e.poorly_placed.push_back(l.position_sigma_mm > o.max_position_sigma_mm);
    e.sigma.push_back(l.position_sigma_mm);
    e.led.push_back(l.led);
    const auto frame = std::find_if(s.frames.begin(), s.frames.end(), [&](const FrameRecord& f) { return f.light == l.led; });
    REQUIRE(frame != s.frames.end());
    const truth::FrameTruth& ft = truth.frame(frame->frame);
    REQUIRE(l.highlight_px.size() == cal.spheres.size());
    for (size_t k = 0; k < cal.spheres.size(); ++k)
      if (l.highlight_px[k] && ft.highlights_px[size_t(match[k])])
        e.worst_highlight_px = std::max(e.worst_highlight_px, (*l.highlight_px[k] - *ft.highlights_px[size_t(match[k])]).norm());
  }
  if (out) *out = cal;
  return e;
}

}  // namespace

TEST_CASE("light calibration on simulated sphere captures: spheres, LED directions and positions against the truth",
          "[lights][sim][heavy]") {
  test::TempDir dir("lights-sim");
  // Two spheres on the board (the sim's default places, 79 mm apart along x).
  sim::SimConfig c = test::light_sim_config(12);
  sim::run_sim_capture(c, dir.path / "two", {.enabled = false});
  calibration::LightCalibration cal;
  const Errors two = calibrate_and_compare(dir.path / "two", &cal);
  // Three: one more off their line.
  const Eigen::Vector3d a = c.sphere_centres().front();
  c.spheres->centres_mm = std::vector<Eigen::Vector3d>{a, -a + 2 * a.z() * Eigen::Vector3d::UnitZ(),
                                                       {-0.84 * a.x(), 0.84 * a.x(), a.z()}};
  sim::run_sim_capture(c, dir.path / "three", {.enabled = false});
  const Errors three = calibrate_and_compare(dir.path / "three");
  for (const auto* e : {&two, &three}) {
    std::printf("lights (sim, %s spheres): centres within %.3f mm, highlights within %.3f px; LED directions within %.3f "
                "deg (median %.3f); positions median %.2f mm, max %.2f mm (nominal ones: median %.2f mm)\n",
                e == &two ? "two" : "three", e->worst_sphere, e->worst_highlight_px,
                *std::max_element(e->dir.begin(), e->dir.end()), median(e->dir), median(e->pos),
                *std::max_element(e->pos.begin(), e->pos.end()), median(e->nominal));
    for (size_t i = 0; i < e->pos.size(); ++i)
      if (e->poorly_placed[i]) std::printf("  flagged as poorly placed: LED %d, +-%.1f mm, %.2f mm off\n", e->led[i], e->sigma[i], e->pos[i]);
    // The bounds are 0.2 mm, 0.5 degrees and 3 mm; these are 2-3 times what is measured
    // (0.022 mm, 0.054 px, 0.054 degrees, median 0.38 mm), so that a regression shows.
    CHECK(e->worst_sphere < 0.05);
    CHECK(e->worst_highlight_px < 0.12);
    CHECK(*std::max_element(e->dir.begin(), e->dir.end()) < 0.15);
    CHECK(median(e->pos) < 1);
    CHECK(median(e->pos) < median(e->nominal) / 3);  // the calibration finds where the LEDs really are
    CHECK(*std::max_element(e->pos.begin(), e->pos.end()) < 3);
  }
  // Three spheres fix every LED well; with two, those in line with the spheres are flagged as less
  // certain (docs/calibration.md), and still within 3 mm (1.77 mm measured).
  CHECK(std::none_of(three.poorly_placed.begin(), three.poorly_placed.end(), [](bool b) { return b; }));
  CHECK(std::any_of(two.poorly_placed.begin(), two.poorly_placed.end(), [](bool b) { return b; }));

  // lights.json as a rig file reads it: the measured positions in LED order.
  write_json_file(dir.path / "lights.json", calibration::lights_json(cal, 12.7));
  const std::vector<Eigen::Vector3d> read = acquisition::read_lights_file(dir.path / "lights.json", 0);
  REQUIRE(read.size() == cal.leds.size());
  for (const auto& l : cal.leds) CHECK((read[size_t(l.led)] - *l.position).norm() < 1e-9);
}

TEST_CASE("light calibration on a session of exposure brackets: each LED's bracket merged, nothing clipped",
          "[lights][sim]") {
  test::TempDir dir("lights-brackets");
  const sim::SimConfig c = test::light_sim_config(6, 4);
  sim::SimRunOptions bracket;
  bracket.exposures_us = {30000, 300, 3};
  bracket.dark_frames = 1;
  sim::run_sim_capture(c, dir.path / "s", {.enabled = false}, bracket);
  const Session s = read_session(dir.path / "s");
  const truth::GroundTruth truth = truth::read_ground_truth(dir.path / "s");
  REQUIRE(s.frames.size() == 6 * 3 + 3);  // three exposures per LED, a dark frame per exposure
  const calibration::SessionLightPhotos in = calibration::session_light_photos(s, -1);
  REQUIRE(in.photos.size() == 6);
  CHECK(in.brackets == 6);
  // The merged photo: radiance per microsecond, the highlights far above the board and unclipped.
  const Image merged = in.photos.front().prepare();
  float peak = 0;
  for (float v : merged.pixels) peak = std::max(peak, v);
  const double full_scale_at_30ms = 1.0 / 30000;
  CHECK(peak > 100 * full_scale_at_30ms);
  const calibration::LightCalibration cal =
      calibration::calibrate_lights(in.photos, s.board, s.header.camera(in.camera).model, {}, &in.nominal);
  CHECK(cal.located == 6);
  CHECK(cal.positions == 6);
  for (const auto& l : cal.leds)
    CHECK(test::angle_deg(l.direction, test::truth_vec3(truth.header.extra["led_positions_mm"][size_t(l.led)])) < 0.2);
}
