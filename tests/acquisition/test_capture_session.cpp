// The capture session against small in-process devices: schedule order, freshness requests,
// the background writer's back-pressure and errors, and the dome off on every way out.
#include <fstream>
#include <map>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "acquisition/capture_session.hpp"
#include "acquisition/rig_file.hpp"
#include "core/session.hpp"
#include "support/temp_dir.hpp"

using namespace btfkit;
using namespace btfkit::acquisition;
using Catch::Matchers::Contains;

namespace {

// (Not "L" + std::to_string(i): GCC 12 warns falsely (-Wrestrict) on that at -O3.)
std::string led_label(int i) {
  std::string s = "L";
  s += std::to_string(i);
  return s;
}

struct RecordingDome : LightDome {
  int n = 3, lit_ = -1;
  std::vector<int> history;  // every state it was put in
  int size() const override { return n; }
  std::string label(int led) const override { return led_label(led); }
  void switch_on(int led) override { history.push_back(lit_ = led); }
  void all_off() noexcept override { history.push_back(lit_ = -1); }
  int lit() const override { return lit_; }
};

// Frames whose pixels say which LED was lit and at which exposure; fails on request.
struct ScriptedCamera : Camera {
  RecordingDome& dome;
  double exposure = 0;
  std::int64_t last_change = 0;
  int calls = 0, fail_at = -1, fail_times = 0;
  explicit ScriptedCamera(RecordingDome& d) : dome(d) {}
  std::string id() const override { return "cam0"; }
  int width() const override { return 4; }
  int height() const override { return 2; }
  void set_exposure_us(double e) override { exposure = e; }
  void set_gain(double) override {}
  Frame fresh_frame(std::int64_t changed_at_ns) override {
    ++calls;
    if (calls - 1 >= fail_at && fail_at >= 0 && fail_times-- > 0) throw CameraError("scripted camera: timeout");
    CHECK(changed_at_ns >= last_change);  // the change time never goes back
    last_change = changed_at_ns;
    Frame f;
    f.image = Image(4, 2, 1, float(dome.lit() + 1) / 8 + float(exposure) / 1e6);
    f.t_monotonic_ns = monotonic_ns();
    f.exposure_us = exposure;
    return f;
  }
};

SessionHeader header_for(const CapturePlan& plan) {
  SessionHeader h;
  h.rig_name = "test";
  SessionCamera cam;
  cam.model.width = 4, cam.model.height = 2, cam.model.fx = cam.model.fy = 10, cam.model.cx = 1.5, cam.model.cy = 0.5;
  cam.channels = 1;
  h.cameras.push_back(cam);
  for (int l = 0; l < plan.lights; ++l) h.lights.push_back({l, led_label(l), {0, 0, 300}});
  for (size_t v = 0; v < plan.views.size(); ++v) {
    SessionView view;
    view.index = int(v);
    view.pose = CameraPose::look_at({0, 0, 400}, {0, 0, 0}, {0, 1, 0});
    h.views.push_back(view);
  }
  h.planned_frames = plan.frame_count();
  return h;
}

Board tiny_board() { return make_ring_board({}); }

}  // namespace

TEST_CASE("schedule: per view the dark frames, then each LED at each exposure", "[acquisition][capture]") {
  CapturePlan p;
  p.views = {{0, 0}, {0, 90}};
  p.lights = 2;
  p.exposures_us = {100, 400};
  p.dark_frames = 1;
  const auto s = schedule(p);
  REQUIRE(s.size() == 12);
  CHECK(s[0].light == -1);
  CHECK(s[1].exposure_us == 400);
  CHECK(s[2].light == 0);
  CHECK(s[4].light == 1);
  CHECK(s[6].view == 1);
  for (size_t i = 0; i < s.size(); ++i) CHECK(s[i].frame == long(i));
  p.exposures_us = {};
  CHECK_THROWS_WITH(schedule(p), Contains("bracket is empty"));
}

TEST_CASE("capture session: every frame stored with the right light, dome dark at the end", "[acquisition][capture]") {
  test::TempDir dir("capture");
  RecordingDome dome;
  ScriptedCamera cam(dome);
  CapturePlan plan;
  plan.views = {{0, 0}, {0, 0}};
  plan.lights = 3;
  plan.exposures_us = {1000, 2000};
  plan.dark_frames = 1;
  CaptureOptions o;
  o.progress.enabled = false;
  o.writer.capacity = 1;
  o.writer.format.transfer = Transfer::Linear;  // 16-bit linear PNG
  const auto s = run_capture({{&cam}, &dome, nullptr}, header_for(plan), tiny_board(), plan, dir / "s.d", o);
  CHECK(s.captured == plan.frame_count());
  CHECK(s.writer.max_queued <= 1);  // the bound held
  CHECK(s.lit_at_end == -1);
  CHECK(dome.history.front() == -1);  // off before the first frame
  const Session session = read_session(dir / "s.d", {.check_files = true, .verify_checksums = true});
  REQUIRE(long(session.frames.size()) == plan.frame_count());
  for (const auto& r : session.frames) {
    const Image img = load_image(dir / "s.d" / r.file);
    INFO("frame " << r.frame);
    CHECK(img.pixels[0] == Approx(float(r.light + 1) / 8 + float(r.exposure_us) / 1e6).margin(1e-5));  // 16-bit
  }
}

