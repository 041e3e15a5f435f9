#include "sim/sensor.hpp"

#include <algorithm>
#include <cmath>

#include "core/error.hpp"
#include "sim/random.hpp"

namespace btfkit::sim {

void SensorConfig::validate() const {
  if (!(exposure_us > 0 && gain > 0 && full_well_e > 0 && read_noise_e >= 0 && e_per_radiance_s > 0))
    throw Error("sensor: exposure, gain, full well and sensitivity must be positive");
  if (bit_depth != 8 && bit_depth != 16) throw Error("sensor: bit_depth must be 8 or 16");
  if (transfer == Transfer::Auto) throw Error("sensor: transfer must be linear or srgb");
  if (!(black_level >= 0 && black_level < 0.5))
    throw Error("sensor: black_level must be in [0, 0.5) of full scale");
  if (!(dark_current_e_per_s >= 0)) throw Error("sensor: dark_current_e_per_s must be >= 0");
  if (!(dark_current_spread >= 0 && dark_current_spread <= 3))
    throw Error("sensor: dark_current_spread must be in [0, 3] (log-normal sigma)");
  tone_curve.validate();
}

std::vector<float> dark_current_pattern(const SensorConfig& s, size_t values, std::uint64_t pattern_seed) {
  std::vector<float> f;
  if (s.dark_current_spread <= 0) return f;
  f.resize(values);
  const double sigma = s.dark_current_spread, shift = -0.5 * sigma * sigma;  // E[exp(sigma z - sigma^2/2)] = 1
  for (size_t k = 0; k < values; ++k)
    f[k] = float(std::exp(sigma * standard_normal(hash_combine(pattern_seed, k)) + shift));
  return f;
}

Image expose(const Image& radiance, const SensorConfig& s, std::uint64_t seed, std::span<const float> dark_factors) {
  Image out(radiance.width, radiance.height, radiance.channels);
  const double e_per_radiance = s.exposure_us * 1e-6 * s.e_per_radiance_s;
  const double dark_e = s.dark_current_e_per_s * s.exposure_us * 1e-6;
  const double value_per_e = s.gain / s.full_well_e;
  const double read_var = s.read_noise_e * s.read_noise_e;
  const size_t n = radiance.pixels.size();
  if (!dark_factors.empty() && dark_factors.size() != n)
    throw Error("sensor: the dark-current pattern does not match the image size");
  // Values are made in pairs: one Box-Muller draw gives two independent normals.
  for (size_t k = 0; k < n; k += 2) {
    const std::uint64_t key = hash_combine(seed, k);
    double normals[2] = {0, 0};
    if (s.noise) {
      const double r = std::sqrt(-2.0 * std::log(uniform01(key)));
      const double a = 6.283185307179586 * uniform01(key ^ 0xD1B54A32D192ED03ull);
      normals[0] = r * std::cos(a);
      normals[1] = r * std::sin(a);
    }
    for (size_t m = 0; m < 2 && k + m < n; ++m) {
      // Dark electrons join the signal before shot noise: they are Poisson too.
      const double dark = dark_factors.empty() ? dark_e : dark_e * dark_factors[k + m];
      double e = std::max(0.0, double(radiance.pixels[k + m]) * e_per_radiance) + dark;
      if (s.noise) {
        if (e < 30) {  // Poisson by inversion: the normal approximation is poor for few electrons
          const double u = uniform01(hash_combine(key, m + 1));
          double p = std::exp(-e), cdf = p;
          int count = 0;
          while (u > cdf && count < 200) p *= e / ++count, cdf += p;
          e = count + s.read_noise_e * normals[m];
        } else {
          // Shot and read noise are independent normals here: one draw of their summed variance.
          e += std::sqrt(e + read_var) * normals[m];
        }
      }
      // The black level comes before clipping, so noise below it survives (as in raw frames).
      out.pixels[k + m] = float(std::clamp(s.black_level + e * value_per_e, 0.0, 1.0));
      if (s.tone_curve.kind != ToneCurve::Kind::Declared) {  // what `transfer` will encode into the curve
        const float stored = float(s.tone_curve.encode(out.pixels[k + m]));
        out.pixels[k + m] = s.transfer == Transfer::SRGB ? srgb_to_linear(stored) : stored;
      }
    }
  }
  out.meta.exposure_s = s.exposure_us * 1e-6;
  out.meta.gain = s.gain;
  return out;
}

}  // namespace btfkit::sim
