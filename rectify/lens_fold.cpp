#include "rectify/lens_fold.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include "core/error.hpp"

namespace btfkit::rectify {
namespace {

// r R(r^2): the radial part of the distortion along the x axis, through the model's one formula.
double distorted_radius(const std::array<double, 8>& radial_only, double r) {
  double xd = 0, yd = 0;
  distort_normalized(radial_only.data(), r, 0.0, xd, yd);
  return xd;
}

}  // namespace

double fold_radius(const CameraModel* camera) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  if (!camera || camera->distortion.is_zero()) return kInf;
  std::array<double, 8> d = camera->distortion.opencv_order();
  d[2] = d[3] = 0;  // p1, p2
  // A scan for the first step that does not rise, then a ternary search for the maximum between
  // its neighbours (r R(r^2) is smooth and has one maximum there).
  constexpr double kStep = 0.01;
  double previous = 0;
  for (int k = 1; k * kStep <= kMaxFoldRadius; ++k) {
    const double value = distorted_radius(d, k * kStep);
    if (!(value > previous)) {
      double lo = std::max(0.0, (k - 2) * kStep), hi = k * kStep;
      while (hi - lo > 1e-9) {
        const double a = lo + (hi - lo) / 3, b = hi - (hi - lo) / 3;
        if (distorted_radius(d, a) < distorted_radius(d, b))
          lo = a;  // the maximum is beyond a
        else
          hi = b;
      }
      return 0.5 * (lo + hi);
    }
    previous = value;
  }
  return kInf;
}

bool inside_fold(const CameraModel* camera, double radius, const Eigen::Vector2d& undistorted_px) {
  if (!camera || !std::isfinite(radius)) return undistorted_px.allFinite();
  return camera->normalized_from_pixel(undistorted_px).norm() < radius;
}

std::optional<Eigen::Vector2d> try_undistort_pixel(const CameraModel* camera, const Eigen::Vector2d& px,
                                                   const Eigen::Vector2d& start_px) {
  if (!px.allFinite()) return std::nullopt;
  if (!camera || camera->distortion.is_zero()) return px;
  try {
    return camera->pixel_from_normalized(
        camera->undistort(camera->normalized_from_pixel(px), camera->normalized_from_pixel(start_px)));
  } catch (const Error&) {  // no undistorted point, or only one past the fold
    return std::nullopt;
  }
}

std::optional<Eigen::Vector2d> try_undistort_pixel(const CameraModel* camera, const Eigen::Vector2d& px) {
  return try_undistort_pixel(camera, px, px);
}

}  // namespace btfkit::rectify
