#pragma once
// Rectification against a simulated session's ground truth: how far the homography is from the
// exact one, how far each measured corner is from the truth, and how close the texture comes to
// the ideal one.
#include <vector>

#include "rectify/rectify_image.hpp"
#include "truth/ground_truth.hpp"

namespace btfkit::rectify {

struct TruthErrors {
  double homography_px = 0;            // max displacement of the sample's four corners (undistorted px)
  std::vector<double> corner_errors_px;  // |measured - true| per used corner (distorted px)
  double texture_rmse = 0;             // over valid texels, frame units (1 = full scale)
  double texture_psnr_db = 0;          // 20 log10(1 / rmse)
};

// Max over the sample rectangle's corners of the distance between the two homographies' images.
double homography_error_px(const Eigen::Matrix3d& H, const Eigen::Matrix3d& H_true, const RectMm& sample);

// `texture_scale` multiplies the texture before the comparison (a merged bracket's radiance per
// microsecond times the exposure of the frame whose ideal texture it is compared with).
TruthErrors compare_with_truth(const RectifiedImage& r, const truth::FrameTruth& truth,
                               const CameraModel& true_camera, const RectMm& sample,
                               const Image* ideal_texture, double texture_scale = 1);

}  // namespace btfkit::rectify