TEST_CASE("capture session: a failing camera is retried, then the error ends the run with the dome off", "[acquisition][capture]") {
  test::TempDir dir("capture-fail");
  RecordingDome dome;
  ScriptedCamera cam(dome);
  CapturePlan plan;
  plan.views = {{0, 0}};
  plan.lights = 3;
  CaptureOptions o;
  o.progress.enabled = false;
  o.retakes = 2;
  cam.fail_at = 1;
  cam.fail_times = 2;  // two failures: retaken, and the run goes on
  CHECK(run_capture({{&cam}, &dome, nullptr}, header_for(plan), tiny_board(), plan, dir / "a", o).retaken == 2);
  RecordingDome dome2;
  ScriptedCamera cam2(dome2);
  cam2.fail_at = 1;
  cam2.fail_times = 10;
  CHECK_THROWS_WITH(run_capture({{&cam2}, &dome2, nullptr}, header_for(plan), tiny_board(), plan, dir / "b", o),
                    Contains("scripted camera: timeout"));
  CHECK(dome2.lit() == -1);
  CHECK(read_session(dir / "b").frames.size() == 1);  // the frame before the failure is kept
}

TEST_CASE("capture session: a storage error stops the run, keeps what was stored, resume finishes", "[acquisition][capture]") {
  test::TempDir dir("capture-store");
  RecordingDome dome;
  ScriptedCamera cam(dome);
  CapturePlan plan;
  plan.views = {{0, 0}, {0, 0}};
  plan.lights = 3;
  CaptureOptions o;
  o.progress.enabled = false;
  int stored = 0;
  o.before_store = [&](const FrameRecord&) {
    if (++stored == 3) throw Error("disk full (scripted)");
  };
  CHECK_THROWS_WITH(run_capture({{&cam}, &dome, nullptr}, header_for(plan), tiny_board(), plan, dir / "s", o),
                    Contains("disk full"));
  CHECK(dome.lit() == -1);
  const long kept = long(read_session(dir / "s").frames.size());
  CHECK(kept == 2);
  o.before_store = {};
  o.resume = true;
  const auto s = run_capture({{&cam}, &dome, nullptr}, header_for(plan), tiny_board(), plan, dir / "s", o);
  CHECK(s.already_present == 2);
  CHECK(s.captured == 4);
  CHECK(read_session(dir / "s", {.check_files = true, .verify_checksums = true}).frames.size() == 6);
  // A plan that differs from the session's is refused.
  plan.lights = 2;
  CHECK_THROWS_WITH(run_capture({{&cam}, &dome, nullptr}, header_for(plan), tiny_board(), plan, dir / "s", o),
                    Contains("planned differently"));
}

TEST_CASE("capture session: dark frames only, on a rig without a dome", "[acquisition][capture]") {
  test::TempDir dir("capture-dark");
  RecordingDome unused;
  ScriptedCamera cam(unused);
  CapturePlan plan;
  plan.views = {{0, 0}};
  plan.lights = 0;
  plan.dark_frames = 3;
  CaptureOptions o;
  o.progress.enabled = false;
  const auto s = run_capture({{&cam}, nullptr, nullptr}, header_for(plan), tiny_board(), plan, dir / "s", o);
  CHECK(s.captured == 3);
  CHECK(s.lit_at_end == -1);
  for (const auto& r : read_session(dir / "s").frames) CHECK(r.light == -1);
}

TEST_CASE("capture session: the LED names of a rig's .lp file are the session's light labels", "[acquisition][capture][rig]") {
  test::TempDir dir("capture-lp");
  std::ofstream(dir / "dome.lp") << "2\nring30_north 0 0.5 0.866025\nzenith 0 0 1\n";
  const std::string rigs = std::string(BTFKIT_SOURCE_DIR) + "/examples/rigs/";
  std::ofstream(dir / "rig.json") << R"({"name": "lp names",
    "cameras": [{"v4l2": {"pixel_format": "GREY"}, "model": {"width": 4, "height": 2, "fx": 10, "fy": 10, "cx": 1.5,
                 "cy": 0.5, "distortion": {"k1": 0, "k2": 0, "k3": 0, "p1": 0, "p2": 0}}}],
    "dome": {"gpio": {"leds": [4, 5]}, "lp_file": "dome.lp", "radius_mm": 300},
    "board_file": ")" << rigs << R"(board.json", "plan": {"exposures_us": [1000]}})";
  const RigFile rig = read_rig_file(dir / "rig.json");
  RecordingDome dome;
  dome.n = 2;
  ScriptedCamera cam(dome);
  CaptureOptions o;
  o.progress.enabled = false;
  const CapturePlan plan = real_rig_plan(rig);
  const auto s = run_capture({{&cam}, &dome, nullptr}, real_rig_header(rig), *rig.board, plan, dir / "s", o);
  CHECK(s.captured == 2);
  const Session session = read_session(dir / "s");
  REQUIRE(session.header.lights.size() == 2);
  CHECK(session.header.lights[0].label == "ring30_north");
  CHECK(session.header.lights[1].label == "zenith");
  CHECK((session.header.lights[1].position_mm - Eigen::Vector3d(0, 0, 300)).norm() < 1e-9);

  // A session written before lights had labels still loads, with empty labels.
  auto j = nlohmann::json::parse(std::ifstream(dir / "s" / "session.json"));
  for (auto& light : j["lights"]) light.erase("label");
  std::ofstream(dir / "s" / "session.json") << j.dump(2);
  const Session old = read_session(dir / "s");
  REQUIRE(old.header.lights.size() == 2);
  CHECK(old.header.lights[0].label.empty());
  CHECK((old.header.lights[0].position_mm - Eigen::Vector3d(0, 150, 300 * 0.866025)).norm() < 1e-3);
}
