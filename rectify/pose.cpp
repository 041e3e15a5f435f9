#include "rectify/pose.hpp"

#include <cmath>

#include <Eigen/Dense>

#include "core/direction.hpp"
#include "core/error.hpp"

namespace btfkit::rectify {

CameraPose pose_from_homography(const Eigen::Matrix3d& H, const Eigen::Matrix3d& K) {
  if (!H.allFinite() || !K.allFinite()) throw Error("pose from homography: H or K is not finite");
  const Eigen::Matrix3d M = K.inverse() * H;
  const Eigen::Vector3d m1 = M.col(0), m2 = M.col(1), m3 = M.col(2);
  const double n1 = m1.norm(), n2 = m2.norm();
  if (!(n1 > 0 && n2 > 0) || !M.allFinite())
    throw Error("pose from homography: K^-1 H is degenerate (a homography of a plane seen edge-on?)");
  // Both columns should have unit length; with noise they differ a little: take the mean scale.
  double s = 2 / (n1 + n2);
  if (m3.z() * s < 0) s = -s;  // the board in front of the camera
  Eigen::Matrix3d R0;
  R0.col(0) = s * m1;
  R0.col(1) = s * m2;
  R0.col(2) = R0.col(0).cross(R0.col(1));
  // Nearest rotation in the Frobenius norm; det(R0) > 0 by construction, so U V^T is proper
  // unless noise made R0 nearly singular, which the sign fix below keeps a rotation.
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(R0, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d U = svd.matrixU();
  const Eigen::Matrix3d V = svd.matrixV();
  if ((U * V.transpose()).determinant() < 0) U.col(2) = -U.col(2);
  CameraPose p;
  p.R = U * V.transpose();
  p.t = s * m3;
  return p;
}

Eigen::Vector2d project_board_point(const CameraPose& pose, const CameraModel& camera, const Eigen::Vector2d& mm) {
  return camera.project(pose.R * Eigen::Vector3d(mm.x(), mm.y(), 0) + pose.t);
}

double reprojection_rms(const CameraPose& pose, const CameraModel& camera, const std::vector<Correspondence>& c) {
  if (c.empty()) return 0;
  double sq = 0;
  for (const auto& k : c) sq += (project_board_point(pose, camera, k.board_mm) - k.pixel).squaredNorm();
  return std::sqrt(sq / double(c.size()));
}

Eigen::Vector3d view_direction(const CameraPose& pose) {
  return checked_direction(pose.centre(), "view direction (camera centre at the sample centre)");
}

double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) { return rad_to_deg(angle_between(a, b)); }

}  // namespace btfkit::rectify
