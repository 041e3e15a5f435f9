#pragma once
// What a simulated calibration capture is (the `calibration` section of the sim config,
// docs/sim.md): photos of one target, taken by the config's camera at poses spread over the whole
// field of view. The capture itself is in sim/calibration_capture.hpp.
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "core/board.hpp"
#include "sim/tag_grid_board.hpp"

namespace btfkit::sim {

enum class CalibrationTargetKind {
  RingBoard,   // "board": the sim config's fiducial board (board.*), sample window and material
  Chessboard,  // "chessboard": calibration.chessboard
  TagGrid,     // "grid": an AprilTag grid (Kalibr's aprilgrid without its corner squares)
};
std::string calibration_target_name(CalibrationTargetKind kind);
CalibrationTargetKind parse_calibration_target(const std::string& name);  // throws Error naming the choices

struct CalibrationCaptureConfig {
  int photos = 20;
  CalibrationTargetKind target = CalibrationTargetKind::TagGrid;
  Chessboard chessboard{9, 6, 25};  // inner corners, OpenCV's convention (core/board.hpp)
  TagGridOptions grid;
  double tilt_max_deg = 45;   // largest angle between the target's normal and the optical axis
  double roll_max_deg = 30;   // the target turns about its normal by up to +-this
  // [near, far] from the camera to the target's centre; empty: from the target's size and the
  // lens, so the target spans 80% (near) to 40% (far) of the image when square on.
  std::vector<double> distance_mm;
  double margin_px = 8;       // the whole sheet stays this far inside the image
  double white_level = 0.75;  // the paper's value in the photos (linear, 1 = full scale)
  std::uint64_t seed = 1;     // poses (the config's top-level seed keys the noise)

  void validate() const;  // throws btfkit::Error naming the field ("calibration.photos")
};

// Reads the `calibration` object into `c` (absent fields keep their values); unknown fields and
// wrong types are errors naming the field.
void update_from_json(CalibrationCaptureConfig& c, const nlohmann::json& j);
void to_json(nlohmann::json& j, const CalibrationCaptureConfig& c);

}  // namespace btfkit::sim
