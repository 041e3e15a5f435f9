#pragma once
// The simulated sensor: radiance -> photo-electrons over the exposure, plus dark current ->
// shot and read noise -> analogue gain -> plus the black level -> a linear value in [0, 1] of
// full scale. Quantisation to 8 or 16 bits (and the sRGB curve, for 8-bit cameras that apply it)
// happens when the frame is stored, as a camera's output would be.
#include <cstdint>
#include <span>
#include <vector>

#include "core/image.hpp"
#include "sim/tone_curve.hpp"

namespace btfkit::sim {

struct SensorConfig {
  double exposure_us = 20000;      // exposure time
  double gain = 1;                 // analogue gain (linear)
  double full_well_e = 20000;      // electrons at full scale with gain 1
  double read_noise_e = 4;         // RMS, electrons
  double e_per_radiance_s = 5e5;   // electrons per second per unit radiance (sensitivity)
  bool noise = true;               // shot and read noise on
  int bit_depth = 16;              // of stored frames: 8 or 16
  Transfer transfer = Transfer::Linear;  // of stored frames: Linear or SRGB, as their files declare
  // The curve the camera really applies (sim/tone_curve.hpp): Declared = exactly `transfer`;
  // anything else is stored under `transfer`'s declaration, unannounced, as camera JPEGs are.
  ToneCurve tone_curve;
  // Radiometric non-idealities of a raw sensor (all off by default):
  double black_level = 0;          // offset added to every value before clipping, full scale [0, 0.5)
  double dark_current_e_per_s = 0; // mean dark electrons per second per value (Poisson, like signal)
  // Per-value fixed pattern of the dark current (DSNU): each value's dark current is the mean
  // times a log-normal factor of this sigma with mean 1, fixed per camera (dark_current_pattern).
  double dark_current_spread = 0;

  void validate() const;  // throws btfkit::Error
  // Expected output value per unit radiance, before noise and clipping.
  double value_per_radiance() const {
    return exposure_us * 1e-6 * e_per_radiance_s * gain / full_well_e;
  }
  // Expected value of a dark pixel whose dark-current factor is `factor` (before noise, clipping).
  double dark_value(double factor = 1) const {
    return black_level + dark_current_e_per_s * factor * exposure_us * 1e-6 * gain / full_well_e;
  }
};

// The fixed pattern of one camera: `values` dark-current factors (log-normal, sigma
// dark_current_spread, mean 1), a pure function of `pattern_seed`. Empty when the spread is 0.
std::vector<float> dark_current_pattern(const SensorConfig& sensor, size_t values, std::uint64_t pattern_seed);

// Noisy, clipped frame values from a radiance image: linear, unless `tone_curve` is not Declared
// (then the values that `transfer` encodes into the camera's curve). Deterministic in `seed`.
// `dark_factors`: one factor per value (dark_current_pattern of the camera); empty = uniform.
Image expose(const Image& radiance, const SensorConfig& sensor, std::uint64_t seed,
             std::span<const float> dark_factors = {});

}  // namespace btfkit::sim
