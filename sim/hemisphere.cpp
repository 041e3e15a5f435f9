#include "sim/hemisphere.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/direction.hpp"
#include "core/error.hpp"

namespace btfkit::sim {

std::vector<RingSpec> auto_rings(int count, double theta_max_deg) {
  if (count < 1) throw Error("directions: count must be at least 1");
  if (!(theta_max_deg > 0 && theta_max_deg < 90) && count > 1)
    throw Error("directions: theta_max_deg must be in (0, 90)");
  if (count == 1) return {{0, 1, 0}};
  // Smallest number of rings whose natural capacity (circumference / spacing) holds the points.
  int rings = 1;
  for (;; ++rings) {
    const double step = deg_to_rad(theta_max_deg) / rings;
    double capacity = 1;
    for (int k = 1; k <= rings; ++k) capacity += 2 * kPi * std::sin(k * step) / step;
    if (capacity >= count || rings >= count - 1) break;
  }
  const double step_deg = theta_max_deg / rings;
  std::vector<double> weight(static_cast<size_t>(rings));
  for (int k = 1; k <= rings; ++k) weight[size_t(k - 1)] = std::sin(deg_to_rad(k * step_deg));
  const double total_w = std::accumulate(weight.begin(), weight.end(), 0.0);
  // Largest-remainder apportionment of count - 1 points, at least one per ring.
  const int share = count - 1;
  std::vector<int> n(static_cast<size_t>(rings), 1);
  int left = share - rings;
  std::vector<std::pair<double, int>> remainders;
  for (int k = 0; k < rings; ++k) {
    const double ideal = (share - rings) * weight[size_t(k)] / total_w;
    n[size_t(k)] += int(std::floor(ideal));
    left -= int(std::floor(ideal));
    remainders.push_back({ideal - std::floor(ideal), k});
  }
  std::sort(remainders.rbegin(), remainders.rend());
  for (int i = 0; i < left; ++i) ++n[size_t(remainders[size_t(i)].second)];
  std::vector<RingSpec> out{{0, 1, 0}};
  for (int k = 1; k <= rings; ++k) {
    const int c = n[size_t(k - 1)];
    out.push_back({k * step_deg, c, (k % 2 == 0) ? 180.0 / c : 0.0});
  }
  return out;
}

std::vector<Eigen::Vector3d> ring_directions(const std::vector<RingSpec>& rings) {
  std::vector<Eigen::Vector3d> dirs;
  for (const auto& r : rings) {
    if (r.count < 1 || !(r.theta_deg >= 0 && r.theta_deg < 90))
      throw Error("directions: a ring needs count >= 1 and theta in [0, 90)");
    const int count = r.theta_deg == 0 ? 1 : r.count;
    for (int i = 0; i < count; ++i)
      dirs.push_back(direction_from_spherical(
          {deg_to_rad(r.theta_deg), deg_to_rad(r.phi_offset_deg + 360.0 * i / count)}));
  }
  return dirs;
}

}  // namespace btfkit::sim
