#pragma once
// Settings for small, quick simulated sessions in tests.
#include <filesystem>
#include <string>

#include "sim/sim_config.hpp"
#include "support/temp_dir.hpp"

namespace btfkit::test {

// A quick configuration: 320x240 unless changed, few views and lights.
inline sim::SimConfig small_sim_config() {
  sim::SimConfig c;
  c.camera.width = 320;
  c.camera.height = 240;
  c.camera.supersampling = 3;
  c.views = {3, 60, {}};
  c.dome.layout = {2, 60, {}};
  c.truth_texels_per_mm = 2;
  c.truth_supersampling = 2;
  c.material.spacing_mm = 0.1;
  c.shadow_spacing_mm = 0.2;
  return c;
}

}  // namespace btfkit::test
