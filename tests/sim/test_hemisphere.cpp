#include <cmath>

#include <catch2/catch.hpp>

#include "core/direction.hpp"
#include "sim/hemisphere.hpp"

using namespace btfkit;
using namespace btfkit::sim;

TEST_CASE("auto rings hold exactly the requested number of directions within the cap", "[sim][hemisphere]") {
  for (int count : {1, 2, 5, 12, 24, 81, 151}) {
    for (double theta_max : {45.0, 60.0, 75.0}) {
      const auto rings = auto_rings(count, theta_max);
      const auto dirs = ring_directions(rings);
      INFO("count " << count << ", theta_max " << theta_max);
      REQUIRE(int(dirs.size()) == count);
      CHECK(dirs[0].isApprox(Eigen::Vector3d::UnitZ()));
      double prev_theta = -1;
      for (const auto& r : rings) {
        CHECK(r.theta_deg > prev_theta);  // rings in increasing theta
        prev_theta = r.theta_deg;
      }
      for (const auto& d : dirs) {
        CHECK(d.norm() == Approx(1).margin(1e-12));
        CHECK(rad_to_deg(spherical_from_direction(d).theta) <= theta_max + 1e-9);
      }
      if (count > 1) CHECK(rings.back().theta_deg == Approx(theta_max));
    }
  }
}

TEST_CASE("explicit rings: evenly spaced in phi from the offset", "[sim][hemisphere]") {
  const auto dirs = ring_directions({{0, 1, 0}, {45, 4, 10}});
  REQUIRE(dirs.size() == 5);
  for (int i = 0; i < 4; ++i) {
    const Spherical s = spherical_from_direction(dirs[size_t(i + 1)]);
    CHECK(rad_to_deg(s.theta) == Approx(45));
    CHECK(rad_to_deg(s.phi) == Approx(10 + 90 * i));
  }
  CHECK_THROWS_WITH(ring_directions({{95, 3, 0}}), Catch::Matchers::Contains("theta in [0, 90)"));
  CHECK_THROWS_WITH(auto_rings(0, 60), Catch::Matchers::Contains("at least 1"));
}
