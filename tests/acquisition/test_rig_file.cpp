#include <fstream>

#include <catch2/catch.hpp>

#include "acquisition/capture_plan.hpp"
#include "acquisition/gpio_dome.hpp"
#include "acquisition/gpio_turntable.hpp"
#include "acquisition/rig_file.hpp"
#include "acquisition/v4l2_camera.hpp"
#include "core/direction.hpp"
#include "support/temp_dir.hpp"

using namespace btfkit;
using namespace btfkit::acquisition;
using Catch::Matchers::Contains;

namespace {
const std::filesystem::path kRigs = std::filesystem::path(BTFKIT_SOURCE_DIR) / "examples" / "rigs";
}

TEST_CASE("capture plans too large to take are refused before they are scheduled", "[acquisition][rig][hostile]") {
  CapturePlan p;
  p.views = {{0, 0}, {0, 90}};
  p.lights = 24;
  p.dark_frames = 2147483647;  // counts that wrapped an int when added to the lights
  CHECK_THROWS_WITH(schedule(p), Contains("capture plan: ") && Contains("frames, more than the 100000000 a session may hold"));
  p.dark_frames = 0;
  p.lights = 70000;
  CHECK_THROWS_WITH(schedule(p), Contains("more than 65535 lights or views"));
  p.lights = 24;
  p.exposures_us = {1000, 4000};
  CHECK(schedule(p).size() == 96);
}

TEST_CASE("rig files: the example simulated rig", "[acquisition][rig]") {
  const RigFile r = read_rig_file(kRigs / "sim-rig.json");
  REQUIRE(r.sim);
  CHECK((*r.sim)["views"]["count"] == 12);
  CHECK(r.plan.exposures_us == std::vector<double>{20000});
  CHECK(r.cameras.empty());
}

TEST_CASE("rig files: the example real rig, its plan and its views", "[acquisition][rig]") {
  const RigFile r = read_rig_file(kRigs / "uvc-gpio-dome.json");
  REQUIRE(r.cameras.size() == 1);
  CHECK(r.cameras[0].model.width == 1920);
  REQUIRE(r.dome);
  REQUIRE(r.dome->leds_mm.size() == 8);  // from dome8.lp, times the radius
  CHECK(r.dome->leds_mm[1].x() == Approx(150).epsilon(1e-5));
  CHECK(r.dome->leds_mm[1].z() == Approx(300 * std::cos(deg_to_rad(30))).epsilon(1e-5));
  // The session's light labels are the .lp file's names, in its order.
  CHECK(r.dome->led_labels == std::vector<std::string>{"N30", "E30", "S30", "W30", "N60", "E60", "S60", "W60"});
  CHECK(r.turntable);
  REQUIRE(r.board);
  const CapturePlan p = real_rig_plan(r);
  CHECK(p.views.size() == 4);  // 4 turntable angles x 1 camera
  CHECK(p.frame_count() == 4 * 3 * (1 + 8));
  const SessionHeader h = real_rig_header(r);
  CHECK(h.planned_frames == p.frame_count());
  REQUIRE(h.lights.size() == 8);
  CHECK(h.lights[0].label == "N30");
  CHECK(h.lights[7].label == "W60");
  CHECK((h.lights[7].position_mm - Eigen::Vector3d(-300 * 0.866025, 0, 150)).norm() < 1e-3);  // the .lp direction, normalised
  REQUIRE(h.views.size() == 4);
  // The camera at theta 30, phi 0; the sample turned by 90 degrees sees it at phi -90.
  const Spherical v = spherical_from_direction(h.views[1].pose.centre().normalized());
  CHECK(rad_to_deg(v.theta) == Approx(30).epsilon(1e-6));
  CHECK(std::remainder(rad_to_deg(v.phi) + 90, 360) == Approx(0).margin(1e-6));
}

