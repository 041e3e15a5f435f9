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
