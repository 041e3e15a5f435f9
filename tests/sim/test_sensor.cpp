// The sensor model against its closed form: mean, shot plus read noise variance, clipping.
#include <algorithm>
#include <cmath>
#include <functional>
#include <string>
#include <vector>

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

// --- black level, dark current and its fixed pattern (DSNU) -------------------------------------

TEST_CASE("dark frames: black level plus Poisson dark current, mean and variance as the closed form, scaling with exposure", "[sim][sensor][dark]") {
  SensorConfig s;
  s.black_level = 0.01;
  s.dark_current_e_per_s = 1000;
  s.read_noise_e = 4;
  const Image dark(200, 200, 3, 0.0f);
  const double n = double(dark.pixels.size()), value_per_e = s.gain / s.full_well_e;
  for (double exposure_us : {5000.0, 20000.0, 80000.0}) {  // 5, 20, 80 dark electrons: both noise branches
    s.exposure_us = exposure_us;
    const double d = s.dark_current_e_per_s * exposure_us * 1e-6;
    const double expected_var = (d + s.read_noise_e * s.read_noise_e) * value_per_e * value_per_e;
    double mean, var;
    moments(expose(dark, s, 3), mean, var);
    INFO("exposure " << exposure_us << " us: " << d << " dark electrons");
    CHECK(s.dark_value() == Approx(s.black_level + d * value_per_e));
    CHECK(std::abs(mean - s.dark_value()) < 4 * std::sqrt(expected_var / n));
    CHECK(var == Approx(expected_var).epsilon(0.03));
  }
}

TEST_CASE("dark frames: noise below the black level is kept, not clipped", "[sim][sensor][dark]") {
  SensorConfig s;
  s.black_level = 0.002;  // 40 electrons: read noise of 4 electrons never reaches 0
  const Image dark(100, 100, 3, 0.0f);
  const Image out = expose(dark, s, 9);
  double mean, var;
  moments(out, mean, var);
  const float lowest = *std::min_element(out.pixels.begin(), out.pixels.end());
  CHECK(lowest < s.black_level - 3 * s.read_noise_e / s.full_well_e);
  CHECK(lowest > 0);
  // Unclipped: the mean is the black level, the variance the read noise alone.
  const double read_var = std::pow(s.read_noise_e / s.full_well_e, 2);
  CHECK(std::abs(mean - s.black_level) < 4 * std::sqrt(read_var / double(out.pixels.size())));
  CHECK(var == Approx(read_var).epsilon(0.03));
}

TEST_CASE("dark current pattern: log-normal factors of the configured sigma and mean 1, fixed by its seed", "[sim][sensor][dark]") {
  SensorConfig s;
  s.noise = false;
  s.dark_current_e_per_s = 2000;
  s.dark_current_spread = 0.5;
  const Image dark(160, 120, 3, 0.0f);
  const std::vector<float> f = dark_current_pattern(s, dark.pixels.size(), 77);
  REQUIRE(f.size() == dark.pixels.size());
  CHECK(f == dark_current_pattern(s, dark.pixels.size(), 77));
  CHECK(f != dark_current_pattern(s, dark.pixels.size(), 78));
  // Without noise each value is exactly the pattern's dark current.
  const Image out = expose(dark, s, 1, f);
  double log_mean = 0, log_var = 0, mean = 0;
  for (size_t k = 0; k < f.size(); ++k) {
    REQUIRE(out.pixels[k] == Approx(s.dark_value(f[k])).epsilon(1e-6));
    const double v = std::log(f[k]);
    log_mean += v, mean += f[k];
  }
  const double m = double(f.size());
  log_mean /= m, mean /= m;
  for (float x : f) log_var += std::pow(std::log(x) - log_mean, 2) / (m - 1);
  // 57600 draws: the log's sd is within 1% of sigma, the mean factor within 1% of 1.
  CHECK(std::sqrt(log_var) == Approx(s.dark_current_spread).epsilon(0.01));
  CHECK(log_mean == Approx(-0.5 * s.dark_current_spread * s.dark_current_spread).margin(0.01));
  CHECK(mean == Approx(1).epsilon(0.01));
  s.dark_current_spread = 0;
  CHECK(dark_current_pattern(s, 10, 77).empty());
  CHECK_THROWS(expose(dark, s, 1, std::vector<float>(5, 1.0f)));
}

TEST_CASE("a tone curve the files do not declare: stored values follow the camera's curve", "[sim][sensor][tone]") {
  // A ramp of radiance without noise: what the sensor makes linear, and the same with a curve.
  Image ramp(256, 1, 1);
  SensorConfig linear;
  linear.noise = false;
  for (int x = 0; x < ramp.width; ++x) ramp.pixels[size_t(x)] = float(x / 255.0 / linear.value_per_radiance());
  const Image truth = expose(ramp, linear, 1);
  auto srgb = [](double v) { return v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1 / 2.4) - 0.055; };
  const double pi = 3.141592653589793;
  struct Case {
    std::string name;
    Transfer declared;
    std::function<double(double)> stored;  // what the file's integer values encode, from linear
  };
  const std::vector<Case> cases = {
      {"gamma:1.8", Transfer::SRGB, [](double v) { return std::pow(v, 1 / 1.8); }},
      {"gamma:2.6", Transfer::Linear, [](double v) { return std::pow(v, 1 / 2.6); }},
      {"linear", Transfer::SRGB, [](double v) { return v; }},
      {"srgb", Transfer::Linear, srgb},
      {"s-curve:0.4", Transfer::SRGB, [&](double v) { return srgb(v) - 0.4 * std::sin(2 * pi * srgb(v)) / (2 * pi); }},
  };
  for (const Case& c : cases) {
    INFO(c.name);
    SensorConfig s = linear;
    s.transfer = c.declared;
    s.tone_curve = ToneCurve::parse(c.name);
    const Image out = expose(ramp, s, 1);
    double worst = 0, previous = -1;
    for (size_t k = 0; k < out.pixels.size(); ++k) {
      // The writer encodes the values with the declared transfer: that must give the camera's curve.
      const double written = c.declared == Transfer::SRGB ? linear_to_srgb(out.pixels[k]) : out.pixels[k];
      worst = std::max(worst, std::abs(written - c.stored(truth.pixels[k])));
      CHECK(written > previous);  // monotone
      previous = written;
    }
    CHECK(worst < 2e-6);
  }
  CHECK(ToneCurve::parse("s-curve").contrast == 0.5);
  CHECK(ToneCurve::parse("gamma:2.6").name() == "gamma:2.6");
  CHECK_THROWS_WITH(ToneCurve::parse("gamma:x"), Catch::Contains("'x' is not a number"));
  CHECK_THROWS_WITH(ToneCurve::parse("s-curve:1.5"), Catch::Contains("contrast must be in [0, 0.9]"));
  CHECK_THROWS_WITH(ToneCurve::parse("film"), Catch::Contains("unknown tone curve 'film'"));
  SensorConfig bad;
  bad.tone_curve.kind = ToneCurve::Kind::Gamma;
  bad.tone_curve.gamma = 9;
  CHECK_THROWS_WITH(bad.validate(), Catch::Contains("gamma must be in [0.2, 5]"));
}
