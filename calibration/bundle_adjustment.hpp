#pragma once
// The camera calibration's least-squares problem: the intrinsics (fx, fy, cx, cy), the lens
// distortion (OpenCV's k1 k2 p1 p2 k3, and k4 k5 k6 of its rational model) and every photo's
// board pose, fitted together to the measured corners by minimising their robust reprojection
// error in the DISTORTED image, where they were measured (the board's coordinates are exact).
// Ceres, Levenberg-Marquardt with a Schur complement over the poses; the covariance of the
// intrinsics from the same Jacobian. The only translation unit of calibration/ that includes Ceres.
#include <string>
#include <vector>

#include <Eigen/Core>

#include "calibration/calibration_photo.hpp"
#include "core/camera_model.hpp"

namespace btfkit::calibration {

enum class LensModel { OpenCV5, OpenCV8 };

// The calibrated parameters, in the order of every covariance matrix here.
constexpr int kIntrinsicCount = 12;
const char* intrinsic_name(int index);  // "fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"
Eigen::Matrix<double, kIntrinsicCount, 1> intrinsic_vector(const CameraModel& camera);

struct BundleOptions {
  LensModel model = LensModel::OpenCV5;
  bool fix_aspect = false;           // fy / fx stays as it starts
  bool fix_principal_point = false;  // cx, cy stay as they start
  double huber_px = 1.0;             // robust loss: residuals beyond this count linearly (outliers)
  int max_iterations = 200;
  int threads = 2;
};

struct BundleResult {
  CameraModel camera;
  std::vector<CameraPose> poses;                         // board -> camera, per photo
  std::vector<std::vector<Eigen::Vector2d>> residuals;   // per photo and corner: projected - measured (px)
  // Covariance of the 12 intrinsics (fixed ones have zero rows), scaled by sigma0^2: the 1-sigma
  // uncertainty given the measured scatter. Valid only if covariance_ok.
  Eigen::Matrix<double, kIntrinsicCount, kIntrinsicCount> covariance =
      Eigen::Matrix<double, kIntrinsicCount, kIntrinsicCount>::Zero();
  bool covariance_ok = false;
  double sigma0_px = 0;  // residual scatter per coordinate, sqrt(sum r^2 / (2N - parameters))
  double rms_px = 0;     // of the residual lengths, all corners
  bool converged = false;
  int iterations = 0;
  std::string report;    // the solver's one-line summary
};

// `initial_poses` must hold one pose per photo; photos are used as given (filter first).
BundleResult bundle_adjust(const std::vector<const CalibrationPhoto*>& photos, const CameraModel& initial,
                           const std::vector<CameraPose>& initial_poses, const BundleOptions& options);

// Distorted pixel of camera-frame point `p` for intrinsics `v` (intrinsic_vector's order).
Eigen::Vector2d project_with(const Eigen::Matrix<double, kIntrinsicCount, 1>& v, const Eigen::Vector3d& p);

}  // namespace btfkit::calibration
