// Light calibration with bad photos among good ones, each reported by name while the rest is
// calibrated: a sphere taken away, no highlight, two highlights on a sphere, a dark frame, a
// sphere half outside the photo, a radius the silhouettes contradict. And one sphere only.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "calibration/light_calibration.hpp"
#include "core/error.hpp"
#include "sim/sim_capture.hpp"
#include "support/light_sim.hpp"
#include "support/temp_dir.hpp"
#include "truth/ground_truth.hpp"

using namespace btfkit;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

bool has_note(const calibration::LedCalibration& l, const std::string& text) {
  return std::any_of(l.notes.begin(), l.notes.end(), [&](const std::string& n) { return n.find(text) != std::string::npos; });
}

const calibration::LedCalibration& led_of(const calibration::LightCalibration& c, const std::string& photo) {
  for (const auto& l : c.leds)
    if (l.photo == photo) return l;
  FAIL("no result for " << photo);
  throw;
}

// Replaces the pixels of `photo` inside the disc (centre, radius in pixels) by their median.
void paint_out(Image& photo, const Eigen::Vector2d& centre, double radius) {
  for (int c = 0; c < photo.channels; ++c) {
    std::vector<float> v;
    for (int y = 0; y < photo.height; ++y)
      for (int x = 0; x < photo.width; ++x)
        if ((Eigen::Vector2d(x, y) - centre).norm() < radius) v.push_back(photo.at(x, y, c));
    std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
    for (int y = 0; y < photo.height; ++y)
      for (int x = 0; x < photo.width; ++x)
        if ((Eigen::Vector2d(x, y) - centre).norm() < radius) photo.at(x, y, c) = v[v.size() / 2];
  }
}

Image crop_width(const Image& im, int width) {
  Image out(width, im.height, im.channels);
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < width; ++x)
      for (int c = 0; c < im.channels; ++c) out.at(x, y, c) = im.at(x, y, c);
  return out;
}

}  // namespace

TEST_CASE("light calibration: bad photos are named and left out, the rest is calibrated", "[lights][sim]") {
  test::TempDir dir("lights-bad");
  sim::SimConfig c = test::light_sim_config(12, 4);
  sim::run_sim_capture(c, dir.path / "s", {.enabled = false});
  const Session s = read_session(dir.path / "s");
  const truth::GroundTruth truth = truth::read_ground_truth(dir.path / "s");
  // The same rig with sphere 1 taken away.
  c.spheres->centres_mm = std::vector<Eigen::Vector3d>{c.sphere_centres().front()};
  sim::run_sim_capture(c, dir.path / "one", {.enabled = false});
  const Session one = read_session(dir.path / "one");

  calibration::SessionLightPhotos in = calibration::session_light_photos(s, -1);
  REQUIRE(in.photos.size() == 12);
  const CameraModel& cam = s.header.cameras.front().model;
  auto truth_of = [&](int led) -> const truth::FrameTruth& {
    for (const auto& f : s.frames)
      if (f.light == led) return truth.frame(f.frame);
    throw Error("no frame");
  };
  const double disc_px = 0.5 * (cam.fx + cam.fy) * 12.7 / 440;  // about: the spheres' radius in pixels
  // LED 2: sphere 1 gone (its photo from the other rig).
  in.photos[2].path = one.dir / one.frames[2].file;
  REQUIRE(one.frames[2].light == 2);
  // LED 5: no highlight on either sphere (an LED whose reflections were painted out).
  {
    Image p = load_image(in.photos[5].path);
    for (const auto& centre : truth_of(5).sphere_centres_px) paint_out(p, *centre, 0.97 * disc_px);
    save_image(p, dir.path / "no-highlight.exr");
    in.photos[5].path = dir.path / "no-highlight.exr";
  }
  // LED 7: two LEDs on at once (two highlights on each sphere).
  {
    Image p = load_image(in.photos[7].path);
    const Image q = load_image(in.photos[8].path);
    for (size_t k = 0; k < p.pixels.size(); ++k) p.pixels[k] = std::max(p.pixels[k], q.pixels[k]);
    save_image(p, dir.path / "two-leds.exr");
    in.photos[7].path = dir.path / "two-leds.exr";
  }
  // A dark frame given as an LED's photo.
  {
    const Image p(cam.width, cam.height, 3, float(c.sensor.black_level));
    save_image(p, dir.path / "dark.exr");
    in.photos.push_back({dir.path / "dark.exr", "dark.exr", 11, {}, {}});
  }
  // An unreadable file.
  {
    std::ofstream(dir.path / "broken.png") << "not a png";
    in.photos.push_back({dir.path / "broken.png", "broken.png", 11, {}, {}});
  }

  calibration::LightCalibrationOptions o;
  const calibration::LightCalibration cal = calibration::calibrate_lights(in.photos, s.board, cam, o, &in.nominal);
  REQUIRE(cal.spheres.size() == 2);
  CHECK(cal.spheres_left_out.empty());

  const auto& gone = led_of(cal, in.photos[2].name);
  const int taken = cal.spheres[0].sphere.centre.x() < 0 ? 0 : 1;  // the sim kept the one at +x
  INFO(gone.photo << ": " << (gone.notes.empty() ? std::string("no notes") : gone.notes.front()));
  CHECK(has_note(gone, "sphere " + std::to_string(taken) + ": not in this photo"));
  CHECK(gone.located);  // one highlight: a direction
  CHECK_FALSE(gone.position);
  const auto& none = led_of(cal, in.photos[5].name);
  CHECK_FALSE(none.located);
  CHECK(has_note(none, "sphere 0: no highlight"));
  CHECK(has_note(none, "sphere 1: no highlight"));
  const auto& two = led_of(cal, in.photos[7].name);
  CHECK_FALSE(two.located);
  CHECK(has_note(two, "sphere 0: 2 highlights"));
  CHECK(has_note(two, "sphere 1: 2 highlights"));
  const auto& dark = led_of(cal, "dark.exr");
  INFO("dark.exr: " << (dark.notes.empty() ? std::string("no notes") : dark.notes.front()));
  CHECK_FALSE(dark.located);
  CHECK(has_note(dark, "dark"));
  const auto& broken = led_of(cal, "broken.png");
  CHECK_FALSE(broken.located);
  CHECK(has_note(broken, "cannot read the photo"));

  // The others as in a clean capture.
  const nlohmann::json true_leds = truth.header.extra["led_positions_mm"];
  CHECK(cal.located == 10);
  CHECK(cal.positions == 9);
  for (const auto& l : cal.leds) {
    if (!l.position) continue;
    const Eigen::Vector3d t = test::truth_vec3(true_leds[size_t(l.led)]);
    INFO(l.photo);
    // As in a clean capture: within 3 mm, or flagged as poorly placed and within 3 sigma.
    CHECK((*l.position - t).norm() < std::max(3.0, 3 * l.position_sigma_mm));
    CHECK(test::angle_deg(l.direction, t) < 0.5);
    CHECK_FALSE(has_note(l, "left out"));  // (an LED in line with the spheres is flagged, not left out)
  }
  // The direction-only LED, at the nominal distance along its ray.
  CHECK(test::angle_deg(gone.direction, test::truth_vec3(true_leds[2])) < 1);

  // A sphere half outside the photo (the photos and the camera cut through its middle): it is left
  // out, named, and each LED still has a direction from the other.
  {
    const int width = int(std::lround(truth_of(0).sphere_centres_px[0]->x()));
    REQUIRE(width < cam.width);
    CameraModel cut = cam;
    cut.width = width;
    calibration::SessionLightPhotos half = calibration::session_light_photos(s, -1);
    for (auto& p : half.photos) {
      const fs::path to = dir.path / ("cut-" + std::to_string(p.led) + ".exr");
      save_image(crop_width(load_image(p.path), width), to);
      p.path = to;
    }
    const calibration::LightCalibration hc = calibration::calibrate_lights(half.photos, s.board, cut, o, &half.nominal);
    REQUIRE(hc.spheres.size() == 1);
    REQUIRE(hc.spheres_left_out.size() == 1);
    CHECK_THAT(hc.spheres_left_out[0], Contains("found 1 of 2 spheres") && Contains("wholly in the photo"));
    CHECK(hc.located == 12);
    CHECK(hc.positions == 0);
    for (const auto& l : hc.leds) CHECK(test::angle_deg(l.direction, test::truth_vec3(true_leds[size_t(l.led)])) < 1);
  }

  // Radii the silhouettes contradict.
  for (double radius : {10.0, 16.0}) {
    calibration::LightCalibrationOptions wrong = o;
    wrong.spheres.radius_mm = radius;
    CHECK_THROWS_WITH(calibration::calibrate_lights(in.photos, s.board, cam, wrong, &in.nominal),
                      Contains("no sphere could be measured") && Contains("radius"));
  }
}

