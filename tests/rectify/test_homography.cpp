// Homography estimation against closed forms: exact recovery, a mis-identified tag, and the
// refinement in distorted pixels.
#include <cmath>

#include <catch2/catch.hpp>

#include "rectify/edge_refine.hpp"
#include "rectify/homography.hpp"
#include "sim/random.hpp"

using namespace btfkit;
using namespace btfkit::rectify;

namespace {

const Eigen::Matrix3d kH = (Eigen::Matrix3d() << 9.5, 0.8, 640, -0.6, -8.7, 480, 2e-4, -1e-4, 1).finished();

CameraModel lens() {
  CameraModel c;
  c.width = 1280;
  c.height = 960;
  c.fx = c.fy = 1100;
  c.cx = 642;
  c.cy = 478;
  c.distortion = {-0.25, 0.08, 0, 5e-4, -3e-4};
  return c;
}

// Four corners per tag on a 5 x 5 grid of tags, 10 mm apart, mapped through H and the lens,
// with Gaussian noise of sigma px in the distorted image.
std::vector<Correspondence> grid(const CameraModel* cam, double sigma, std::uint64_t seed) {
  std::vector<Correspondence> c;
  int id = 0;
  for (int ty = -2; ty <= 2; ++ty)
    for (int tx = -2; tx <= 2; ++tx, ++id)
      for (int k = 0; k < 4; ++k) {
        const Eigen::Vector2d mm(tx * 14 + (k == 1 || k == 2 ? 5 : -5), ty * 14 + (k < 2 ? -5 : 5));
        Correspondence x;
        x.board_mm = mm;
        x.tag_id = id;
        const std::uint64_t key = sim::hash_combine(seed, std::uint64_t(c.size()));
        x.pixel = project_board_point(kH, cam, mm) +
                  sigma * Eigen::Vector2d(sim::standard_normal(key), sim::standard_normal(key + 99));
        x.pixel_undistorted = undistort_pixel(cam, x.pixel);
        x.sigma_px = sigma > 0 ? sigma : 1;
        c.push_back(x);
      }
  return c;
}

double max_error(const Eigen::Matrix3d& H, const CameraModel* cam) {
  double worst = 0;
  for (double x = -30; x <= 30; x += 10)
    for (double y = -30; y <= 30; y += 10)
      worst = std::max(worst, (project_board_point(H, cam, {x, y}) - project_board_point(kH, cam, {x, y})).norm());
  return worst;
}

}  // namespace

TEST_CASE("normalised DLT recovers a homography exactly from exact points", "[rectify][homography]") {
  const auto c = grid(nullptr, 0, 1);
  double condition = 0;
  const Eigen::Matrix3d H = fit_homography_dlt(c, &condition);
  CHECK(max_error(H, nullptr) < 1e-8);
  CHECK(H(2, 2) == 1);
  CHECK(condition > 1);
  CHECK(condition < 1e3);  // normalisation keeps it well conditioned
  CHECK_THROWS_WITH(fit_homography_dlt({c.begin(), c.begin() + 3}), Catch::Matchers::Contains("at least 4"));
}

TEST_CASE("tag consensus drops a mis-identified tag", "[rectify][homography]") {
  auto c = grid(nullptr, 0.05, 2);
  // Tag 7 is really somewhere else on the board: its detected corners are at another tag's place.
  for (auto& x : c)
    if (x.tag_id == 7) x.pixel = x.pixel_undistorted = project_board_point(kH, nullptr, x.board_mm + Eigen::Vector2d(28, 14));
  const RobustFit fit = fit_homography_robust(c, 3.0);
  REQUIRE(fit.outlier_tags == std::vector<int>{7});
  CHECK(fit.inlier_tags.size() == 24);
  CHECK(max_error(fit.H, nullptr) < 0.05);
  // Without consensus the wrong tag pulls the fit far off.
  CHECK(max_error(fit_homography_dlt(c), nullptr) > 1.0);
}

TEST_CASE("refinement in distorted pixels beats DLT on undistorted points", "[rectify][homography]") {
  const CameraModel cam = lens();
  double dlt_sum = 0, refined_sum = 0;
  for (std::uint64_t seed = 10; seed < 30; ++seed) {
    const auto c = grid(&cam, 0.05, seed);
    const Eigen::Matrix3d H0 = fit_homography_dlt(c);
    const Eigen::Matrix3d H1 = refine_homography(H0, c, &cam);
    dlt_sum += max_error(H0, &cam);
    refined_sum += max_error(H1, &cam);
  }
  INFO("mean max error: DLT " << dlt_sum / 20 << " px, refined " << refined_sum / 20 << " px");
  CHECK(refined_sum < dlt_sum);
}

TEST_CASE("the robust loss resists a corner that is off but within the consensus threshold", "[rectify][homography]") {
  auto c = grid(nullptr, 0.02, 3);
  for (auto& x : c) x.sigma_px = 0.02;
  c[40].pixel += Eigen::Vector2d(1.5, -1.0);  // e.g. a partly occluded corner
  c[40].pixel_undistorted = c[40].pixel;
  const Eigen::Matrix3d H0 = fit_homography_dlt(c);
  const Eigen::Matrix3d H1 = refine_homography(H0, c, nullptr);
  INFO("DLT " << max_error(H0, nullptr) << " px, robust refinement " << max_error(H1, nullptr) << " px");
  CHECK(max_error(H1, nullptr) < 0.5 * max_error(H0, nullptr));
}

TEST_CASE("a refinement Ceres cannot evaluate keeps the DLT and says why", "[rectify][homography]") {
  const CameraModel cam = lens();
  auto c = grid(&cam, 0.05, 5);
  const Eigen::Matrix3d H0 = fit_homography_dlt(c);
  RefineOutcome good;
  const Eigen::Matrix3d H1 = refine_homography(H0, c, &cam, {}, &good);
  CHECK(good.refined);
  CHECK(good.describe() == "ceres");
  CHECK(max_error(H1, &cam) < max_error(H0, &cam));
  // A degenerate input: a corner claiming zero measurement error makes its whitened residual
  // infinite, which Ceres refuses to minimise. The DLT it started from is kept, bit for bit.
  c[7].sigma_px = 0;
  RefineOutcome failed;
  const Eigen::Matrix3d H2 = refine_homography(H0, c, &cam, {}, &failed);
  CHECK_FALSE(failed.refined);
  CHECK_FALSE(failed.failure.empty());
  CHECK_THAT(failed.describe(), Catch::Matchers::StartsWith("dlt (ceres failed: ") && Catch::Matchers::EndsWith(")"));
  CHECK(H2 == H0);
  const EdgeShiftFit shifted = refine_homography_and_edge_shift(H0, c, &cam);
  CHECK_FALSE(shifted.outcome.refined);
  CHECK(shifted.outcome.failure == failed.failure);
  CHECK(shifted.H == H0);
  for (const auto& [id, shift] : shifted.tag_shift_px) CHECK(shift == 0);
}
