#include "calibration/camera_calibration.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>

#include "calibration/projection_uncertainty.hpp"
#include "support/synthetic_views.hpp"

using namespace btfkit;
using calibration::CalibrationRefused;
using Catch::Contains;

namespace {

double max_projection_difference(const CameraModel& a, const CameraModel& b) {
  double worst = 0;
  for (const auto& q : calibration::image_grid(a.width, a.height, 32, 24))
    worst = std::max(worst, calibration::projection_difference(a, b, q));
  return worst;
}

// The message of the CalibrationRefused the photos give ("" if they were calibrated).
std::string refusal(const std::vector<calibration::CalibrationPhoto>& photos, const calibration::CameraCalibrationOptions& o) {
  try {
    calibration::calibrate_camera(photos, o);
  } catch (const CalibrationRefused& e) {
    return e.what();
  }
  return "";
}

calibration::CameraCalibrationOptions quick_options() {
  calibration::CameraCalibrationOptions o;
  o.threads = 2;
  return o;
}

}  // namespace

TEST_CASE("noise-free corners give the true camera and poses", "[calibration]") {
  const CameraModel truth = test::strong_lens_camera();
  const auto views = test::synthetic_views(truth, 12, 0.0, 1);
  auto o = quick_options();
  o.cross_validate = false;
  const auto cal = calibration::calibrate_camera(views.photos, o);
  CHECK(cal.bundle.converged);
  CHECK(std::abs(cal.camera.fx - truth.fx) < 1e-6);
  CHECK(std::abs(cal.camera.fy - truth.fy) < 1e-6);
  CHECK(std::abs(cal.camera.cx - truth.cx) < 1e-6);
  CHECK(std::abs(cal.camera.cy - truth.cy) < 1e-6);
  CHECK(std::abs(cal.camera.distortion.k1 - truth.distortion.k1) < 1e-8);
  CHECK(max_projection_difference(cal.camera, truth) < 1e-6);
  CHECK(cal.bundle.rms_px < 1e-7);
  for (size_t k = 0; k < views.poses.size(); ++k) {
    CHECK((cal.photos[k].pose.t - views.poses[k].t).norm() < 1e-6);
    CHECK((cal.photos[k].pose.R - views.poses[k].R).norm() < 1e-9);
  }
}

TEST_CASE("errors under noise match the reported uncertainty", "[calibration]") {
  // Over several noise draws the parameter errors, divided by their reported 1-sigma, scatter
  // like a standard normal: their RMS is near 1 (neither over- nor under-confident).
  const CameraModel truth = test::strong_lens_camera();
  const auto t = calibration::intrinsic_vector(truth);
  double sum_sq = 0;
  int n = 0;
  auto o = quick_options();
  o.cross_validate = false;
  o.opencv_reference = false;
  for (unsigned seed = 1; seed <= 8; ++seed) {
    const auto views = test::synthetic_views(truth, 15, 0.05, seed);
    const auto cal = calibration::calibrate_camera(views.photos, o);
    REQUIRE(cal.bundle.covariance_ok);
    CHECK(std::abs(cal.bundle.sigma0_px - 0.05) < 0.005);  // the noise put in
    for (const auto& p : cal.parameters) {
      if (p.fixed) continue;
      const double z = (p.value - t(p.index)) / p.sigma;
      sum_sq += z * z;
      ++n;
    }
  }
  const double rms_z = std::sqrt(sum_sq / n);
  std::printf("RMS of (error / reported sigma) over %d parameter estimates: %.3f\n", n, rms_z);
  INFO("RMS of error / sigma over " << n << " parameter estimates: " << rms_z);
  CHECK(rms_z > 0.6);
  CHECK(rms_z < 1.5);
}

TEST_CASE("OpenCV's calibrateCamera on the same corners agrees within its own uncertainty", "[calibration]") {
  const CameraModel truth = test::strong_lens_camera();
  const auto views = test::synthetic_views(truth, 20, 0.05, 11);
  auto o = quick_options();
  o.cross_validate = false;
  const auto cal = calibration::calibrate_camera(views.photos, o);
  REQUIRE(cal.opencv.done);
  const auto cv = calibration::intrinsic_vector(cal.opencv.camera);
  for (const auto& p : cal.parameters) {
    const int k = p.index;
    std::printf("%-3s btfkit %14.6f +- %10.6f   OpenCV %14.6f +- %10.6f\n", p.name.c_str(), p.value, p.sigma, cv(k),
                cal.opencv.sigma[size_t(k)]);
    INFO(p.name);
    CHECK(std::abs(p.value - cv(k)) < cal.opencv.sigma[size_t(k)]);
    // The two uncertainties are two estimates of the same thing, but OpenCV 4.6 divides the sum
    // of squared residuals over 2N coordinates by N - P (points, not coordinates), so its sigmas
    // are sqrt(2) too large; the test above shows btfkit's are the right size.
    CHECK(p.sigma == Approx(cal.opencv.sigma[size_t(k)] / std::sqrt(2.0)).epsilon(0.05));
  }
  CHECK(cal.opencv.rms_px == Approx(cal.bundle.rms_px).epsilon(1e-3));
}