TEST_CASE("light calibration with one sphere: directions within 1 degree", "[lights][sim][heavy]") {
  test::TempDir dir("lights-one");
  // Stated conditions: (a) a 300 mm dome whose nominal LED positions are within a few mm (the LED
  // is put at the nominal distance along its ray); (b) LEDs 5 m away, with no nominal at all (the
  // ray's own direction: the sphere is 37 mm off the sample centre, 0.4 degrees at 5 m).
  for (double radius : {300.0, 5000.0}) {
    sim::SimConfig c = test::light_sim_config(12, 3);
    c.dome.radius_mm = radius;
    c.spheres->led_radius_mm = 2.5 * radius / 300;  // the same apparent size
    c.spheres->centres_mm = std::vector<Eigen::Vector3d>{c.sphere_centres().front()};
    const fs::path sd = dir.path / std::to_string(int(radius));
    sim::run_sim_capture(c, sd, {.enabled = false});
    const Session s = read_session(sd);
    const truth::GroundTruth truth = truth::read_ground_truth(sd);
    const calibration::SessionLightPhotos in = calibration::session_light_photos(s, -1);
    calibration::LightCalibrationOptions o;
    o.spheres.count = 1;
    const bool far = radius > 1000;
    const calibration::LightCalibration cal =
        calibration::calibrate_lights(in.photos, s.board, s.header.cameras.front().model, o, far ? nullptr : &in.nominal);
    REQUIRE(cal.spheres.size() == 1);
    CHECK(cal.located == 12);
    CHECK(cal.positions == 0);
    double worst = 0;
    for (const auto& l : cal.leds)
      worst = std::max(worst, test::angle_deg(l.direction, test::truth_vec3(truth.header.extra["led_positions_mm"][size_t(l.led)])));
    std::printf("lights (sim, one sphere, LEDs at %.0f mm%s): directions within %.3f deg\n", radius,
                far ? ", no nominal" : ", nominal distance", worst);
    CHECK(worst < 1);
  }
}
