#pragma once
// The board's pose (sample frame -> camera) from one photo: a closed form from the plane
// homography and the intrinsics (Zhang 2000), then a Ceres refinement of the reprojection error
// in the distorted image over the six pose parameters. The view direction of a photo is where
// that pose puts the camera centre, seen from the sample centre.
#include <vector>

#include <Eigen/Core>

#include "core/camera_model.hpp"
#include "rectify/homography.hpp"

namespace btfkit::rectify {

// H maps board mm (z = 0) to undistorted pixels: H ~ K [r1 r2 t]. Returns R = [r1 r2 r1 x r2]
// made the nearest rotation (SVD) and t, with the overall sign chosen so the board is in front
// of the camera (t.z > 0); H's scale and sign do not matter. Exact for a noise-free H. Throws
// btfkit::Error for a degenerate H (not finite, or a singular K^-1 H).
CameraPose pose_from_homography(const Eigen::Matrix3d& H, const Eigen::Matrix3d& K);

// Ceres (Levenberg-Marquardt, automatic derivatives; rectify/homography_refine.cpp): minimises
// the robust (Huber at o.huber_sigmas, per point sigma_px) sum of squared distances between each
// board point projected through the pose and the camera (distortion included) and its measured,
// distorted pixel, over angle-axis rotation and translation. `converged` (if given) receives
// whether the solver reported convergence. Throws btfkit::Error with fewer than 4 points, and when
// Ceres' answer cannot be used (see RefineOutcome: not usable, a non-finite or higher cost).
CameraPose refine_pose(const CameraPose& initial, const std::vector<Correspondence>& c,
                       const CameraModel& camera, const HomographyRefineOptions& o = {},
                       bool* converged = nullptr);

// Board point -> distorted pixel through a pose and the camera.
Eigen::Vector2d project_board_point(const CameraPose& pose, const CameraModel& camera, const Eigen::Vector2d& mm);
// RMS over correspondences of |project(X) - pixel| in distorted pixels.
double reprojection_rms(const CameraPose& pose, const CameraModel& camera, const std::vector<Correspondence>& c);

// Unit direction from the sample centre (the origin) to the camera centre, sample frame.
Eigen::Vector3d view_direction(const CameraPose& pose);
// Angle between two directions in degrees.
double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b);

}  // namespace btfkit::rectify