TEST_CASE("cross-validation differences are consistent with the reported uncertainty", "[calibration]") {
  const CameraModel truth = test::strong_lens_camera();
  for (unsigned seed : {3u, 4u}) {
    const auto views = test::synthetic_views(truth, 20, 0.05, seed);
    auto o = quick_options();
    o.opencv_reference = false;
    const auto cal = calibration::calibrate_camera(views.photos, o);
    const auto& x = cal.cross_validation;
    REQUIRE(x.done);
    CHECK(x.photos_a == 10);
    CHECK(x.photos_b == 10);
    INFO("measured " << x.rms_difference_px << " px RMS, predicted " << x.predicted_rms_px << " px");
    CHECK(x.rms_difference_px < 3 * x.predicted_rms_px);
    CHECK(x.rms_difference_px > x.predicted_rms_px / 3);
    CHECK(x.max_difference_px >= x.rms_difference_px);
    // And the full set's own projection uncertainty is the right size: its error against the
    // true model is within 3x of what it claims, over the grid.
    double err_sq = 0, claimed_sq = 0;
    for (const auto& q : calibration::image_grid(truth.width, truth.height)) {
      err_sq += std::pow(calibration::projection_difference(cal.camera, truth, q), 2);
      claimed_sq += calibration::projection_covariance(cal.camera, cal.bundle.covariance, q).trace();
    }
    CHECK(std::sqrt(err_sq) < 3 * std::sqrt(claimed_sq));
  }
}

TEST_CASE("photos that cannot calibrate a camera are refused with the reason", "[calibration]") {
  const CameraModel truth = test::strong_lens_camera();
  auto o = quick_options();
  SECTION("two photos") {
    const auto views = test::synthetic_views(truth, 2, 0.05, 5);
    CHECK_THAT(refusal(views.photos, o), Contains("only 2 usable photos of 2 (at least 3 needed)"));
  }
  SECTION("fronto-parallel photos only") {
    const auto views = test::synthetic_views(truth, 10, 0.05, 6, /*tilt_deg=*/2);
    const std::string why = refusal(views.photos, o);
    CHECK_THAT(why, Contains("nearly fronto-parallel") && Contains("tilt the board"));
  }
  SECTION("corners only in the image centre") {
    const auto views = test::synthetic_views(truth, 10, 0.05, 7, 35, /*spread=*/0.05, /*n=*/6, /*distance_mm=*/900);
    CHECK_THAT(refusal(views.photos, o), Contains("cover only the image centre") && Contains("% of the image's cells"));
    o.allow_small_coverage = true;
    CHECK(calibration::calibrate_camera(views.photos, o).corner_reach < 0.6);
  }
  SECTION("a photo named in --drop that does not exist") {
    const auto views = test::synthetic_views(truth, 6, 0.05, 8);
    o.drop = {"nosuch.png"};
    CHECK_THROWS_WITH(calibration::calibrate_camera(views.photos, o), Contains("--drop nosuch.png: no such photo"));
  }
}

TEST_CASE("a photo that does not fit is named and can be dropped", "[calibration]") {
  const CameraModel truth = test::strong_lens_camera();
  auto views = test::synthetic_views(truth, 12, 0.03, 9);
  // Photo 4's corners were measured on a board that moved between exposure and... a bad photo:
  // a 2 px shift of half its corners.
  auto& bad = views.photos[4].corners;
  for (size_t k = 0; k < bad.size() / 2; ++k) bad[k].pixel.x() += 2.0;
  auto o = quick_options();
  o.cross_validate = false;
  o.opencv_reference = false;
  const auto cal = calibration::calibrate_camera(views.photos, o);
  CHECK_THAT(cal.photos[4].note, Contains("does not fit") && Contains("--drop photo4.png"));
  int other_notes = 0;
  for (size_t k = 0; k < cal.photos.size(); ++k) other_notes += k != 4 && !cal.photos[k].note.empty();
  CHECK(other_notes == 0);
  CHECK(!cal.outliers.empty());
  for (const auto& x : cal.outliers) CHECK(x.photo == "photo4.png");
  o.drop = {"photo4.png"};
  const auto dropped = calibration::calibrate_camera(views.photos, o);
  CHECK_FALSE(dropped.photos[4].used);
  CHECK(dropped.photos[4].note == "dropped (--drop)");
  CHECK(dropped.bundle.rms_px < 0.06);
  CHECK(std::abs(dropped.camera.fx - truth.fx) < 3 * dropped.parameters[0].sigma + 1e-9);
}

TEST_CASE("the rational lens model recovers k4..k6", "[calibration]") {
  CameraModel truth = test::strong_lens_camera();
  truth.distortion.k4 = 0.1;
  truth.distortion.k5 = -0.02;
  truth.distortion.k6 = 0.01;
  const auto views = test::synthetic_views(truth, 15, 0.0, 10);
  auto o = quick_options();
  o.model = calibration::LensModel::OpenCV8;
  o.cross_validate = false;
  const auto cal = calibration::calibrate_camera(views.photos, o);
  // The rational model is not unique in its coefficients, but its projection is.
  CHECK(max_projection_difference(cal.camera, truth) < 1e-4);
  CHECK(cal.parameters.size() == 12);
  o.model = calibration::LensModel::OpenCV5;
  const auto five = calibration::calibrate_camera(views.photos, o);
  CHECK(five.parameters.size() == 9);
  CHECK(five.camera.distortion.k4 == 0);
  CHECK(five.bundle.rms_px > 10 * cal.bundle.rms_px);  // the wrong model cannot fit exact data
}
