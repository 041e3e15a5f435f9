#pragma once
// Pinhole camera with Brown-Conrady distortion, the model OpenCV uses (same k1, k2, p1, p2, k3,
// and k4, k5, k6 of its rational model: the radial factor is (1 + k1 r^2 + k2 r^4 + k3 r^6) /
// (1 + k4 r^2 + k5 r^4 + k6 r^6)).
//
// Pixel convention: integer pixel coordinates are pixel CENTRES (OpenCV's convention); pixel (0,0)
// covers [-0.5, 0.5] x [-0.5, 0.5]. The apriltag library reports corners with the origin at the
// pixel's corner instead; rectify/ converts at that boundary.
//
// Frames: a point X in the sample (world) frame maps to the camera frame as R X + t; the camera
// looks along its +z, x to the right of the image, y down the image.
#include <array>

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>

namespace btfkit {

struct Distortion {
  double k1 = 0, k2 = 0, k3 = 0;  // radial, numerator
  double p1 = 0, p2 = 0;          // tangential
  double k4 = 0, k5 = 0, k6 = 0;  // radial, denominator (OpenCV's rational model; 0 = Brown-Conrady)
  bool is_zero() const { return k1 == 0 && k2 == 0 && k3 == 0 && p1 == 0 && p2 == 0 && !is_rational(); }
  bool is_rational() const { return k4 != 0 || k5 != 0 || k6 != 0; }
  // In OpenCV's order: k1, k2, p1, p2, k3, k4, k5, k6.
  std::array<double, 8> opencv_order() const { return {k1, k2, p1, p2, k3, k4, k5, k6}; }
  static Distortion from_opencv_order(const double* c, int n);  // n = 4, 5 or 8
};

// The distortion of normalised coordinates (x, y) with coefficients `d` in OpenCV's order, for
// any scalar type (Ceres' Jets included): the one formula every solver and projection uses,
// CameraModel's included. The coefficients may be plain numbers while the point is a Jet or a
// dual number (only the derivatives with respect to the point are wanted: undistort's Newton).
template <typename T, typename D = T>
void distort_normalized(const D* d, const T& x, const T& y, T& xd, T& yd) {
  const T r2 = x * x + y * y;
  const T radial = (T(1) + r2 * (d[0] + r2 * (d[1] + r2 * d[4]))) / (T(1) + r2 * (d[5] + r2 * (d[6] + r2 * d[7])));
  xd = x * radial + T(2) * d[2] * x * y + d[3] * (r2 + T(2) * x * x);
  yd = y * radial + d[2] * (r2 + T(2) * y * y) + T(2) * d[3] * x * y;
}

struct CameraModel {
  int width = 0, height = 0;  // image size in pixels
  double fx = 0, fy = 0;      // focal lengths in pixels
  double cx = 0, cy = 0;      // principal point, pixel-centre convention
  Distortion distortion;

  Eigen::Matrix3d K() const;

  // Normalised image coordinates (x/z, y/z) -> distorted normalised coordinates
  // (distort_normalized).
  Eigen::Vector2d distort(const Eigen::Vector2d& undistorted) const;
  // The same and its 2x2 Jacobian with respect to the undistorted point, differentiated exactly
  // (forward-mode automatic differentiation of distort_normalized): what undistort steps with.
  Eigen::Vector2d distort(const Eigen::Vector2d& undistorted, Eigen::Matrix2d& jacobian) const;
  // Inverse of distort, by Newton iteration on the 2x2 Jacobian (converges to 1e-12 for any
  // distortion that is monotone over the image). Throws btfkit::Error if it does not converge.
  Eigen::Vector2d undistort(const Eigen::Vector2d& distorted) const;
  // The same from a starting point near the answer (a neighbour's undistorted point moved by the
  // difference of the distorted ones): Newton needs one or two steps instead of four.
  Eigen::Vector2d undistort(const Eigen::Vector2d& distorted, const Eigen::Vector2d& start) const;

  // Camera-frame point -> distorted pixel. The point must be in front of the camera (z > 0).
  Eigen::Vector2d project(const Eigen::Vector3d& p_camera) const;
  // Distorted pixel -> unit-free ray (x, y, 1) in the camera frame.
  Eigen::Vector3d unproject(const Eigen::Vector2d& pixel) const;

  // Pixel <-> normalised coordinates without distortion (K and its inverse).
  Eigen::Vector2d pixel_from_normalized(const Eigen::Vector2d& n) const;
  Eigen::Vector2d normalized_from_pixel(const Eigen::Vector2d& px) const;

  // Throws btfkit::Error if sizes or focal lengths are not positive or values are not finite.
  void validate() const;
};

struct CameraPose {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  // world -> camera rotation
  Eigen::Vector3d t = Eigen::Vector3d::Zero();      // world -> camera translation (mm)
  Eigen::Vector3d centre() const { return -R.transpose() * t; }  // camera centre in world (mm)
  // Pose of a camera at `centre` looking at `target`, with the image's "up" (-y) as close as
  // possible to `up` (which must not be parallel to the viewing direction).
  static CameraPose look_at(const Eigen::Vector3d& centre, const Eigen::Vector3d& target,
                            const Eigen::Vector3d& up);
};

// Rig frame -> sample frame when the turntable has turned the sample by +deg about z.
Eigen::Matrix3d turntable_rig_to_sample(double turntable_deg);
// The nominal pose, in the sample frame, of a camera `distance_mm` from the sample centre along
// the rig-frame direction `dir`, looking at the centre, the sample turned by `turntable_deg`.
// Image "up" is towards the zenith, except looking straight down, where it is +y of the rig.
CameraPose nominal_view_pose(const Eigen::Vector3d& dir, double distance_mm, double turntable_deg);

// JSON: {"width","height","fx","fy","cx","cy","distortion":{"k1","k2","k3","p1","p2"[,"k4","k5","k6"]}}
// (k4..k6 written only when non-zero; other fields, e.g. a calibration's report, are ignored) and
// {"R": [[..],[..],[..]], "t": [..]}. from_json validates and throws btfkit::Error.
void to_json(nlohmann::json& j, const CameraModel& c);
void from_json(const nlohmann::json& j, CameraModel& c);
void to_json(nlohmann::json& j, const CameraPose& p);
void from_json(const nlohmann::json& j, CameraPose& p);

}  // namespace btfkit
