#include "calibration/projection_uncertainty.hpp"

#include <cmath>
#include <limits>

namespace btfkit::calibration {

std::vector<ImagePoint> coarse_image_points(int width, int height) {
  const double x1 = width - 1, y1 = height - 1, xm = x1 / 2, ym = y1 / 2;
  return {{"centre", {xm, ym}},
          {"top edge", {xm, 0}},
          {"bottom edge", {xm, y1}},
          {"left edge", {0, ym}},
          {"right edge", {x1, ym}},
          {"top-left corner", {0, 0}},
          {"top-right corner", {x1, 0}},
          {"bottom-left corner", {0, y1}},
          {"bottom-right corner", {x1, y1}}};
}

std::vector<Eigen::Vector2d> image_grid(int width, int height, int cols, int rows) {
  std::vector<Eigen::Vector2d> g;
  for (int j = 0; j < rows; ++j)
    for (int i = 0; i < cols; ++i) g.emplace_back((width - 1) * i / double(cols - 1), (height - 1) * j / double(rows - 1));
  return g;
}

Eigen::Matrix2d projection_covariance(const CameraModel& camera,
                                      const Eigen::Matrix<double, kIntrinsicCount, kIntrinsicCount>& C,
                                      const Eigen::Vector2d& pixel) {
  Eigen::Vector3d ray;
  try {
    ray = camera.unproject(pixel);
  } catch (const std::exception&) {
    return Eigen::Matrix2d::Constant(std::numeric_limits<double>::quiet_NaN());
  }
  // Central differences: the projection is smooth in every parameter, and 12 of them are cheap.
  const Eigen::Matrix<double, kIntrinsicCount, 1> v = intrinsic_vector(camera);
  Eigen::Matrix<double, 2, kIntrinsicCount> J;
  for (int k = 0; k < kIntrinsicCount; ++k) {
    const double h = 1e-6 * std::max(1.0, std::abs(v(k)));
    auto plus = v, minus = v;
    plus(k) += h;
    minus(k) -= h;
    J.col(k) = (project_with(plus, ray) - project_with(minus, ray)) / (2 * h);
  }
  return J * C * J.transpose();
}

double projection_difference(const CameraModel& a, const CameraModel& b, const Eigen::Vector2d& pixel) {
  try {
    return (b.project(a.unproject(pixel)) - pixel).norm();
  } catch (const std::exception&) {
    return std::numeric_limits<double>::quiet_NaN();
  }
}

}  // namespace btfkit::calibration
