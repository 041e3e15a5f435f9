#pragma once
// Sub-pixel tag corners, measured at full resolution whatever the detector's decimation: each of
// the tag's four outer edges is sampled across at many points, an edge model is fitted to every
// profile, the edge points are undistorted, a straight line is fitted to each edge, and the
// corners are the intersections of adjacent lines.
#include <array>
#include <optional>

#include <Eigen/Core>

#include "core/camera_model.hpp"
#include "core/image.hpp"

namespace btfkit::rectify {

struct EdgeRefineOptions {
  int points_per_edge = 24;  // profiles across each edge
  double edge_margin = 0.12; // skip this fraction of the edge at each end (corners blur)
  int iterations = 2;        // re-sample around the refined edges
  double max_profile_px = 5; // half-length of a profile: covers the blurred edge, not the cell
  double max_search_px = 4;  // how far from the detector's edge to look for it (decimation error)
};

struct RefinedTag {
  std::array<Eigen::Vector2d, 4> corners;              // distorted pixels (centre convention)
  std::array<Eigen::Vector2d, 4> corners_undistorted;  // undistorted pixels (K applied)
  // How each corner moves (distorted px) when all four border edges lie 1 px further out along
  // their profiles: the shape of the bias that an unknown tone curve or defocus gives every
  // dark-to-light edge (estimated per photo with the homography: rectify/homography.hpp).
  std::array<Eigen::Vector2d, 4> edge_shift_px;
  int edge_points = 0;       // profiles that gave an edge, over all four edges
  double line_rms_px = 0;    // RMS distance of edge points from their fitted lines
};

// Refines one detected tag in `photo` (linear; its luminance is sampled). `camera` may be null (no
// distortion known: lines are fitted in image coordinates). Returns nothing when an edge cannot
// be measured (too small, too blurred, off the image).
std::optional<RefinedTag> refine_tag_corners(const Image& photo,
                                             const std::array<Eigen::Vector2d, 4>& corners,
                                             int width_at_border, const CameraModel* camera,
                                             const EdgeRefineOptions& options = {});

// Undistorted pixel <-> distorted pixel through a camera model (identity without one).
Eigen::Vector2d undistort_pixel(const CameraModel* camera, const Eigen::Vector2d& px);
Eigen::Vector2d distort_pixel(const CameraModel* camera, const Eigen::Vector2d& px);

}  // namespace btfkit::rectify
