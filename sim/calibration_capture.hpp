#pragma once
// A simulated calibration capture (`btfkit sim` with a `calibration` section, docs/sim.md): photos
// of one target taken by the sim config's camera (its model, distortion, supersampling, blur and
// sensor noise) at poses spread over the whole field of view (sim/calibration_poses.hpp), lit by
// a distant light behind the camera so the target's contrast is even. Written to
//   DIR/board.json        the target (core/board.hpp's load_board reads it)
//   DIR/photos/000000.png ...  as the sessions store frames (sensor.bit_depth, sensor.transfer)
//   DIR/truth.json        the true camera and each photo's pose and homography, written last
// each file crash-safely (core/atomic_file.hpp): a folder without truth.json is unfinished.
#include <cstdint>
#include <filesystem>
#include <string>

#include "core/board.hpp"
#include "core/progress.hpp"
#include "sim/calibration_truth.hpp"
#include "sim/sim_config.hpp"

namespace btfkit::sim {

struct CalibrationCaptureSummary {
  int photos = 0;
  std::uint64_t bytes = 0;  // of the photo files
  double seconds = 0;
  std::string target;       // "board", "chessboard" or "grid"
};

// The target config.calibration describes (config.board for "board"). Throws btfkit::Error.
Board calibration_target(const SimConfig& config);

// Throws btfkit::Error for a config without a calibration section, a bad one, or a target that
// cannot be fitted into the image (all before anything is written), and FileError if `out_dir`
// already holds a capture (its files are left as they are).
CalibrationCaptureSummary run_calibration_capture(const SimConfig& config, const std::filesystem::path& out_dir,
                                                  const ProgressOptions& progress = {});

}  // namespace btfkit::sim
