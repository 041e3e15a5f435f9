#pragma once
// The board's corners in every calibration photo, in parallel, with progress. Tag boards go
// through rectify's BoardCornerFinder (detection, then edge-refined sub-pixel corners: the same
// measurements rectification makes; the detector's own corners never reach the solve);
// chessboards through OpenCV's detector (calibration/chessboard_corners.hpp).
#include <filesystem>
#include <optional>
#include <vector>

#include "calibration/calibration_photo.hpp"
#include "core/board.hpp"
#include "core/camera_model.hpp"
#include "core/image.hpp"
#include "core/progress.hpp"
#include "rectify/rectify_image.hpp"

namespace btfkit::calibration {

struct CornerDetectionOptions {
  rectify::RectifyOptions finder;  // detector and edge refinement (refine_corners: chessboards too)
  ImageLoadOptions load;           // how the photos are decoded (transfer curve)
  int threads = 0;                 // 0: all cores
  ProgressOptions progress;
};

// `camera`, when known (a first calibration), lets the edge refinement undistort the edge points
// before fitting straight lines: tag edges are straight only in the undistorted image.
// Photos that cannot be read or show no board come back with `problem` set, never an exception.
// `previous` (the same photos' corners, from a first pass): chessboards are not searched for
// again, their corners only re-measured from there.
std::vector<CalibrationPhoto> detect_calibration_corners(const std::vector<std::filesystem::path>& photos,
                                                         const Board& board, const CornerDetectionOptions& options,
                                                         const CameraModel* camera = nullptr,
                                                         const std::vector<CalibrationPhoto>* previous = nullptr);

}  // namespace btfkit::calibration
