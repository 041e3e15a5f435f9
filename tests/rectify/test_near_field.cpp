// The near-field spread of an LED over the sample against the closed form.
#include <catch2/catch.hpp>

#include <cmath>

#include "rectify/near_field.hpp"

using namespace btfkit;

TEST_CASE("near field: an LED 300 mm above a 40 mm sample's centre", "[rectify][near-field]") {
  const rectify::NearFieldSpread s = rectify::near_field_spread({0, 0, 300}, {-20, -20, 20, 20});
  // The corners are farthest: 20 sqrt(2) mm off the axis.
  const double d = 20 * std::sqrt(2.0);
  CHECK(s.direction_deg == Approx(std::atan(d / 300) * 180 / M_PI).epsilon(1e-12));
  // cos / r^2 at the centre, 1 / 300^2; at a corner 300 / r^3.
  const double r = std::sqrt(d * d + 300 * 300);
  CHECK(s.irradiance_ratio == Approx((1.0 / (300.0 * 300)) / (300 / (r * r * r))).epsilon(1e-12));
  // Far away, it is a distant light.
  CHECK(rectify::near_field_spread({0, 0, 1e7}, {-20, -20, 20, 20}).direction_deg < 1e-3);
  // Below the plane: no light, an infinite ratio.
  CHECK(std::isinf(rectify::near_field_spread({100, 0, -1}, {-20, -20, 20, 20}).irradiance_ratio));
}