TEST_CASE("rig files: errors name the file and the field, .lp files are checked", "[acquisition][rig]") {
  test::TempDir dir("rig");
  std::ofstream(dir / "a.json") << R"({"sim": {}, "plan": {"exposure_us": [1]}})";
  CHECK_THROWS_WITH(read_rig_file(dir / "a.json"), Contains("a.json") && Contains("plan: unknown field 'exposure_us'"));
  std::ofstream(dir / "b.json") << R"({"sim": {}, "cameras": []})";
  CHECK_THROWS_WITH(read_rig_file(dir / "b.json"), Contains("takes its 'cameras' from the sim configuration"));
  std::ofstream(dir / "c.lp") << "3\nL0 0 0 1\nL1 0.6 0 0.8\n";
  CHECK_THROWS_WITH(read_lp_file(dir / "c.lp", 300), Contains("says 3 lights but lists 2"));
  std::ofstream(dir / "d.lp") << "1\nL0 0 0 2\n";
  CHECK_THROWS_WITH(read_lp_file(dir / "d.lp", 300), Contains("d.lp:2:") && Contains("not a unit vector"));
  std::ofstream(dir / "e.json") << R"({"cameras": [{"model_file": "nope.json"}], "dome": {"leds_mm": [[0, 0, 300]]}})";
  CHECK_THROWS_WITH(read_rig_file(dir / "e.json"), Contains("nope.json"));
}

TEST_CASE("rig files: the device options of the example real rig parse as the drivers read them", "[acquisition][rig]") {
  const RigFile r = read_rig_file(kRigs / "uvc-gpio-dome.json");
  const auto cam = r.cameras[0].v4l2.get<V4l2CameraOptions>();
  CHECK(cam.match_card == "HD USB Camera");
  CHECK(cam.width == 1920);
  CHECK(cam.pixel_format == "MJPG");
  CHECK(cam.skip_frames == 1);
  REQUIRE(cam.exposure_us);
  CHECK(*cam.exposure_us == 20000);
  CHECK(cam.transfer == Transfer::Auto);
  CHECK(cam.buffer_count == 4);  // a default kept
  const auto dome = r.dome->gpio.get<GpioDomeOptions>();
  CHECK(dome.leds.size() == r.dome->leds_mm.size());
  CHECK(dome.leds[1].label == "E30");
  const auto table = r.turntable->gpio.get<GpioTurntableOptions>();
  CHECK(table.steps_per_rev == 3200);
  nlohmann::json bad = r.cameras[0].v4l2;
  bad["exposure"] = 1;
  CHECK_THROWS_WITH(bad.get<V4l2CameraOptions>(), Contains("v4l2: unknown field 'exposure'"));
  bad = {{"transfer", "gamma"}};
  CHECK_THROWS_WITH(bad.get<V4l2CameraOptions>(), Contains("transfer must be"));
}

