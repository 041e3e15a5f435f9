#pragma once
// Simulated sphere captures for the light-calibration tests: one camera at the normal, chrome
// spheres on the board, LEDs off their nominal positions, noise and a black level.
#include <cmath>
#include <map>
#include <vector>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "calibration/light_calibration.hpp"
#include "core/session.hpp"
#include "sim/sim_config.hpp"

namespace btfkit::test {

// `supersampling`: 8 for the accuracy tests (below); fewer where only directions matter.
inline sim::SimConfig light_sim_config(int leds = 12, int supersampling = 8) {
  sim::SimConfig c;
  c.camera.width = 1280;
  c.camera.height = 960;
  // The highlight of a 2.5 mm LED 300 mm away is about a pixel across: 3 x 3 sub-samples alias its
  // centroid by ~0.1 px against the truth, 8 x 8 resolve it to ~0.03 px.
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

// The session's photos in LED order, and the rig's nominal LED positions.
struct LightPhotos {
  std::vector<calibration::LightPhoto> photos;
  std::map<int, Eigen::Vector3d> nominal;
};
inline LightPhotos light_photos(const Session& s) {
  LightPhotos out;
  for (const auto& f : s.frames) {
    if (f.light < 0) continue;
    out.photos.push_back({s.dir / f.file, f.file, f.light, {}});
    out.nominal[f.light] = f.light_pos_mm;
  }
  return out;
}

// A point of the truth's "extra" (LED positions, sphere centres).
inline Eigen::Vector3d truth_vec3(const nlohmann::json& j) { return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()}; }

inline double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) * 180 / M_PI;
}

}  // namespace btfkit::test
