#pragma once
// What a calibration knows of one photo: the board's corners it shows, each an exact board point
// (mm, z = 0) and its measured position in the photo (distorted pixels, pixel-centre convention).
#include <string>
#include <vector>

#include <Eigen/Core>

namespace btfkit::calibration {

struct CornerObservation {
  Eigen::Vector2d board_mm;  // exact
  Eigen::Vector2d pixel;     // measured, distorted
  int id = 0;                // tag id (tag boards) or corner index (chessboards), for reports
};

struct CalibrationPhoto {
  std::string name;  // the file, as found
  int width = 0, height = 0;
  std::vector<CornerObservation> corners;
  std::string problem;  // why the photo gives no corners (unreadable, board not found); else empty
  std::string decoded;  // how it was decoded (core/image.hpp describe_decoding); empty: not read
  bool usable() const { return problem.empty() && corners.size() >= 8; }
};

}  // namespace btfkit::calibration
