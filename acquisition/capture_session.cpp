#include "acquisition/capture_session.hpp"

#include <chrono>
#include <optional>
#include <set>

#include "core/error.hpp"

namespace btfkit::acquisition {
namespace fs = std::filesystem;

namespace {

std::uint64_t directory_bytes(const fs::path& dir) {
  std::uint64_t total = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) total += e.file_size();
  return total;
}

// Switches the dome off when the run leaves, however it leaves.
struct DomeOff {
  LightDome& dome;
  ~DomeOff() { dome.all_off(); }
};

void check_devices(const CaptureDevices& d, const SessionHeader& header, const CapturePlan& plan) {
  if (!d.dome && plan.lights > 0) throw Error("capture: the plan has LEDs but the rig no dome");
  if (d.dome && d.dome->size() < plan.lights)
    throw Error("capture: the plan uses " + std::to_string(plan.lights) + " LEDs, the dome has " + std::to_string(d.dome->size()));
  if (header.views.size() != plan.views.size() || long(header.lights.size()) != plan.lights)
    throw Error("capture: the session header does not describe the plan (views or lights differ)");
  for (const auto& v : plan.views) {
    if (v.camera >= int(d.cameras.size()) || !d.cameras[size_t(v.camera)])
      throw Error("capture: a view uses camera " + std::to_string(v.camera) + ", the rig has " + std::to_string(d.cameras.size()));
    if (v.turntable_deg != 0 && !d.turntable) throw Error("capture: the plan turns the sample but the rig has no turntable");
  }
}

}  // namespace

FrameRecord planned_record(const SessionHeader& header, const PlannedFrame& f) {
  const SessionView& view = header.views.at(size_t(f.view));
  FrameRecord r;
  r.frame = f.frame;
  r.camera = view.camera;
  r.view = f.view;
  r.light = f.light;
  r.turntable_deg = view.turntable_deg;
  r.view_dir = view.pose.centre().normalized();
  if (f.light >= 0) {
    r.light_pos_mm = turntable_rig_to_sample(view.turntable_deg) * header.lights.at(size_t(f.light)).position_mm;
    r.light_dir = r.light_pos_mm.normalized();
  } else {
    r.light_pos_mm = Eigen::Vector3d::Zero();
    r.light_dir = Eigen::Vector3d::UnitZ();
  }
  r.exposure_us = f.exposure_us;
  return r;
}

CaptureSummary run_capture(const CaptureDevices& devices, const SessionHeader& header, const Board& board,
                           const CapturePlan& plan, const fs::path& dir, const CaptureOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  const std::vector<PlannedFrame> frames = schedule(plan);
  check_devices(devices, header, plan);
  // Lights off before anything else: a run killed with SIGKILL may have left one burning.
  if (devices.dome) devices.dome->all_off();

  SessionWriter writer(dir, header, board, o.resume ? SessionOpen::Resume : SessionOpen::Create);
  std::set<long> done;
  if (o.resume) {
    const Session existing = read_session(dir, {.check_files = true, .verify_checksums = true});
    for (const auto& r : existing.frames) done.insert(r.frame);
  }
  CaptureSummary s;
  s.planned = long(frames.size());
  s.already_present = long(done.size());

  Progress progress("capture", s.planned - s.already_present, "frames", o.progress);
  {
    BackgroundWriter queue(writer, o.writer, o.before_store);
    std::optional<DomeOff> off;
    if (devices.dome) off.emplace(DomeOff{*devices.dome});
    int current_view = -1;
    int lit = -2;  // unknown
    std::vector<double> exposure(devices.cameras.size(), -1);
    std::int64_t changed_at = monotonic_ns();
    auto stop_now = [&] { return o.stop_requested && o.stop_requested(); };
    for (const PlannedFrame& f : frames) {
      if (done.count(f.frame)) continue;
      if (stop_now()) {
        s.stopped = true;
        break;
      }
      const PlannedView& pv = plan.views[size_t(f.view)];
      Camera& camera = *devices.cameras[size_t(pv.camera)];
      if (f.view != current_view) {
        if (devices.dome) devices.dome->all_off(), lit = -1;
        if (devices.turntable && (current_view < 0 || plan.views[size_t(current_view)].turntable_deg != pv.turntable_deg))
          devices.turntable->rotate_to(pv.turntable_deg);
        current_view = f.view;
        changed_at = monotonic_ns();
      }
      if (f.light != lit) {
        if (f.light >= 0)
          devices.dome->switch_on(f.light);
        else if (devices.dome)  // a plan of dark frames only may run without a dome
          devices.dome->all_off();
        lit = f.light;
        changed_at = monotonic_ns();
        // A signal's all-off may have come while the LED was being switched on: off again.
        if (stop_now()) {
          if (devices.dome) devices.dome->all_off();
          s.stopped = true;
          break;
        }
      }
      if (exposure[size_t(pv.camera)] != f.exposure_us) {
        camera.set_exposure_us(f.exposure_us);
        exposure[size_t(pv.camera)] = f.exposure_us;
        changed_at = monotonic_ns();
      }
      Frame frame;
      for (int attempt = 0;; ++attempt) {
        try {
          frame = camera.fresh_frame(changed_at);
          break;
        } catch (const CameraError& e) {
          if (attempt >= o.retakes) throw;
          ++s.retaken;
          progress.note(std::string("retaking frame ") + std::to_string(f.frame) + ": " + e.what());
        }
      }
      // The handler switched the lights off during the exposure: this frame is not what its
      // record would say. Not stored; --resume takes it again.
      if (stop_now()) {
        s.stopped = true;
        break;
      }
      FrameRecord record = planned_record(header, f);
      record.exposure_us = frame.exposure_us > 0 ? frame.exposure_us : f.exposure_us;
      record.gain = frame.gain;
      record.t_capture_ns = realtime_ns() - (monotonic_ns() - frame.t_monotonic_ns);
      queue.push(std::move(record), std::move(frame.image));
      ++s.captured;
      progress.advance();
    }
    if (devices.dome) devices.dome->all_off();
    s.writer = queue.finish();
  }
  progress.finish();
  if (devices.dome) s.lit_at_end = devices.dome->lit();
  s.bytes = directory_bytes(dir);
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return s;
}

}  // namespace btfkit::acquisition
