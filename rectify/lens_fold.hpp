#pragma once
// Where a lens model stops being one-to-one. Strong barrel distortion (k1 well below 0) makes the
// distorted radius r R(r^2) of Brown-Conrady (or the rational model) rise to a maximum and fall
// again: past that radius, the fold, the model maps rays back onto pixels that nearer rays already
// cover, and no pixel beyond the maximum distorted radius can be undistorted at all
// (CameraModel::undistort throws there). A calibrated lens is fitted inside its photo, but its
// model applied past its field (a wide texture frame, a wrong or extrapolated model) reaches the
// fold: rectification skips such points (edge refinement) and masks such texels (the warp).
#include <limits>
#include <optional>

#include <Eigen/Core>

#include "core/camera_model.hpp"

namespace btfkit::rectify {

// The undistorted normalised radius of the fold: the first maximum of r R(r^2) along r (the
// radial terms; the small tangential ones are left out), found to 1e-9. Infinity without a camera,
// without distortion, or when r R(r^2) rises up to kMaxFoldRadius (84 degrees off the axis).
constexpr double kMaxFoldRadius = 10;
double fold_radius(const CameraModel* camera);

// Whether an undistorted pixel lies inside the fold of `radius` (fold_radius(camera)).
bool inside_fold(const CameraModel* camera, double radius, const Eigen::Vector2d& undistorted_px);

// undistort_pixel (rectify/edge_refine.hpp) from an undistorted pixel near the answer, or
// nothing where the model cannot undistort it (beyond the fold's image, or Newton meets the fold).
std::optional<Eigen::Vector2d> try_undistort_pixel(const CameraModel* camera, const Eigen::Vector2d& px,
                                                   const Eigen::Vector2d& start_px);
std::optional<Eigen::Vector2d> try_undistort_pixel(const CameraModel* camera, const Eigen::Vector2d& px);

}  // namespace btfkit::rectify
