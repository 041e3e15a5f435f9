// The sensor model against its closed form: mean, shot plus read noise variance, clipping.
#include <cmath>

#include <catch2/catch.hpp>

#include "sim/sensor.hpp"

using namespace btfkit;
using namespace btfkit::sim;

namespace {
void moments(const Image& img, double& mean, double& var) {
  mean = 0, var = 0;
  for (float v : img.pixels) mean += v;
  mean /= double(img.pixels.size());
  for (float v : img.pixels) var += (v - mean) * (v - mean);
  var /= double(img.pixels.size() - 1);
}
}  // namespace

TEST_CASE("exposure: mean and noise variance match the closed form", "[sim][sensor]") {
  SensorConfig s;
  s.gain = 2;
  s.read_noise_e = 6;
  const double radiance = 0.3;
  const Image in(200, 200, 3, float(radiance));
  const double electrons = radiance * s.exposure_us * 1e-6 * s.e_per_radiance_s;
  const double value_per_e = s.gain / s.full_well_e;
  double mean, var;
  moments(expose(in, s, 42), mean, var);
  const double expected_var = (electrons + s.read_noise_e * s.read_noise_e) * value_per_e * value_per_e;
  const double n = double(in.pixels.size());
  CHECK(std::abs(mean - electrons * value_per_e) < 4 * std::sqrt(expected_var / n));
  CHECK(var == Approx(expected_var).epsilon(0.03));
  CHECK(s.value_per_radiance() == Approx(electrons * value_per_e / radiance));

  SECTION("few electrons: Poisson, variance equals the mean") {
    SensorConfig dim = s;
    dim.read_noise_e = 0;
    dim.exposure_us = 20;  // ~3 electrons
    const double e = radiance * dim.exposure_us * 1e-6 * dim.e_per_radiance_s;
    moments(expose(in, dim, 7), mean, var);
    CHECK(mean / value_per_e == Approx(e).epsilon(0.02));
    CHECK(var / (value_per_e * value_per_e) == Approx(e).epsilon(0.04));
  }
}

TEST_CASE("exposure: noise off is exact, bright light clips at full scale", "[sim][sensor]") {
  SensorConfig s;
  s.noise = false;
  Image in(4, 4, 1);
  in.pixels = {0.0f, 0.1f, 0.5f, 1.0f, 1.9f, 2.0f, 10.0f, 0.25f, 0, 0, 0, 0, 0, 0, 0, 0};
  const Image out = expose(in, s, 1);
  for (size_t k = 0; k < in.pixels.size(); ++k)
    CHECK(out.pixels[k] == Approx(std::min(1.0, in.pixels[k] * s.value_per_radiance())).margin(1e-7));
  REQUIRE(out.meta.exposure_s);
  CHECK(*out.meta.exposure_s == Approx(s.exposure_us * 1e-6));
  CHECK(*out.meta.gain == s.gain);
}

TEST_CASE("exposure: the same seed gives the same frame, another seed another", "[sim][sensor]") {
  const Image in(64, 64, 3, 0.4f);
  SensorConfig s;
  CHECK(expose(in, s, 5).pixels == expose(in, s, 5).pixels);
  CHECK(expose(in, s, 5).pixels != expose(in, s, 6).pixels);
}
