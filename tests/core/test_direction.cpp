#include "core/direction.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Geometry>

#include "core/error.hpp"

using btfkit::kPi;
using Catch::Contains;
using Eigen::Vector3d;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

bool near(const Vector3d& a, const Vector3d& b, double tol) { return (a - b).norm() <= tol; }

}  // namespace

TEST_CASE("degree conversions", "[direction]") {
  CHECK(btfkit::deg_to_rad(180) == Approx(kPi));
  CHECK(btfkit::deg_to_rad(45) == Approx(kPi / 4));
  CHECK(btfkit::rad_to_deg(kPi / 2) == Approx(90));
  CHECK(btfkit::rad_to_deg(btfkit::deg_to_rad(37.5)) == Approx(37.5));
}

TEST_CASE("direction_from_spherical at known angles", "[direction]") {
  // Pole: phi does not matter.
  CHECK(near(btfkit::direction_from_spherical({0, 0}), {0, 0, 1}, 1e-15));
  CHECK(near(btfkit::direction_from_spherical({0, 2.0}), {0, 0, 1}, 1e-15));
  CHECK(near(btfkit::direction_from_spherical({kPi, 0}), {0, 0, -1}, 1e-15));
  // Equator.
  CHECK(near(btfkit::direction_from_spherical({kPi / 2, 0}), {1, 0, 0}, 1e-15));
  CHECK(near(btfkit::direction_from_spherical({kPi / 2, kPi / 2}), {0, 1, 0}, 1e-15));
  CHECK(near(btfkit::direction_from_spherical({kPi / 2, kPi}), {-1, 0, 0}, 1e-15));
  CHECK(near(btfkit::direction_from_spherical({kPi / 2, 3 * kPi / 2}), {0, -1, 0}, 1e-15));
  // 45 degrees from the normal, towards +x+y: sin 45 (cos 45, sin 45, ...) = (1/2, 1/2, 1/sqrt 2).
  CHECK(near(btfkit::direction_from_spherical({kPi / 4, kPi / 4}), {0.5, 0.5, std::sqrt(0.5)},
             1e-15));
  // theta 60, phi 120: (sin60 cos120, sin60 sin120, cos60) = (-sqrt3/4, 3/4, 1/2).
  CHECK(near(btfkit::direction_from_spherical({kPi / 3, 2 * kPi / 3}),
             {-std::sqrt(3.0) / 4, 0.75, 0.5}, 1e-15));
  const Vector3d d = btfkit::direction_from_spherical({1.234, 5.678});
  CHECK(d.norm() == Approx(1.0).epsilon(1e-15));
}

TEST_CASE("spherical_from_direction at known vectors", "[direction]") {
  auto s = btfkit::spherical_from_direction({0, 0, 1});
  CHECK(s.theta == 0);
  CHECK(s.phi == 0);

  s = btfkit::spherical_from_direction({0, 0, -3});
  CHECK(s.theta == Approx(kPi));
  CHECK(s.phi == 0);

  s = btfkit::spherical_from_direction({2, 0, 0});  // not unit: normalised first
  CHECK(s.theta == Approx(kPi / 2));
  CHECK(s.phi == 0);

  s = btfkit::spherical_from_direction({0, 1, 0});
  CHECK(s.theta == Approx(kPi / 2));
  CHECK(s.phi == Approx(kPi / 2));

  s = btfkit::spherical_from_direction({-1, 0, 0});
  CHECK(s.theta == Approx(kPi / 2));
  CHECK(s.phi == Approx(kPi));

  s = btfkit::spherical_from_direction({1, 1, std::sqrt(2.0)});
  CHECK(s.theta == Approx(kPi / 4));
  CHECK(s.phi == Approx(kPi / 4));

  // Below the surface and in the fourth quadrant: phi = 2 pi - 45 degrees, theta = 135 degrees.
  s = btfkit::spherical_from_direction({1, -1, -std::sqrt(2.0)});
  CHECK(s.theta == Approx(3 * kPi / 4));
  CHECK(s.phi == Approx(7 * kPi / 4));
}

TEST_CASE("spherical_from_direction wraps phi into 0..2 pi", "[direction]") {
  // Just below the +x axis: atan2 gives a tiny negative angle.
  auto s = btfkit::spherical_from_direction({1, -1e-3, 0});
  CHECK(s.phi == Approx(2 * kPi - 1e-3));
  CHECK(s.phi < 2 * kPi);
  // So tiny that 2 pi + phi rounds to 2 pi: must come back as 0, not 2 pi.
  s = btfkit::spherical_from_direction({1, -1e-20, 0});
  CHECK(s.phi >= 0);
  CHECK(s.phi < 2 * kPi);
  CHECK(s.phi == Approx(0).margin(1e-15));
  // Negative x axis from either side (atan2 jumps from +pi to -pi there).
  s = btfkit::spherical_from_direction({-1, -1e-13, 0.1});
  CHECK(s.phi == Approx(kPi));
  s = btfkit::spherical_from_direction({-1, 1e-13, 0.1});
  CHECK(s.phi == Approx(kPi));
  // Near the pole (within 1e-12 of the axis) phi is reported as 0.
  s = btfkit::spherical_from_direction({1e-13, -1e-13, 1});
  CHECK(s.phi == 0);
  CHECK(s.theta == Approx(0).margin(1e-12));
  s = btfkit::spherical_from_direction({-1e-13, 1e-14, -1});
  CHECK(s.phi == 0);
  CHECK(s.theta == Approx(kPi));
}

