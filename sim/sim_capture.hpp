#pragma once
// A capture session on the simulated rig: the SimRig (sim/sim_rig.hpp) run through
// acquisition::run_capture, the project's one capture loop and session writer, with the ground
// truth of every frame stored before the frame itself.
#include <filesystem>
#include <functional>
#include <vector>

#include "acquisition/capture_session.hpp"
#include "core/progress.hpp"
#include "sim/sim_config.hpp"
#include "sim/sim_rig.hpp"

namespace btfkit::sim {

struct SimRunOptions {
  bool resume = false;               // continue a session this config started
  std::vector<double> exposures_us;  // a bracket instead of sensor.exposure_us (empty: that one)
  int dark_frames = 0;               // per view and exposure
  std::function<bool()> stop_requested;
  SimFaults faults;
};

// Throws btfkit::Error for a bad configuration (before anything is written) and FileError if
// `out_dir` already holds a session (unless resuming).
acquisition::CaptureSummary run_sim_capture(const SimConfig& config, const std::filesystem::path& out_dir,
                                            const ProgressOptions& progress = {}, const SimRunOptions& run = {});

// The exact homography from the sample plane (mm, z = 0) to undistorted pixels for a pose,
// normalised so H(2,2) = 1.
Eigen::Matrix3d plane_homography(const CameraModel& camera, const CameraPose& pose);

}  // namespace btfkit::sim
