#pragma once
// What the tag detector sees in one photo, for a person finding out why a board does not work
// (`btfkit detect`): every tag found with its decode quality, the detector's corners and the
// sub-pixel corners rectification measures; with a board, the homography, each corner's residual
// and the verdict rectify would give.
#include <array>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/board.hpp"
#include "core/camera_model.hpp"
#include "core/image.hpp"
#include "rectify/rectify_image.hpp"

namespace btfkit::rectify {

struct TagReportOptions {
  std::string family = "tag36h11";  // without a board; a board's own family wins
  RectifyOptions rectify;           // detector, edge refinement, verdict thresholds (as rectify)
};

struct DetectedTag {
  int id = 0;
  int hamming = 0;
  float decision_margin = 0;
  bool decoded_well = false;                    // within max_hamming and min_decision_margin
  std::array<Eigen::Vector2d, 4> detector_px;   // the detector's corners (pixel centres, its order)
  // The edge-refined corners (distorted pixels; with a board, in the board file's corner order,
  // exactly those rectify uses); none when the edges could not be measured.
  std::optional<std::array<Eigen::Vector2d, 4>> refined_px;
  double line_rms_px = 0;  // of the edge points about their fitted lines (without a board)
  // With a board:
  bool on_board = false;
  bool used = false;                            // in the homography
  std::string note;                             // why not used; empty when used
  std::array<double, 4> residual_px{};          // |projected - refined| per corner, when used
  std::optional<double> edge_shift_px;          // its estimated outward edge shift, when used
                                                // (taken out of refined_px)
};

struct TagReport {
  int width = 0, height = 0;
  std::string family;
  std::vector<DetectedTag> tags;  // by id
  // With a board:
  bool with_board = false;
  std::vector<int> missing;       // board tags not detected
  ImageQuality quality;           // the verdict rectify would give, and its corner RMS
  std::optional<Eigen::Matrix3d> homography;  // board mm -> undistorted px, when fitted
};

// `board`, `camera`: may be null (no board: every tag of the family; no camera: no distortion).
// Throws btfkit::Error for an unknown family or a chessboard.
TagReport detect_tags(const Image& photo, const Board* board, const CameraModel* camera, const TagReportOptions& options);

}  // namespace btfkit::rectify
