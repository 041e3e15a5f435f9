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
}

Image expose(const Image& radiance, const SensorConfig& s, std::uint64_t seed) {
  Image out(radiance.width, radiance.height, radiance.channels);
  const double e_per_radiance = s.exposure_us * 1e-6 * s.e_per_radiance_s;
  const double value_per_e = s.gain / s.full_well_e;
  for (size_t k = 0; k < radiance.pixels.size(); ++k) {
    double e = std::max(0.0, double(radiance.pixels[k]) * e_per_radiance);
    if (s.noise) {
      const std::uint64_t key = hash_combine(seed, k);
      if (e < 30) {  // Poisson by inversion; the normal approximation is poor for few electrons
        const double u = uniform01(key ^ 0x5851F42D4C957F2Dull);
        double p = std::exp(-e), cdf = p;
        int n = 0;
        while (u > cdf && n < 200) p *= e / ++n, cdf += p;
        e = n;
      } else {
        e += std::sqrt(e) * standard_normal(key);
      }
      e += s.read_noise_e * standard_normal(key ^ 0xA24BAED4963EE407ull);
    }
    out.pixels[k] = float(std::clamp(e * value_per_e, 0.0, 1.0));
  }
  out.meta.exposure_s = s.exposure_us * 1e-6;
  out.meta.gain = s.gain;
  return out;
}

}  // namespace btfkit::sim
