// Capture throughput on the simulated rig against its configured frame rate: the session's
// overhead (scheduling, freshness, the background writer, crash-safe storage) as a percentage
// of the time the camera alone needs for the same frames.
//   build/bench/bench_capture [frame_rate_hz] [width height] [views lights]
// The camera alone: the same schedule of LED switches and fresh_frame calls, nothing stored.
// The session: acquisition::run_capture into a temporary directory (16-bit PNG, as btfkit sim),
// no ground truth (a real rig has none).
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>

#include "acquisition/capture_session.hpp"
#include "sim/sim_rig.hpp"

using namespace btfkit;
using Clock = std::chrono::steady_clock;

int main(int argc, char** argv) {
  const double rate = argc > 1 ? std::stod(argv[1]) : 30;
  sim::SimConfig c;
  c.camera.width = argc > 3 ? std::stoi(argv[2]) : 320;
  c.camera.height = argc > 3 ? std::stoi(argv[3]) : 240;
  c.camera.supersampling = 1;
  c.camera.frame_rate_hz = rate;
  c.views = {argc > 5 ? std::stoi(argv[4]) : 2, 40, {}};
  c.dome.layout = {argc > 5 ? std::stoi(argv[5]) : 24, 70, {}};
  c.truth_texels_per_mm = 1;
  sim::SimRig rig(c);
  const acquisition::CapturePlan plan = rig.plan();
  const auto frames = acquisition::schedule(plan);
  acquisition::CaptureDevices d = rig.devices();
  // Warm the shadow maps and the traced views, so both runs pay only per-frame costs.
  for (const auto& f : frames) {
    d.dome->switch_on(f.light);
    d.cameras[size_t(plan.views[size_t(f.view)].camera)]->fresh_frame(acquisition::monotonic_ns());
  }
  auto t = Clock::now();
  for (const auto& f : frames) {
    d.dome->switch_on(f.light);
    d.cameras[size_t(plan.views[size_t(f.view)].camera)]->fresh_frame(acquisition::monotonic_ns());
  }
  const double alone = std::chrono::duration<double>(Clock::now() - t).count();

  const auto dir = std::filesystem::temp_directory_path() / ("btfkit-bench-capture-" + std::to_string(getpid()));
  std::filesystem::remove_all(dir);
  acquisition::CaptureOptions o;
  o.progress.enabled = false;
  o.writer.format.depth = PixelDepth::U16;
  o.writer.format.png_compression = 1;
  t = Clock::now();
  const auto s = acquisition::run_capture(d, rig.header(), rig.board(), plan, dir, o);
  const double session = std::chrono::duration<double>(Clock::now() - t).count();
  std::filesystem::remove_all(dir);

  const double n = double(frames.size());
  std::printf("simulated camera %dx%d at %.0f Hz, %zu frames (%d views x %d LEDs)\n", c.camera.width, c.camera.height, rate,
              frames.size(), int(plan.views.size()), plan.lights);
  std::printf("camera alone:  %.2f s, %.2f frames/s (%.2f frame periods per frame: the freshness rule)\n", alone, n / alone,
              rate > 0 ? alone * rate / n : 0.0);
  std::printf("session:       %.2f s, %.2f frames/s; writer waited %.2f s for the disk, queue at most %zu\n", session,
              n / session, s.writer.blocked_s, s.writer.max_queued);
  std::printf("overhead:      %.1f%% of the camera-alone time\n", 100 * (session / alone - 1));
  return 0;
}
