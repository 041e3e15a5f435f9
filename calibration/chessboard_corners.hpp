#pragma once
// Chessboard inner corners: found with OpenCV's sector-based detector (cv::findChessboardCornersSB,
// which finds the whole pattern or nothing and returns corners row by row), then measured again
// as tag corners are (rectify/edge_refine.hpp): every black square of the pattern is a dark quad
// on light paper, each of its edges is located by edge-profile fits and a straight line (in the
// undistorted image when the lens is known), corners are the lines' intersections, and each inner
// corner is the mean of the two black squares that meet there. Board coordinates follow
// core/board.hpp's Chessboard convention; the order of the corners is OpenCV's (k = r * columns
// + c is board corner (columns - 1 - c, r)).
#include <vector>

#include "calibration/calibration_photo.hpp"
#include "core/board.hpp"
#include "core/camera_model.hpp"
#include "core/image.hpp"

namespace btfkit::calibration {

// Corners of `board` in a linear photo; empty when the pattern is not found whole. `camera` may
// be null (no lens known yet). With `refine` false, OpenCV's corners as they are.
std::vector<CornerObservation> find_chessboard_corners(const Image& photo, const Chessboard& board,
                                                       const CameraModel* camera = nullptr, bool refine = true);
// The edge fits alone, from corners found before (all columns x rows of them, in order).
std::vector<CornerObservation> refine_chessboard_corners(const Image& photo, const Chessboard& board,
                                                         std::vector<CornerObservation> corners,
                                                         const CameraModel* camera);

}  // namespace btfkit::calibration
