// Rectification accuracy against a simulated session's ground truth, for btfkit's pipeline and
// for the baseline a user would script (apriltag at quad_decimate 1 + OpenCV findHomography).
//   build/bench/rectify_accuracy SESSION_DIR
// Make the session with: btfkit sim --config examples/sim/rectify-accuracy.json --out SESSION_DIR
#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include <opencv2/calib3d.hpp>

#include "core/session.hpp"
#include "rectify/truth_check.hpp"
#include "truth/ground_truth.hpp"

using namespace btfkit;
using namespace btfkit::rectify;

namespace {

double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

struct Row {
  std::string name;
  std::vector<double> corners, homography, psnr;
  int accepted = 0, images = 0;
};

// OpenCV baseline on the detector's raw corners: undistort them, findHomography (RANSAC 3 px).
Eigen::Matrix3d opencv_homography(const std::vector<Correspondence>& c) {
  std::vector<cv::Point2d> from, to;
  for (const auto& k : c) {
    from.emplace_back(k.board_mm.x(), k.board_mm.y());
    to.emplace_back(k.pixel_undistorted.x(), k.pixel_undistorted.y());
  }
  const cv::Mat H = cv::findHomography(from, to, cv::RANSAC, 3.0);
  Eigen::Matrix3d out;
  for (int r = 0; r < 3; ++r)
    for (int col = 0; col < 3; ++col) out(r, col) = H.at<double>(r, col);
  return out / out(2, 2);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: rectify_accuracy SESSION_DIR\n");
    return 2;
  }
  const Session s = read_session(argv[1]);
  const truth::GroundTruth truth = truth::read_ground_truth(argv[1]);
  const CameraModel& cam = s.header.cameras[0].model;
  const TextureFrame frame = truth.header.texture;

  struct Variant {
    std::string name;
    float decimate;
    bool refine_corners, refine_h, opencv, true_h = false, edge_shift = true;
  };
  const std::vector<Variant> variants = {
      {"baseline: apriltag dec 1 + OpenCV findHomography", 1, false, false, true},
      {"apriltag dec 1 corners + DLT", 1, false, false, false},
      {"apriltag dec 2 corners + DLT", 2, false, false, false},
      {"apriltag dec 4 corners + DLT", 4, false, false, false},
      {"dec 4 + edge-refined corners + DLT", 4, true, false, false},
      {"dec 4 + edge-refined corners + Ceres, no edge-shift estimate", 4, true, true, false, false, false},
      {"dec 4 + edge-refined corners + Ceres with edge shifts (btfkit)", 4, true, true, false},
      {"ground-truth homography (the resampling floor)", 4, true, true, false, true},
  };
  std::printf("%zu frames of %s, %dx%d\n\n", s.frames.size(), argv[1], cam.width, cam.height);
  std::printf("| method | accepted | corner error median (px) | corner p90 | homography error median (px) | mean | max | texture PSNR median (dB) |\n|---|---|---|---|---|---|---|---|\n");
  for (const auto& v : variants) {
    RectifyOptions o;
    o.detector.decimate = v.decimate;
    o.refine_corners = v.refine_corners;
    o.refine_homography = v.refine_h;
    o.estimate_edge_shift = v.edge_shift;
    o.max_rms_px = 1e9;  // measure everything, judge nothing
    Rectifier rect(s.board, cam, frame, o);
    Row row;
    row.name = v.name;
    for (const auto& rec : s.frames) {
      const Image photo = load_image(s.dir / rec.file);
      RectifiedImage r = rect.rectify(photo);
      ++row.images;
      if (r.corners.empty()) continue;
      const truth::FrameTruth& t = truth.frame(rec.frame);
      if (v.opencv) r.homography = opencv_homography(r.corners);
      if (v.true_h) r.homography = t.homography;
      // Every row's texture is warped the same way, whatever the verdict, so PSNRs compare.
      WarpResult w = warp_to_texture(photo, r.homography, &cam, frame, o.warp);
      r.texture = std::move(w.texture);
      r.mask = std::move(w.mask);
      const Image ideal = load_image(truth.dir / t.texture_file);
      const TruthErrors e = compare_with_truth(r, t, cam, s.board.sample, &ideal);
      row.corners.insert(row.corners.end(), e.corner_errors_px.begin(), e.corner_errors_px.end());
      row.homography.push_back(e.homography_px);
      row.psnr.push_back(e.texture_psnr_db);
      row.accepted += r.quality.accepted;
    }
    std::vector<double> c = row.corners;
    std::sort(c.begin(), c.end());
    const double p90 = c.empty() ? NAN : c[c.size() * 9 / 10];
    double mean_h = 0;
    for (double h : row.homography) mean_h += h / double(row.homography.size());
    std::printf("| %s | %d/%d | %.4f | %.4f | %.4f | %.5f | %.4f | %s |\n", row.name.c_str(), row.accepted, row.images, median(row.corners), p90,
                median(row.homography), mean_h, row.homography.empty() ? NAN : *std::max_element(row.homography.begin(), row.homography.end()),
                std::to_string(median(row.psnr)).substr(0, 5).c_str());
  }
  return 0;
}