TEST_CASE("rig files: a dome's LEDs from lights.json (btfkit calibrate lights), checked", "[acquisition][rig]") {
  test::TempDir dir("rig-lights");
  const auto rig_with = [&](const std::string& dome) {
    std::ofstream(dir / "rig.json") << R"({"cameras": [{"model_file": ")" << (kRigs / "uvc-camera.json").string()
                                    << R"("}], "plan": {"exposures_us": [1000]}, "board_file": ")" << (kRigs / "board.json").string() << R"(", "dome": )"
                                    << dome << "}";
    return dir / "rig.json";
  };
  // LED 1 measured with two spheres (a position), LED 0 with one (a direction), listed out of order.
  std::ofstream(dir / "lights.json") << R"({"format": "btfkit-lights", "version": 1, "leds": [
      {"image": "b.png", "led": 1, "located": true, "position_mm": [10, -20, 290], "direction": [0.0344, -0.0688, 0.9970]},
      {"image": "a.png", "led": 0, "located": true, "position_mm": null, "direction": [0.6, 0, 0.8]}]})";
  const RigFile r = read_rig_file(rig_with(R"({"lights_file": "lights.json", "radius_mm": 300})"));
  REQUIRE(r.dome->leds_mm.size() == 2);
  CHECK((r.dome->leds_mm[0] - Eigen::Vector3d(180, 0, 240)).norm() < 1e-9);
  CHECK((r.dome->leds_mm[1] - Eigen::Vector3d(10, -20, 290)).norm() < 1e-9);

  CHECK_THROWS_WITH(read_rig_file(rig_with(R"({"lights_file": "lights.json"})")),
                    Contains("lights.json") && Contains("LED 0 has a direction only: give the dome's radius_mm"));
  CHECK_THROWS_WITH(read_rig_file(rig_with(R"({"lights_file": "lights.json", "lp_file": "x.lp", "radius_mm": 300})")),
                    Contains("give one of leds_mm, lp_file and lights_file"));
  std::ofstream(dir / "lost.json") << R"({"format": "btfkit-lights", "version": 1, "leds": [
      {"image": "a.png", "led": 0, "located": false, "position_mm": null, "direction": null}]})";
  CHECK_THROWS_WITH(read_rig_file(rig_with(R"({"lights_file": "lost.json", "radius_mm": 300})")),
                    Contains("lost.json") && Contains("LED 0 was not located (a.png)"));
  std::ofstream(dir / "twice.json") << R"({"format": "btfkit-lights", "version": 1, "leds": [
      {"led": 0, "position_mm": [0, 0, 300]}, {"led": 0, "position_mm": [0, 0, 300]}]})";
  CHECK_THROWS_WITH(read_rig_file(rig_with(R"({"lights_file": "twice.json"})")), Contains("LED 0 is listed twice"));
  std::ofstream(dir / "gap.json") << R"({"format": "btfkit-lights", "version": 1, "leds": [
      {"led": 0, "position_mm": [0, 0, 300]}, {"led": 5, "position_mm": [0, 0, 300]}]})";
  CHECK_THROWS_WITH(read_rig_file(rig_with(R"({"lights_file": "gap.json"})")), Contains("led 5 is not in 0..1"));
  std::ofstream(dir / "other.json") << R"({"format": "btfkit-model"})";
  CHECK_THROWS_WITH(read_rig_file(rig_with(R"({"lights_file": "other.json"})")), Contains("is not a btfkit-lights file"));
}

TEST_CASE("rig files: unnamed LEDs are labelled ledN and camera trigger or strobe lines are refused", "[acquisition][rig]") {
  test::TempDir dir("rig-gpio");
  const auto rig_with = [&](const std::string& dome) {
    std::ofstream(dir / "rig.json") << R"({"cameras": [{"model_file": ")" << (kRigs / "uvc-camera.json").string()
                                    << R"("}], "plan": {"exposures_us": [1000]}, "board_file": ")"
                                    << (kRigs / "board.json").string() << R"(", "dome": )" << dome << "}";
    return dir / "rig.json";
  };
  const RigFile r = read_rig_file(rig_with(R"({"gpio": {"leds": [4, 5]}, "leds_mm": [[0, 0, 300], [100, 0, 280]]})"));
  CHECK(r.dome->led_labels == std::vector<std::string>{"led0", "led1"});
  CHECK(real_rig_header(r).lights[1].label == "led1");

  const std::string leds = R"("leds": [4], )";
  CHECK_THROWS_WITH(read_rig_file(rig_with(R"({"gpio": {)" + leds + R"("trigger": {"line": 22}}, "leds_mm": [[0, 0, 300]]})")),
                    Contains((dir / "rig.json").string()) && Contains("dome.gpio.trigger: camera trigger lines are not supported"));
  CHECK_THROWS_WITH(read_rig_file(rig_with(R"({"gpio": {)" + leds + R"("strobe": {"line": 23}}, "leds_mm": [[0, 0, 300]]})")),
                    Contains((dir / "rig.json").string()) && Contains("dome.gpio.strobe: camera strobe lines are not supported"));
}
