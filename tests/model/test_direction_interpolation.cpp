#include <cmath>
#include <utility>

#include <catch2/catch.hpp>

#include "core/direction.hpp"
#include "model/direction_interpolation.hpp"
#include "sim/hemisphere.hpp"

using namespace btfkit;
using namespace btfkit::model;

TEST_CASE("barycentric weights: non-negative, sum to one, sampled directions reproduced exactly", "[model][interpolation]") {
  const auto dirs = sim::ring_directions(sim::auto_rings(24, 75));
  const DirectionInterpolator interp(dirs);
  CHECK(interp.triangles().size() >= 30);
  for (size_t i = 0; i < dirs.size(); ++i) {
    const auto w = interp.weights(dirs[i]);
    CHECK_FALSE(w.clamped);
    double on_self = 0;
    for (int k = 0; k < 3; ++k)
      if (w.index[size_t(k)] == int(i)) on_self += w.weight[size_t(k)];
    CHECK(on_self == Approx(1).margin(1e-9));
  }
  // Up to 70 degrees: between two LEDs of the 75-degree ring the great circle bulges polewards,
  // so directions on that ring between LEDs are (rightly) outside the sampled cone.
  for (double theta = 0; theta <= 70; theta += 5)
    for (double phi = 0; phi < 360; phi += 13) {
      const Eigen::Vector3d v = direction_from_spherical({deg_to_rad(theta), deg_to_rad(phi)});
      const auto w = interp.weights(v);
      INFO("theta " << theta << " phi " << phi);
      CHECK_FALSE(w.clamped);
      double sum = 0;
      Eigen::Vector3d blend = Eigen::Vector3d::Zero();
      for (int k = 0; k < 3; ++k) {
        CHECK(w.weight[size_t(k)] >= 0);
        sum += w.weight[size_t(k)];
        blend += w.weight[size_t(k)] * dirs[size_t(w.index[size_t(k)])];
      }
      CHECK(sum == Approx(1).margin(1e-12));
      // Homogeneous coordinates: the blend points exactly along the new direction.
      CHECK(angle_between(blend, v) < 1e-9);
    }
}

TEST_CASE("outside the sampled cone the weights are clamped to the boundary", "[model][interpolation]") {
  const auto dirs = sim::ring_directions(sim::auto_rings(12, 60));
  const DirectionInterpolator interp(dirs);
  const auto w = interp.weights(direction_from_spherical({deg_to_rad(80), deg_to_rad(10)}));
  CHECK(w.clamped);
  CHECK(w.weight[0] + w.weight[1] == Approx(1));
  CHECK(w.weight[2] == 0);
  for (int k = 0; k < 2; ++k)
    CHECK(rad_to_deg(spherical_from_direction(dirs[size_t(w.index[size_t(k)])]).theta) == Approx(60));
  CHECK_THROWS_WITH(DirectionInterpolator({Eigen::Vector3d(0, 0, -1)}), Catch::Matchers::Contains("sampled direction"));
  // One sampled direction: everything maps to it.
  const DirectionInterpolator one({Eigen::Vector3d::UnitZ()});
  CHECK(one.weights(Eigen::Vector3d(0.1, 0, 1)).index[0] == 0);
}

namespace {
// Rings of LEDs at equal theta (cocircular in the projection), each ring's azimuths given.
std::vector<Eigen::Vector3d> rings(const std::vector<std::pair<double, int>>& spec, bool aligned) {
  std::vector<Eigen::Vector3d> dirs{Eigen::Vector3d::UnitZ()};
  for (const auto& [theta, n] : spec)
    for (int k = 0; k < n; ++k) {
      const double phi = 360.0 * k / n + (aligned ? 0.0 : 7.0 * theta / 90.0);
      dirs.push_back(direction_from_spherical({deg_to_rad(theta), deg_to_rad(phi)}));
    }
  return dirs;
}
}  // namespace

TEST_CASE("rings of equal theta, aligned azimuths and LEDs on the horizon: finite weights that reproduce the direction", "[model][interpolation]") {
  struct Rig {
    const char* name;
    std::vector<Eigen::Vector3d> dirs;
    double theta_max;  // queries up to here are inside the sampled cone
  };
  const std::vector<Rig> rigs = {
      {"rings at 30, 60 and 90 degrees (the horizon)", rings({{30, 8}, {60, 8}, {90, 12}}, false), 89.5},
      {"four rings of 8 at the same azimuths", rings({{20, 8}, {40, 8}, {60, 8}, {80, 8}}, true), 75},
      {"a ring 0.1 degrees above the horizon", rings({{45, 6}, {89.9, 16}}, false), 89},
      {"the horizon ring alone, with the zenith", rings({{90, 10}}, true), 89.5},
  };
  for (const Rig& rig : rigs) {
    INFO(rig.name);
    const DirectionInterpolator interp(rig.dirs);
    for (const auto& t : interp.triangles()) {  // no triangle is flat through the origin
      Eigen::Matrix3d M;
      M << rig.dirs[size_t(t[0])], rig.dirs[size_t(t[1])], rig.dirs[size_t(t[2])];
      CHECK(std::abs(M.determinant()) > 1e-9);
    }
    for (double theta = 0; theta <= rig.theta_max; theta += rig.theta_max / 40)
      for (double phi = 0; phi < 360; phi += 7.3) {
        const Eigen::Vector3d v = direction_from_spherical({deg_to_rad(theta), deg_to_rad(phi)});
        const auto w = interp.weights(v);
        INFO("theta " << theta << " phi " << phi);
        REQUIRE_FALSE(w.clamped);
        double sum = 0;
        Eigen::Vector3d blend = Eigen::Vector3d::Zero();
        for (int k = 0; k < 3; ++k) {
          REQUIRE(std::isfinite(w.weight[size_t(k)]));
          CHECK(w.weight[size_t(k)] >= 0);
          sum += w.weight[size_t(k)];
          blend += w.weight[size_t(k)] * rig.dirs[size_t(w.index[size_t(k)])];
        }
        CHECK(sum == Approx(1).margin(1e-12));
        CHECK(angle_between(blend, v) < 1e-9);
      }
  }
}

TEST_CASE("LEDs only on the horizon: every triangle is flat through the origin, so directions above are clamped, with finite weights", "[model][interpolation]") {
  std::vector<Eigen::Vector3d> dirs;
  for (int k = 0; k < 12; ++k) dirs.push_back(direction_from_spherical({deg_to_rad(90), deg_to_rad(30.0 * k)}));
  const DirectionInterpolator interp(dirs);
  CHECK(interp.triangles().empty());
  for (double theta : {10.0, 45.0, 80.0, 89.0}) {
    const auto w = interp.weights(direction_from_spherical({deg_to_rad(theta), deg_to_rad(20)}));
    INFO("theta " << theta);
    CHECK(w.clamped);
    for (double x : w.weight) CHECK(std::isfinite(x));
    CHECK(w.weight[0] + w.weight[1] == Approx(1));
  }
  // On the horizon itself, between two LEDs: the boundary edge between them.
  const auto w = interp.weights(direction_from_spherical({deg_to_rad(90), deg_to_rad(45)}));
  CHECK(w.clamped);
  CHECK(w.weight[0] == Approx(0.5));
}
