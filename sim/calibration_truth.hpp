#pragma once
// The ground truth of a simulated calibration capture, DIR/truth.json (docs/formats.md,
// "Calibration capture"): the true camera model, and for each photo the target's true pose and
// the exact homography from the target's plane to undistorted pixels. DIR/board.json is the
// target; DIR/photos/ holds the photos.
#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "core/board.hpp"
#include "core/camera_model.hpp"
#include "core/image.hpp"

namespace btfkit::sim {

struct CalibrationPhotoTruth {
  std::string file;  // relative to the capture folder: "photos/000000.png"
  CameraPose pose;   // target (board frame, mm) -> camera
  // Target plane (x, y in mm, z = 0) -> undistorted pixel (pixel-centre convention), H(2,2) = 1.
  Eigen::Matrix3d homography = Eigen::Matrix3d::Identity();
};

struct CalibrationTruth {
  std::filesystem::path dir;  // the capture folder (set by the reader)
  CameraModel camera;         // the true intrinsics and distortion
  int bit_depth = 16;         // of the photos: 8 or 16
  Transfer transfer = Transfer::Linear;  // of the photos: Linear or SRGB (decode with it)
  nlohmann::json generator = nlohmann::json::object();  // {"program", "config"}: how to make it again
  Board board;                // DIR/board.json (set by the reader)
  std::vector<CalibrationPhotoTruth> photos;

  // Where photo `photo` shows the target point `board_mm` (z = 0): the distorted pixel, by the
  // true pose and model.
  Eigen::Vector2d distorted_pixel(std::size_t photo, const Eigen::Vector2d& board_mm) const;
};

void to_json(nlohmann::json& j, const CalibrationTruth& t);    // without dir and board
void from_json(const nlohmann::json& j, CalibrationTruth& t);  // validates; throws Error

// Reads DIR/truth.json and DIR/board.json; FileError naming the file on bad or missing input (a
// capture killed before it finished has no truth.json).
CalibrationTruth read_calibration_truth(const std::filesystem::path& dir);

}  // namespace btfkit::sim
