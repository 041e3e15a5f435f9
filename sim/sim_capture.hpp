#pragma once
// A capture session on the simulated rig: for each turntable angle, each view, each LED, one
// frame, stored through the project's one session writer, with ground truth beside it.
#include <cstdint>
#include <filesystem>

#include "core/progress.hpp"
#include "sim/sim_config.hpp"

namespace btfkit::sim {

struct SimCaptureSummary {
  long frames = 0;
  std::uint64_t bytes = 0;  // whole session directory
  double seconds = 0;
};

// Throws btfkit::Error for a bad configuration (before anything is written) and FileError if
// `out_dir` already holds a session.
SimCaptureSummary run_sim_capture(const SimConfig& config, const std::filesystem::path& out_dir,
                                  const ProgressOptions& progress = {});

// The exact homography from the sample plane (mm, z = 0) to undistorted pixels for a pose,
// normalised so H(2,2) = 1.
Eigen::Matrix3d plane_homography(const CameraModel& camera, const CameraPose& pose);

}  // namespace btfkit::sim
