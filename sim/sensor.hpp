#pragma once
// The simulated sensor: radiance -> photo-electrons over the exposure -> shot and read noise ->
// analogue gain -> a linear value in [0, 1] of full scale. Quantisation to 8 or 16 bits (and the
// sRGB curve, for 8-bit cameras that apply it) happens when the frame is stored, as a camera's
// output would be.
#include <cstdint>

#include "core/image.hpp"

namespace btfkit::sim {

struct SensorConfig {
  double exposure_us = 20000;      // exposure time
  double gain = 1;                 // analogue gain (linear)
  double full_well_e = 20000;      // electrons at full scale with gain 1
  double read_noise_e = 4;         // RMS, electrons
  double e_per_radiance_s = 5e5;   // electrons per second per unit radiance (sensitivity)
  bool noise = true;               // shot and read noise on
  int bit_depth = 16;              // of stored frames: 8 or 16
  Transfer transfer = Transfer::Linear;  // of stored frames: Linear or SRGB

  void validate() const;  // throws btfkit::Error
  // Expected output value per unit radiance, before noise and clipping.
  double value_per_radiance() const {
    return exposure_us * 1e-6 * e_per_radiance_s * gain / full_well_e;
  }
};

// Noisy, clipped, linear frame values from a radiance image. Deterministic in `seed`.
Image expose(const Image& radiance, const SensorConfig& sensor, std::uint64_t seed);

}  // namespace btfkit::sim
