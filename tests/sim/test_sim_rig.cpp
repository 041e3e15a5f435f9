// The simulated rig through the capture session: faults the session must survive, resume, and
// the dome left dark.
#include <map>

#include <catch2/catch.hpp>

#include "core/session.hpp"
#include "sim/sim_capture.hpp"
#include "support/sim_fixture.hpp"
#include "support/temp_dir.hpp"
#include "truth/ground_truth.hpp"

using namespace btfkit;
using Catch::Matchers::Contains;

namespace {

std::map<long, std::string> checksums(const std::filesystem::path& dir) {
  std::map<long, std::string> m;
  for (const auto& f : read_session(dir, {.check_files = true, .verify_checksums = true}).frames) m[f.frame] = f.sha256;
  return m;
}

}  // namespace

TEST_CASE("sim rig: a timeout is retaken and a stale frame never stored", "[sim][capture][faults]") {
  test::TempDir dir("sim-rig");
  const sim::SimConfig c = test::small_sim_config();
  sim::run_sim_capture(c, dir / "clean", {.enabled = false});
  sim::SimRunOptions run;
  run.faults.timeout_at = 1;
  run.faults.stale_at = 3;
  const auto s = sim::run_sim_capture(c, dir / "faulty", {.enabled = false}, run);
  CHECK(s.retaken == 1);
  CHECK(s.captured == 6);
  // Same noise keys, same frames: a stale frame (the previous LED's) would differ.
  CHECK(checksums(dir / "faulty") == checksums(dir / "clean"));
}

TEST_CASE("sim rig: a lost device ends the run, resume completes it with every frame once", "[sim][capture][faults]") {
  test::TempDir dir("sim-rig-lost");
  const sim::SimConfig c = test::small_sim_config();
  sim::run_sim_capture(c, dir / "clean", {.enabled = false});
  sim::SimRunOptions run;
  run.faults.lost_device_at = 4;
  CHECK_THROWS_WITH(sim::run_sim_capture(c, dir / "s", {.enabled = false}, run), Contains("device lost"));
  const auto partial = read_session(dir / "s", {.check_files = true, .verify_checksums = true});
  CHECK(partial.frames.size() == 4);
  CHECK_THROWS_WITH(sim::run_sim_capture(c, dir / "s", {.enabled = false}), Contains("already holds a capture session"));
  sim::SimRunOptions resume;
  resume.resume = true;
  const auto s = sim::run_sim_capture(c, dir / "s", {.enabled = false}, resume);
  CHECK(s.already_present == 4);
  CHECK(s.captured == 2);
  CHECK(checksums(dir / "s") == checksums(dir / "clean"));
  CHECK(truth::read_ground_truth(dir / "s").frames.size() == 6);
}

TEST_CASE("sim rig: resume refuses another plan, and a stop request ends the run cleanly", "[sim][capture]") {
  test::TempDir dir("sim-rig-plan");
  sim::SimConfig c = test::small_sim_config();
  // The session polls before each frame, after each LED switch and after each exposure: the 8th
  // poll is after frame 2's LED switch, as if a signal came while it was being lit. Frames 0 and
  // 1 are stored, frame 2 is not.
  int polls = 0;
  sim::SimRunOptions stop;
  stop.stop_requested = [&] { return ++polls >= 8; };
  const auto s = sim::run_sim_capture(c, dir / "s", {.enabled = false}, stop);
  CHECK(s.stopped);
  CHECK(s.captured == 2);
  CHECK(read_session(dir / "s", {.check_files = true, .verify_checksums = true}).frames.size() == 2);
  polls = 0;  // a signal during frame 0's exposure (the third poll): nothing stored
  stop.stop_requested = [&] { return ++polls >= 3; };
  CHECK(sim::run_sim_capture(c, dir / "t", {.enabled = false}, stop).captured == 0);
  sim::SimRunOptions resume;
  resume.resume = true;
  c.sensor.exposure_us *= 2;
  CHECK_THROWS_WITH(sim::run_sim_capture(c, dir / "s", {.enabled = false}, resume), Contains("planned differently"));
  c.sensor.exposure_us /= 2;
  CHECK(sim::run_sim_capture(c, dir / "s", {.enabled = false}, resume).captured == 4);
}

TEST_CASE("sim rig: an exposure bracket and dark frames, in schedule order", "[sim][capture]") {
  test::TempDir dir("sim-rig-hdr");
  const sim::SimConfig c = test::small_sim_config();
  sim::SimRunOptions run;
  run.exposures_us = {5000, 20000};
  run.dark_frames = 2;
  const auto s = sim::run_sim_capture(c, dir / "s", {.enabled = false}, run);
  const long per_view = 2 * (2 + 2);  // exposures x (dark + LEDs)
  CHECK(s.planned == 3 * per_view);
  const Session session = read_session(dir / "s");
  std::map<long, FrameRecord> by_frame;
  for (const auto& f : session.frames) by_frame[f.frame] = f;
  REQUIRE(by_frame.size() == size_t(s.planned));
  CHECK(by_frame[0].light == -1);
  CHECK(by_frame[0].exposure_us == 5000);
  CHECK(by_frame[1].exposure_us == 20000);
  CHECK(by_frame[2].light == -1);
  CHECK(by_frame[2].sha256 != by_frame[0].sha256);  // each dark frame has noise of its own
  CHECK(by_frame[4].light == 0);
  CHECK(by_frame[per_view].view == 1);
  // Four times the exposure, four times the signal (well below saturation in the small config).
  const Image a = load_image(dir / "s" / by_frame[4].file), b = load_image(dir / "s" / by_frame[5].file);
  double sa = 0, sb = 0;
  for (size_t i = 0; i < a.pixels.size(); ++i) sa += a.pixels[i], sb += b.pixels[i];
  CHECK(sb / sa == Approx(4.0).epsilon(0.05));
}
