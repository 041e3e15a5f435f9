#pragma once
// Simulated sphere captures for the light-calibration tests: one camera at the normal, chrome
// spheres on the board, LEDs off their nominal positions, noise and a black level.
#include <cmath>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "sim/sim_config.hpp"

namespace btfkit::test {

// `supersampling`: 8 for the accuracy tests (below); fewer where only directions matter.
inline sim::SimConfig light_sim_config(int leds = 12, int supersampling = 8) {
  sim::SimConfig c;
  c.camera.width = 1280;
  c.camera.height = 960;
  // The highlight of a 2.5 mm LED 300 mm away is about a pixel across: 3 x 3 jittered sub-samples
  // leave ~0.1 px of sampling noise in its centroid, 8 x 8 a few hundredths.
  c.camera.supersampling = supersampling;
  c.views = {1, 0, {}};
  c.dome.layout = {leds, 70, {}};
  c.dome.position_jitter_mm = 3;
  c.sensor.exposure_us = 30000;
  c.sensor.black_level = 0.01;
  c.spheres = sim::SimSpheresConfig{};
  c.truth_texels_per_mm = 1;
  c.truth_supersampling = 1;
  return c;
}

// A point of the truth's "extra" (LED positions, sphere centres).
inline Eigen::Vector3d truth_vec3(const nlohmann::json& j) { return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()}; }

inline double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) * 180 / M_PI;
}

}  // namespace btfkit::test
