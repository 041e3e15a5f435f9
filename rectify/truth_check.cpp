#include "rectify/truth_check.hpp"

#include <cmath>

namespace btfkit::rectify {

double homography_error_px(const Eigen::Matrix3d& H, const Eigen::Matrix3d& H_true, const RectMm& s) {
  double worst = 0;
  for (const auto& [x, y] : {std::pair{s.x0, s.y0}, {s.x1, s.y0}, {s.x1, s.y1}, {s.x0, s.y1}}) {
    const Eigen::Vector3d a = H * Eigen::Vector3d(x, y, 1), b = H_true * Eigen::Vector3d(x, y, 1);
    worst = std::max(worst, (a.head<2>() / a.z() - b.head<2>() / b.z()).norm());
  }
  return worst;
}

TruthErrors compare_with_truth(const RectifiedImage& r, const truth::FrameTruth& truth,
                               const CameraModel& camera, const RectMm& sample, const Image* ideal,
                               double texture_scale) {
  TruthErrors e;
  e.homography_px = homography_error_px(r.homography, truth.homography, sample);
  for (const auto& c : r.corners)
    e.corner_errors_px.push_back((project_board_point(truth.homography, &camera, c.board_mm) - c.pixel).norm());
  if (ideal && !r.texture.empty() && ideal->width == r.texture.width && ideal->height == r.texture.height) {
    double sq = 0;
    long n = 0;
    const int C = std::min(ideal->channels, r.texture.channels);
    for (int y = 0; y < ideal->height; ++y)
      for (int x = 0; x < ideal->width; ++x) {
        if (r.mask.at(x, y) < 0.5f) continue;
        for (int ch = 0; ch < C; ++ch) {
          const double d = texture_scale * r.texture.at(x, y, ch) - ideal->at(x, y, ch);
          sq += d * d;
          ++n;
        }
      }
    e.texture_rmse = n ? std::sqrt(sq / double(n)) : 0;
    e.texture_psnr_db = e.texture_rmse > 0 ? -20 * std::log10(e.texture_rmse) : INFINITY;
  }
  return e;
}

}  // namespace btfkit::rectify
