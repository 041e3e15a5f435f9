#pragma once
// Direction sets on the hemisphere, as rings of constant theta: how camera arms and LED domes are
// built.
#include <vector>

#include <Eigen/Core>

namespace btfkit::sim {

struct RingSpec {
  double theta_deg = 0;
  int count = 1;
  double phi_offset_deg = 0;
};

// `count` directions spread evenly over the cap theta <= theta_max_deg: a pole point and rings
// spaced equally in theta, each holding a share proportional to its circumference, alternate
// rings offset by half a step in phi.
std::vector<RingSpec> auto_rings(int count, double theta_max_deg);
// Unit directions of the rings, ring by ring, phi increasing.
std::vector<Eigen::Vector3d> ring_directions(const std::vector<RingSpec>& rings);

}  // namespace btfkit::sim
