#include "rectify/tag_report_drawing.hpp"

#include <algorithm>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "rectify/homography.hpp"

namespace btfkit::rectify {

namespace {

cv::Point point(const Eigen::Vector2d& p) { return {int(std::lround(p.x())), int(std::lround(p.y()))}; }

void quad(cv::Mat& m, const std::array<Eigen::Vector2d, 4>& c, const cv::Scalar& colour, int thickness) {
  std::vector<cv::Point> pts;
  for (const auto& p : c) pts.push_back(point(p));
  cv::polylines(m, pts, true, colour, thickness, cv::LINE_AA);
}

}  // namespace

Image draw_tag_report(const Image& photo, const TagReport& report, const Board* board, const CameraModel* camera) {
  Image out(photo.width, photo.height, 3);
  const size_t n = size_t(photo.width) * size_t(photo.height);
  std::vector<float> lum(n);
  for (size_t k = 0; k < n; ++k) lum[k] = luminance_at(photo, k);
  std::vector<float> sorted = lum;
  const size_t at = std::min(n - 1, size_t(double(n) * 0.995));
  std::nth_element(sorted.begin(), sorted.begin() + long(at), sorted.end());
  const float scale = sorted[at] > 0 ? 1 / sorted[at] : 1;
  for (size_t k = 0; k < n; ++k)
    for (int c = 0; c < 3; ++c) out.pixels[3 * k + size_t(c)] = std::clamp(lum[k] * scale, 0.0f, 1.0f);

  cv::Mat m(photo.height, photo.width, CV_32FC3, out.pixels.data());  // RGB order: colours below are (r, g, b)
  const int thick = std::max(1, photo.width / 1000);
  const double font = std::max(0.4, photo.width / 2000.0);
  const cv::Scalar red(1, 0, 0), green(0, 1, 0), yellow(1, 1, 0), orange(1, 0.4, 0), magenta(1, 0, 1);
  for (const DetectedTag& t : report.tags) {
    quad(m, t.detector_px, red, thick);
    if (t.refined_px)
      for (const auto& p : *t.refined_px) cv::circle(m, point(p), 2 + 2 * thick, green, thick, cv::LINE_AA);
    Eigen::Vector2d centre(0, 0);
    for (const auto& p : t.detector_px) centre += p / 4;
    const bool fine = report.with_board ? t.used : t.decoded_well;
    cv::putText(m, std::to_string(t.id), point(centre), cv::FONT_HERSHEY_SIMPLEX, font, fine ? yellow : orange, thick,
                cv::LINE_AA);
  }
  if (board && report.homography)
    for (int id : report.missing)
      if (const BoardTag* tag = board->find_tag(id)) {
        std::array<Eigen::Vector2d, 4> px;
        for (size_t k = 0; k < 4; ++k) px[k] = project_board_point(*report.homography, camera, tag->corners_mm[k]);
        quad(m, px, magenta, thick);
      }
  return out;
}

}  // namespace btfkit::rectify
