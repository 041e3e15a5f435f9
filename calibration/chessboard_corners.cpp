#include "calibration/chessboard_corners.hpp"

#include <algorithm>
#include <array>
#include <optional>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "core/statistics.hpp"
#include "rectify/edge_refine.hpp"
#include "rectify/homography.hpp"
#include "rectify/rectify_image.hpp"

namespace btfkit::calibration {
namespace {

using Eigen::Vector2d;

// The pattern's corners, outer ones included: (columns + 2) x (rows + 2), index (i + 1, j + 1)
// for corner (i, j), i in [-1, columns]. Inner ones as measured; outer ones predicted by a
// homography of the nearest 3 x 3 inner corners (close enough for the edge search, whatever the
// lens does over the whole board).
std::vector<Vector2d> pattern_corners(const std::vector<CornerObservation>& inner, const Chessboard& b) {
  const int W = b.columns + 2, Hn = b.rows + 2;
  std::vector<Vector2d> all(size_t(W * Hn));
  for (int j = -1; j <= b.rows; ++j)
    for (int i = -1; i <= b.columns; ++i) {
      Vector2d& out = all[size_t((j + 1) * W + (i + 1))];
      if (i >= 0 && j >= 0 && i < b.columns && j < b.rows) {
        out = inner[size_t(j * b.columns + (b.columns - 1 - i))].pixel;
        continue;
      }
      const int ci = std::clamp(i, 1, b.columns - 2), cj = std::clamp(j, 1, b.rows - 2);
      std::vector<rectify::Correspondence> c;
      for (int dj = -1; dj <= 1; ++dj)
        for (int di = -1; di <= 1; ++di) {
          const int ii = std::clamp(ci + di, 0, b.columns - 1), jj = std::clamp(cj + dj, 0, b.rows - 1);
          const Vector2d px = inner[size_t(jj * b.columns + (b.columns - 1 - ii))].pixel;
          c.push_back({Vector2d(ii, jj), px, px, 0, 1});
        }
      const Eigen::Matrix3d H = rectify::fit_homography_dlt(c);
      const Eigen::Vector3d p = H * Eigen::Vector3d(i, j, 1);
      out = p.head<2>() / p.z();
    }
  return all;
}

}  // namespace

std::vector<CornerObservation> find_chessboard_corners(const Image& photo, const Chessboard& board,
                                                       const CameraModel* camera, bool refine) {
  // The same 8-bit input the tag detector gets: linear luminance, no tone curve, so a blurred
  // edge keeps its midpoint where the linear image has it.
  rectify::GreyU8 grey = rectify::detector_input(photo);
  const cv::Mat image(grey.height, grey.width, CV_8UC1, grey.pixels.data());
  std::vector<cv::Point2f> found;
  // EXHAUSTIVE: fewer misses on strongly tilted boards; ACCURACY: its own sub-pixel fit, a better
  // start for the edge fits.
  const int flags = cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_EXHAUSTIVE | cv::CALIB_CB_ACCURACY;
  if (!cv::findChessboardCornersSB(image, cv::Size(board.columns, board.rows), found, flags)) return {};
  if (int(found.size()) != board.columns * board.rows) return {};
  std::vector<CornerObservation> out;
  out.reserve(found.size());
  // The SB detector's corner k = r * columns + c is board corner (columns - 1 - c, r) of the
  // right-handed board frame whose z points out of the printed side (OpenCV's order runs
  // clockwise in the image, the board's counter-clockwise seen from the camera); measured on
  // asymmetric patterns at any roll (docs/formats.md). Its coordinates have integer pixel
  // centres, as btfkit's do.
  for (int k = 0; k < int(found.size()); ++k)
    out.push_back({board.corner_mm(board.columns - 1 - k % board.columns, k / board.columns),
                   Vector2d(found[size_t(k)].x, found[size_t(k)].y), k});
  return refine ? refine_chessboard_corners(photo, board, std::move(out), camera) : out;
}

std::vector<CornerObservation> refine_chessboard_corners(const Image& photo, const Chessboard& board,
                                                         std::vector<CornerObservation> out,
                                                         const CameraModel* camera) {
  if (out.size() != size_t(board.columns) * size_t(board.rows)) return {};
  // Which squares are black: darker at their centre than the pattern's median square.
  const int W = board.columns + 2;
  const std::vector<Vector2d> corners = pattern_corners(out, board);
  auto corner = [&](int i, int j) { return corners[size_t((j + 1) * W + (i + 1))]; };
  auto luminance = [&](const Vector2d& p) {
    const int x = std::clamp(int(std::lround(p.x())), 0, photo.width - 1), y = std::clamp(int(std::lround(p.y())), 0, photo.height - 1);
    return rectify::luminance_at(photo, size_t(y) * size_t(photo.width) + size_t(x));
  };
  std::vector<double> centre_values;  // luminance_at's floats, exactly: the same median and comparisons
  for (int j = -1; j < board.rows; ++j)
    for (int i = -1; i < board.columns; ++i)
      centre_values.push_back(luminance(0.25 * (corner(i, j) + corner(i + 1, j) + corner(i + 1, j + 1) + corner(i, j + 1))));
  const double threshold = upper_median(centre_values);

  // Each black square's corners from its four fitted edge lines; sums per inner corner.
  std::vector<Vector2d> sum(out.size(), Vector2d::Zero());
  std::vector<int> count(out.size(), 0);
  size_t square = 0;
  for (int j = -1; j < board.rows; ++j)
    for (int i = -1; i < board.columns; ++i, ++square) {
      if (!(centre_values[square] < threshold)) continue;
      // apriltag's corner order, (-1, 1), (1, 1), (1, -1), (-1, -1) of the square.
      const std::array<std::pair<int, int>, 4> ij = {{{i, j + 1}, {i + 1, j + 1}, {i + 1, j}, {i, j}}};
      std::array<Vector2d, 4> quad;
      for (int k = 0; k < 4; ++k) quad[size_t(k)] = corner(ij[size_t(k)].first, ij[size_t(k)].second);
      // width_at_border 2: the profiles reach a quarter of a square either side of an edge.
      const auto refined = rectify::refine_tag_corners(photo, quad, 2, camera);
      if (!refined) continue;
      for (int k = 0; k < 4; ++k) {
        const auto [ci, cj] = ij[size_t(k)];
        if (ci < 0 || cj < 0 || ci >= board.columns || cj >= board.rows) continue;
        const size_t n = size_t(cj * board.columns + (board.columns - 1 - ci));
        sum[n] += refined->corners[size_t(k)];
        ++count[n];
      }
    }
  for (size_t n = 0; n < out.size(); ++n)
    if (count[n] > 0) out[n].pixel = sum[n] / count[n];
  return out;
}

}  // namespace btfkit::calibration
