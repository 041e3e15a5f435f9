// Calibration of rendered photos against the simulator's ground truth: the acceptance figures of
// docs/calibration.md, on the example calibration capture (20 photos, 1280x960, noise and blur,
// a lens with k1 = -0.25).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <map>
#include <memory>

#include "calibration/camera_calibration.hpp"
#include "calibration/chessboard_corners.hpp"
#include "calibration/projection_uncertainty.hpp"
#include "core/direction.hpp"
#include "core/json_io.hpp"
#include "rectify/batch.hpp"
#include "sim/calibration_capture.hpp"
#include "support/temp_dir.hpp"

using namespace btfkit;

namespace {

struct Capture {
  test::TempDir dir{"calibration-sim"};
  sim::CalibrationTruth truth;
  std::vector<std::filesystem::path> files;
};

// Made once for the whole test executable: rendering 20 photos is the slow part.
const Capture& capture_of(const std::string& example) {
  static std::map<std::string, std::unique_ptr<Capture>> made;
  auto& c = made[example];
  if (!c) {
    c = std::make_unique<Capture>();
    sim::SimConfig config;
    sim::update_from_json(config, read_json_file(std::filesystem::path(BTFKIT_SOURCE_DIR) / "examples/sim" / example));
    ProgressOptions quiet;
    quiet.enabled = false;
    sim::run_calibration_capture(config, c->dir.path / "capture", quiet);
    c->truth = sim::read_calibration_truth(c->dir.path / "capture");
    for (const auto& p : c->truth.photos) c->files.push_back(c->dir.path / "capture" / p.file);
  }
  return *c;
}

calibration::CameraCalibration calibrate(const Capture& c, calibration::CameraCalibrationOptions o = {}) {
  calibration::CornerDetectionOptions d;
  d.load.transfer = c.truth.transfer;
  d.progress.enabled = false;
  return calibration::calibrate_camera_from_files(c.files, c.truth.board, d, o);
}

double max_projection_error(const CameraModel& a, const CameraModel& truth) {
  double worst = 0;
  for (const auto& q : calibration::image_grid(truth.width, truth.height, 32, 24))
    worst = std::max(worst, calibration::projection_difference(truth, a, q));
  return worst;
}

// Direction from the board's centre to the camera centre, board frame.
Eigen::Vector3d view_dir(const CameraPose& p, const Eigen::Vector3d& board_centre) {
  return (p.centre() - board_centre).normalized();
}

// The largest angle between a calibrated photo's view direction and the true one.
double worst_view_dir_error_deg(const calibration::CameraCalibration& cal, const sim::CalibrationTruth& truth,
                                const Eigen::Vector3d& board_centre) {
  double worst = 0;
  for (size_t k = 0; k < cal.photos.size(); ++k)
    worst = std::max(worst, rad_to_deg(angle_between(view_dir(cal.photos[k].pose, board_centre),
                                                     view_dir(truth.photos[k].pose, board_centre))));
  return worst;
}

}  // namespace

TEST_CASE("calibration of rendered photos meets the acceptance figures", "[calibration][sim][heavy]") {
  const Capture& c = capture_of("calibration.json");
  const CameraModel& t = c.truth.camera;
  const auto cal = calibrate(c);
  const CameraModel& m = cal.camera;
  std::printf("calibration.json: fx %.4f (true %.4f), fy %.4f (%.4f), cx %.4f (%.4f), cy %.4f (%.4f), k1 %.6f (%.6f)\n",
              m.fx, t.fx, m.fy, t.fy, m.cx, t.cx, m.cy, t.cy, m.distortion.k1, t.distortion.k1);
  std::printf("  RMS %.4f px, projection error vs truth max %.4f px, uncertainty max %.4f px\n", cal.bundle.rms_px,
              max_projection_error(m, t), cal.uncertainty_max_px);
  REQUIRE(cal.bundle.converged);
  CHECK(cal.rounds == 2);
  for (const auto& p : cal.photos) CHECK(p.used);
  CHECK(std::abs(m.fx / t.fx - 1) < 2e-4);
  CHECK(std::abs(m.fy / t.fy - 1) < 2e-4);
  CHECK(std::abs(m.cx - t.cx) < 0.25);
  CHECK(std::abs(m.cy - t.cy) < 0.25);
  CHECK(max_projection_error(m, t) < 0.3);

  // Each photo's measured pose: the direction to the camera as seen from the board's centre.
  Eigen::Vector2d lo = c.truth.board.tags.front().corners_mm[0], hi = lo;
  for (const auto& tag : c.truth.board.tags)
    for (const auto& k : tag.corners_mm) lo = lo.cwiseMin(k), hi = hi.cwiseMax(k);
  const Eigen::Vector3d centre(0.5 * (lo.x() + hi.x()), 0.5 * (lo.y() + hi.y()), 0);
  const double worst_deg = worst_view_dir_error_deg(cal, c.truth, centre);
  std::printf("  view directions: worst error %.4f degrees\n", worst_deg);
  CHECK(worst_deg < 0.05);

  // Cross-validation consistent with the uncertainty.
  const auto& x = cal.cross_validation;
  REQUIRE(x.done);
  std::printf("  cross-validation: %.4f px RMS (max %.4f), predicted %.4f px\n", x.rms_difference_px,
              x.max_difference_px, x.predicted_rms_px);
  CHECK(x.rms_difference_px < 3 * x.predicted_rms_px);
  CHECK(x.rms_difference_px > x.predicted_rms_px / 3);

  // OpenCV on the same corners, beside btfkit's.
  REQUIRE(cal.opencv.done);
  const auto ours = calibration::intrinsic_vector(m), theirs = calibration::intrinsic_vector(cal.opencv.camera);
  for (int k = 0; k < 9; ++k) {
    std::printf("  %-3s btfkit %14.6f +- %10.6f   OpenCV %14.6f +- %10.6f\n", calibration::intrinsic_name(k), ours(k),
                cal.parameters[size_t(k)].sigma, theirs(k), cal.opencv.sigma[size_t(k)]);
    INFO(calibration::intrinsic_name(k));
    CHECK(std::abs(ours(k) - theirs(k)) < cal.opencv.sigma[size_t(k)]);
  }
}

