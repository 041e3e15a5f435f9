#pragma once
// Settings for small, quick simulated sessions in tests.
#include <filesystem>
#include <string>

#include "sim/sim_config.hpp"
#include "support/temp_dir.hpp"

namespace btfkit::test {

// A quick configuration: 320x240 unless changed, few views and lights.
sim::SimConfig small_sim_config();

}  // namespace btfkit::test
