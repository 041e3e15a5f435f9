// Where a lens model folds (rectify/lens_fold.hpp), against the closed form of a k1-only model:
// r (1 + k1 r^2) peaks at r = 1 / sqrt(-3 k1).
#include <cmath>

#include <catch2/catch.hpp>

#include "rectify/lens_fold.hpp"

using namespace btfkit;
using namespace btfkit::rectify;

namespace {

CameraModel barrel(double k1) {
  CameraModel c;
  c.width = 640;
  c.height = 480;
  c.fx = c.fy = 800;
  c.cx = 319.5;
  c.cy = 239.5;
  c.distortion.k1 = k1;
  return c;
}

}  // namespace

TEST_CASE("lens fold: the radius where r R(r^2) peaks, none without a fold", "[rectify][fold]") {
  for (double k1 : {-0.5, -0.2, -18.0}) {
    const CameraModel c = barrel(k1);
    CHECK(fold_radius(&c) == Approx(1 / std::sqrt(-3 * k1)).epsilon(1e-7));
  }
  const CameraModel mild = barrel(-0.05);  // folds at 2.58 (69 degrees off the axis)
  CHECK(fold_radius(&mild) == Approx(1 / std::sqrt(0.15)).epsilon(1e-7));
  const CameraModel pincushion = barrel(0.1);
  CHECK(std::isinf(fold_radius(&pincushion)));
  CHECK(std::isinf(fold_radius(nullptr)));
}

TEST_CASE("lens fold: inside_fold and try_undistort_pixel", "[rectify][fold]") {
  const CameraModel c = barrel(-0.5);  // fold at r = 0.8165, its image at 0.544
  const double fold = fold_radius(&c);
  CHECK(inside_fold(&c, fold, c.pixel_from_normalized({0.8, 0})));
  CHECK_FALSE(inside_fold(&c, fold, c.pixel_from_normalized({0.83, 0})));
  CHECK(inside_fold(nullptr, fold, {1e6, 1e6}));
  CHECK_FALSE(inside_fold(nullptr, fold, {NAN, 0}));
  const auto u = try_undistort_pixel(&c, c.pixel_from_normalized({0.5, 0}));
  REQUIRE(u);
  const double r = c.normalized_from_pixel(*u).x();
  CHECK(r * (1 - 0.5 * r * r) == Approx(0.5).epsilon(1e-12));
  CHECK_FALSE(try_undistort_pixel(&c, c.pixel_from_normalized({0.56, 0})));  // beyond 0.544: no ray
  CHECK_FALSE(try_undistort_pixel(&c, {NAN, 1}));
}