TEST_CASE("chessboard corners: the edge fits beat OpenCV's own, and the camera calibrates", "[calibration][sim]") {
  const Capture& c = capture_of("calibration-chessboard.json");
  REQUIRE(c.truth.board.is_chessboard());
  const Chessboard& board = *c.truth.board.chessboard;
  // Corner errors against the truth, through the true lens (as in the second round).
  std::vector<double> raw, refined;
  for (size_t k = 0; k < 6; ++k) {
    const Image photo = load_image(c.files[k], {c.truth.transfer});
    const auto a = calibration::find_chessboard_corners(photo, board, &c.truth.camera, false);
    const auto b = calibration::find_chessboard_corners(photo, board, &c.truth.camera, true);
    REQUIRE(a.size() == size_t(board.columns * board.rows));
    REQUIRE(b.size() == a.size());
    // btfkit labels OpenCV's corners in the board's own frame (docs/formats.md): each corner's
    // board point is where the truth puts it (a wrong labelling is off by whole squares).
    for (size_t n = 0; n < a.size(); ++n) {
      const Eigen::Vector2d truth = c.truth.distorted_pixel(k, a[n].board_mm);
      REQUIRE(b[n].board_mm == a[n].board_mm);
      raw.push_back((a[n].pixel - truth).norm());
      refined.push_back((b[n].pixel - truth).norm());
    }
  }
  auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  std::printf("chessboard corners vs truth: median %.4f px (OpenCV's) -> %.4f px (edge fits)\n", median(raw), median(refined));
  CHECK(median(refined) < 0.6 * median(raw));
  CHECK(median(refined) < 0.04);

  const auto cal = calibrate(c);
  const CameraModel& m = cal.camera;
  const CameraModel& t = c.truth.camera;
  std::printf("chessboard: fx %.4f (true %.4f), cx %.4f (%.4f), cy %.4f (%.4f), RMS %.4f px, projection error max %.4f px\n",
              m.fx, t.fx, m.cx, t.cx, m.cy, t.cy, cal.bundle.rms_px, max_projection_error(m, t));
  CHECK(cal.rounds == 2);
  CHECK(std::abs(m.fx / t.fx - 1) < 5e-4);
  CHECK(std::abs(m.cx - t.cx) < 1.0);
  CHECK(std::abs(m.cy - t.cy) < 1.0);
  // Checked where the corners were seen (54 corners reach only part of the way to the image's
  // corners): within 3x the uncertainty the calibration claims there, and under half a pixel.
  double worst = 0, worst_ratio = 0;
  for (const auto& p : cal.photos)
    for (const auto& q : p.pixels) {
      const double e = calibration::projection_difference(t, m, q);
      const double sigma = std::sqrt(calibration::projection_covariance(m, cal.bundle.covariance, q).trace());
      worst = std::max(worst, e);
      worst_ratio = std::max(worst_ratio, e / sigma);
    }
  std::printf("  projection error where corners were seen: max %.4f px, max %.2f sigma\n", worst, worst_ratio);
  CHECK(worst < 0.5);
  CHECK(worst_ratio < 3);
  // Poses are in the board's frame, as the truth's are.
  const Eigen::Vector3d centre(0.5 * (board.columns - 1) * board.square_mm, 0.5 * (board.rows - 1) * board.square_mm, 0);
  const double worst_deg = worst_view_dir_error_deg(cal, c.truth, centre);
  std::printf("  view directions: worst error %.4f degrees\n", worst_deg);
  CHECK(worst_deg < 0.1);
}