TEST_CASE("spherical <-> direction round trip over the sphere", "[direction]") {
  for (int i = 1; i < 18; ++i) {
    for (int k = 0; k < 36; ++k) {
      const btfkit::Spherical in{i * kPi / 18, k * kPi / 18};
      const Vector3d d = btfkit::direction_from_spherical(in);
      const auto out = btfkit::spherical_from_direction(d);
      CHECK(out.theta == Approx(in.theta).margin(1e-14));
      CHECK(out.phi == Approx(in.phi).margin(1e-14));
      CHECK(near(btfkit::direction_from_spherical(out), d, 1e-15));
    }
  }
}

TEST_CASE("spherical_from_direction rejects zero and non-finite vectors", "[direction]") {
  REQUIRE_THROWS_AS(btfkit::spherical_from_direction({0, 0, 0}), btfkit::Error);
  REQUIRE_THROWS_WITH(btfkit::spherical_from_direction({0, 0, 0}), Contains("zero"));
  REQUIRE_THROWS_WITH(btfkit::spherical_from_direction({kNaN, 0, 1}), Contains("not finite"));
  REQUIRE_THROWS_WITH(btfkit::spherical_from_direction({0, kInf, 1}), Contains("not finite"));
}

TEST_CASE("checked_direction normalises and names what failed", "[direction]") {
  CHECK(near(btfkit::checked_direction({0, 3, 4}, "light 7"), {0, 0.6, 0.8}, 1e-15));
  // Extreme magnitudes still normalise (a naive norm under- or overflows).
  CHECK(near(btfkit::checked_direction({3e-200, 0, 4e-200}, "tiny"), {0.6, 0, 0.8}, 1e-15));
  CHECK(near(btfkit::checked_direction({3e200, 0, 4e200}, "huge"), {0.6, 0, 0.8}, 1e-15));

  REQUIRE_THROWS_AS(btfkit::checked_direction({0, 0, 0}, "light 7"), btfkit::Error);
  REQUIRE_THROWS_WITH(btfkit::checked_direction({0, 0, 0}, "light 7"),
                      Contains("light 7") && Contains("zero"));
  REQUIRE_THROWS_WITH(btfkit::checked_direction({kNaN, 0, 1}, "view 3"),
                      Contains("view 3") && Contains("not finite"));

  // The hemisphere check is opt-in; the horizon (z = 0) is allowed.
  CHECK(near(btfkit::checked_direction({0, 0, -1}, "light 2"), {0, 0, -1}, 0));
  CHECK(near(btfkit::checked_direction({1, 0, 0}, "light 2", true), {1, 0, 0}, 0));
  REQUIRE_THROWS_WITH(btfkit::checked_direction({1, 0, -0.1}, "light 2", true),
                      Contains("light 2") && Contains("below"));
}

TEST_CASE("angle_between", "[direction]") {
  CHECK(btfkit::angle_between({1, 0, 0}, {0, 1, 0}) == Approx(kPi / 2));
  CHECK(btfkit::angle_between({1, 0, 0}, {1, 1, 0}) == Approx(kPi / 4));
  CHECK(btfkit::angle_between({0, 0, 2}, {0, 0, 5}) == 0);
  CHECK(btfkit::angle_between({1, 0, 0}, {-1, 0, 0}) == Approx(kPi));
  CHECK(btfkit::angle_between({1, 2, 3}, {-2, 1, 0}) == Approx(kPi / 2));  // orthogonal
  REQUIRE_THROWS_AS(btfkit::angle_between({0, 0, 0}, {0, 0, 1}), btfkit::Error);
  REQUIRE_THROWS_WITH(btfkit::angle_between({0, 0, 1}, {kNaN, 0, 1}), Contains("not finite"));
}

TEST_CASE("angle_between is accurate for tiny angles and near pi", "[direction]") {
  constexpr double tiny = 1e-9;
  // A generic orientation, so the test does not rely on exact zeros in the components.
  const Eigen::Matrix3d rotation =
      Eigen::AngleAxisd(0.7, Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Vector3d a = rotation * btfkit::direction_from_spherical({0.9, 0.4});
  const Vector3d b = rotation * btfkit::direction_from_spherical({0.9 + tiny, 0.4});

  // acos of the dot product cannot resolve this: cos(1e-9) rounds to 1.
  CHECK(std::acos(std::min(1.0, a.dot(b))) != Approx(tiny).epsilon(0.01));
  CHECK(btfkit::angle_between(a, b) == Approx(tiny).epsilon(1e-6));
  CHECK(btfkit::angle_between(a, -b) == Approx(kPi - tiny).epsilon(1e-15));

  // Axis-aligned case where the exact answer is known to full precision.
  CHECK(btfkit::angle_between({1, 0, 0}, {std::cos(tiny), std::sin(tiny), 0}) ==
        Approx(tiny).epsilon(1e-14));
  CHECK(btfkit::angle_between({1, 0, 0}, {-std::cos(tiny), std::sin(tiny), 0}) ==
        Approx(kPi - tiny).epsilon(1e-15));
}
