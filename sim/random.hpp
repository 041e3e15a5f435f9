#pragma once
// Counter-based randomness: every value is a pure function of (seed, counters), so a simulated
// frame is the same whatever the thread count or the order frames are made in.
#include <cmath>
#include <cstdint>

namespace btfkit::sim {

constexpr std::uint64_t mix64(std::uint64_t x) {  // splitmix64 finaliser
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}
constexpr std::uint64_t hash_combine(std::uint64_t a, std::uint64_t b) { return mix64(a ^ mix64(b)); }

// Uniform in (0, 1): never 0, so log() is safe.
inline double uniform01(std::uint64_t key) {
  return (double(mix64(key) >> 11) + 0.5) * (1.0 / 9007199254740992.0);
}
// Standard normal (Box-Muller on two hashed uniforms).
inline double standard_normal(std::uint64_t key) {
  double u1 = uniform01(key), u2 = uniform01(key ^ 0xD1B54A32D192ED03ull);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

// Smooth 2-D value noise in [0, 1] with unit feature size, and its fractal sum.
double value_noise(double x, double y, std::uint64_t seed);
double fbm(double x, double y, int octaves, std::uint64_t seed);

}  // namespace btfkit::sim
