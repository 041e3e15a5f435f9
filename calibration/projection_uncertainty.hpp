#pragma once
// How far a calibrated camera's projection can be trusted, over the image: the 1-sigma
// displacement of a pixel's projection implied by the intrinsics' covariance, and the difference
// between two calibrations' projections (cross-validation). Following mrcal: a point is taken at
// a pixel by one model's unprojection and projected by the other (or by the perturbed model).
#include <string>
#include <vector>

#include <Eigen/Core>

#include "calibration/bundle_adjustment.hpp"
#include "core/camera_model.hpp"

namespace btfkit::calibration {

struct ImagePoint {
  std::string where;  // "centre", "top-left corner", "left edge", ...
  Eigen::Vector2d pixel;
};
// The coarse map: centre, the four edge midpoints and the four corners (pixel centres at the
// image's outermost pixels).
std::vector<ImagePoint> coarse_image_points(int width, int height);
// A regular grid of cols x rows pixels spanning the image, edges included.
std::vector<Eigen::Vector2d> image_grid(int width, int height, int cols = 16, int rows = 12);

// Covariance (2x2, px^2) of the projection of the ray through `pixel` under the intrinsics'
// covariance `C` (bundle_adjustment.hpp's order). Its trace's square root is the RMS length of
// the displacement at 1 sigma, the figure reported. Returns NaN where the model cannot unproject
// the pixel (beyond the distortion's fold).
Eigen::Matrix2d projection_covariance(const CameraModel& camera,
                                      const Eigen::Matrix<double, kIntrinsicCount, kIntrinsicCount>& C,
                                      const Eigen::Vector2d& pixel);

// |b(a^-1(pixel)) - pixel|: how far b projects the ray that a sees at `pixel`; NaN where a cannot
// unproject it.
double projection_difference(const CameraModel& a, const CameraModel& b, const Eigen::Vector2d& pixel);

}  // namespace btfkit::calibration
