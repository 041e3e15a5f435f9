#include "sim/sim_capture.hpp"

#include <memory>
#include <mutex>

#include "truth/ground_truth.hpp"

namespace btfkit::sim {

Eigen::Matrix3d plane_homography(const CameraModel& camera, const CameraPose& pose) {
  Eigen::Matrix3d Rt;
  Rt << pose.R.col(0), pose.R.col(1), pose.t;
  Eigen::Matrix3d H = camera.K() * Rt;
  return H / H(2, 2);
}

acquisition::CaptureSummary run_sim_capture(const SimConfig& config, const std::filesystem::path& out_dir,
                                            const ProgressOptions& progress, const SimRunOptions& run) {
  // Nothing is written until the configuration has been checked and the scene built.
  SimRig rig(config, run.faults);
  acquisition::CapturePlan plan = rig.plan();
  if (!run.exposures_us.empty()) plan.exposures_us = run.exposures_us;
  plan.dark_frames = run.dark_frames;
  SessionHeader header = rig.header();
  header.planned_frames = plan.frame_count();
  header.generator["plan"] = {{"exposures_us", plan.exposures_us}, {"dark_frames", plan.dark_frames}};

  // The truth writer starts with the first stored frame: by then the session writer has checked
  // the directory (no session there, or the one being resumed).
  std::once_flag truth_once;
  std::unique_ptr<truth::TruthWriter> truth;
  acquisition::CaptureOptions o;
  o.resume = run.resume;
  o.progress = progress;
  o.stop_requested = run.stop_requested;
  o.writer.threads = 2;  // encoding a frame takes about as long as rendering one
  o.writer.format.depth = config.sensor.bit_depth == 8 ? PixelDepth::U8 : PixelDepth::U16;
  o.writer.format.transfer = config.sensor.transfer;
  o.writer.format.png_compression = 1;  // noisy frames: level 1 is ~20% faster than 3, <1% larger
  o.before_store = [&](const FrameRecord& r) {
    std::call_once(truth_once, [&] { truth = std::make_unique<truth::TruthWriter>(out_dir, rig.truth_header(), run.resume); });
    rig.write_truth(r, *truth);
  };
  return acquisition::run_capture(rig.devices(), header, rig.board(), plan, out_dir, o);
}

}  // namespace btfkit::sim
