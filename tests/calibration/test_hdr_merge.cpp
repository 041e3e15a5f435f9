// HDR merge against a bracket with known truth: a linear scene over 4 decades seen by a simulated
// sensor with Poisson shot noise, Gaussian read noise, a black level, clipping at full well and
// 16-bit quantisation. Linearity per decade, noise against an independently written maximum-likelihood
// merge with the true parameters, the penalty of equal weights, the noise estimate, and bad input.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "calibration/hdr_merge.hpp"
#include "core/error.hpp"

using btfkit::Image;
using namespace btfkit::calibration;
using Catch::Matchers::Contains;

namespace {

// The simulated sensor, in the merge's value units (1 = 16-bit full scale).
struct Sensor {
  double electrons_per_value = 21000;  // so gain (variance slope) = 1 / 21000
  double read_noise_e = 3;
  double full_well_e = 20000;  // clips at black + 20000/21000 = 0.982, above the 0.98 threshold
  double black = 0.03;
  double gain() const { return 1 / electrons_per_value; }
  double read_noise() const { return read_noise_e / electrons_per_value; }
};

struct Bracket {
  std::vector<Image> images;
  std::vector<double> exposures_us{250, 1000, 4000};
  std::vector<double> truth;  // radiance, value per microsecond, per pixel
  Sensor sensor;
};

constexpr double kRadianceMax = 3.6e-3;  // 250 us reaches 0.9 + black: every decade measured
constexpr double kRadianceMin = kRadianceMax * 1e-4;

Bracket make_bracket(int width, int height, unsigned seed) {
  Bracket b;
  std::mt19937 rng(seed);
  const size_t n = size_t(width) * size_t(height);
  b.truth.resize(n);
  std::uniform_real_distribution<double> u(0, 1);
  for (size_t k = 0; k < n; ++k) b.truth[k] = kRadianceMin * std::pow(10.0, 4 * u(rng));  // log-uniform
  const Sensor& s = b.sensor;
  std::normal_distribution<double> read(0, s.read_noise_e);
  for (double t : b.exposures_us) {
    Image im(width, height, 1);
    for (size_t k = 0; k < n; ++k) {
      const double mean_e = b.truth[k] * t * s.electrons_per_value;
      double e = double(std::poisson_distribution<long>(mean_e)(rng));
      e = std::min(e, s.full_well_e);
      double v = s.black + (e + read(rng)) / s.electrons_per_value;
      v = std::clamp(std::round(v * 65535) / 65535, 0.0, 1.0);
      im.pixels[k] = float(v);
    }
    b.images.push_back(std::move(im));
  }
  return b;
}

// The reference: maximum-likelihood merge with the true parameters, written apart from the library.
// Samples below the saturation threshold only; weights t^2/(g t X + s^2) iterated on X.
std::vector<double> reference_merge(const Bracket& b, double threshold) {
  const Sensor& s = b.sensor;
  const double g = s.gain(), s2 = s.read_noise() * s.read_noise();
  std::vector<double> out(b.truth.size());
  for (size_t k = 0; k < out.size(); ++k) {
    double X = 0;
    for (size_t i = 0; i < b.images.size(); ++i)  // exposures ascend: the last unsaturated is the longest
      if (b.images[i].pixels[k] < threshold) X = (b.images[i].pixels[k] - s.black) / b.exposures_us[i];
    for (int it = 0; it < 5; ++it) {
      double num = 0, den = 0;
      for (size_t i = 0; i < b.images.size(); ++i) {
        const double v = b.images[i].pixels[k];
        if (v >= threshold) continue;
        const double t = b.exposures_us[i];
        const double w = t * t / (g * t * std::max(X, 0.0) + s2);
        num += w * (v - s.black) / t;
        den += w;
      }
      X = num / den;
    }
    out[k] = X;
  }
  return out;
}

struct DecadeStats {
  double mean_ratio[4] = {0, 0, 0, 0};
  double rms_rel[4] = {0, 0, 0, 0};
};

template <typename Get>
DecadeStats decade_stats(const Bracket& b, Get merged) {
  DecadeStats st;
  long count[4] = {0, 0, 0, 0};
  for (size_t k = 0; k < b.truth.size(); ++k) {
    const int d = std::clamp(int(std::floor(std::log10(b.truth[k] / kRadianceMin))), 0, 3);
    const double r = merged(k) / b.truth[k];
    st.mean_ratio[d] += r;
    st.rms_rel[d] += (r - 1) * (r - 1);
    ++count[d];
  }
  for (int d = 0; d < 4; ++d) {
    st.mean_ratio[d] /= double(count[d]);
    st.rms_rel[d] = std::sqrt(st.rms_rel[d] / double(count[d]));
  }
  return st;
}

}  // namespace

TEST_CASE("hdr merge is linear and noise-optimal over 4 decades", "[hdr][calibration]") {
  const Bracket b = make_bracket(512, 256, 7);
  HdrOptions o;
  o.black_level = b.sensor.black;
  const HdrResult r = merge_bracket(b.images, b.exposures_us, o);
  REQUIRE(r.radiance.width == 512);
  REQUIRE(r.samples_used.channels == 1);
  CHECK(r.all_saturated == 0);
  CHECK(r.no_valid_sample == 0);
  CHECK(r.noise.estimated);

  const std::vector<double> ref = reference_merge(b, r.saturation_threshold);
  const DecadeStats ml = decade_stats(b, [&](size_t k) { return double(r.radiance.pixels[k]); });
  const DecadeStats truth_ml = decade_stats(b, [&](size_t k) { return ref[k]; });

  o.weighting = HdrWeighting::Equal;
  const HdrResult eq = merge_bracket(b.images, b.exposures_us, o);
  const DecadeStats equal = decade_stats(b, [&](size_t k) { return double(eq.radiance.pixels[k]); });

  double worst_equal_penalty = 0;
  for (int d = 0; d < 4; ++d) {
    const double noise_ratio = ml.rms_rel[d] / truth_ml.rms_rel[d];
    const double equal_ratio = equal.rms_rel[d] / truth_ml.rms_rel[d];
    std::printf("hdr decade %d: mean merged/true %.5f, rms rel %.5f (ML with true parameters %.5f: ratio %.4f); "
                "equal weights mean %.5f, rms rel %.5f (ratio %.3f)\n",
                d, ml.mean_ratio[d], ml.rms_rel[d], truth_ml.rms_rel[d], noise_ratio, equal.mean_ratio[d],
                equal.rms_rel[d], equal_ratio);
    CHECK(std::abs(ml.mean_ratio[d] - 1) < 0.005);
    CHECK(noise_ratio < 1.05);
    worst_equal_penalty = std::max(worst_equal_penalty, equal_ratio);
  }
  std::printf("hdr noise: gain %.4g (true %.4g), read noise %.4g (true %.4g)\n", r.noise.gain, b.sensor.gain(),
              r.noise.read_noise, b.sensor.read_noise());
  // Equal weights fail the 5 % noise criterion, and clearly so.
  CHECK(worst_equal_penalty > 1.3);
}

TEST_CASE("hdr noise estimate from the bracket matches the true gain and read noise", "[hdr][calibration]") {
  const Bracket b = make_bracket(512, 256, 11);
  HdrOptions o;
  o.black_level = b.sensor.black;
  const SensorNoise n = estimate_sensor_noise(b.images, b.exposures_us, o);
  CHECK(n.estimated);
  CHECK(n.samples > 100000);
  CHECK(n.gain == Approx(b.sensor.gain()).epsilon(0.10));
  CHECK(n.read_noise == Approx(b.sensor.read_noise()).epsilon(0.10));

  // One parameter given: the other is fitted alone, and still close.
  o.gain = b.sensor.gain();
  const SensorNoise only_read = estimate_sensor_noise(b.images, b.exposures_us, o);
  CHECK(only_read.gain == b.sensor.gain());
  CHECK(only_read.read_noise == Approx(b.sensor.read_noise()).epsilon(0.10));

  // Both given: used as they are, reported as given.
  o.read_noise = 2e-4;
  const HdrResult r = merge_bracket(b.images, b.exposures_us, o);
  CHECK_FALSE(r.noise.estimated);
  CHECK(r.noise.read_noise == 2e-4);
}

TEST_CASE("hdr merge rejects bad brackets with clear messages", "[hdr][calibration]") {
  const Bracket b = make_bracket(64, 32, 3);
  HdrOptions o;
  o.black_level = b.sensor.black;
  CHECK_THROWS_WITH(merge_bracket({}, {}, o), Contains("no images"));
  CHECK_THROWS_WITH(merge_bracket(b.images, {250, 1000}, o), Contains("2 exposures for 3 images"));
  CHECK_THROWS_WITH(merge_bracket(b.images, {250, 0, 4000}, o), Contains("exposures must be positive"));
  CHECK_THROWS_WITH(merge_bracket(b.images, {250, -1, 4000}, o), Contains("exposure 1 is -1 us"));
  std::vector<Image> mixed = b.images;
  mixed[2] = Image(64, 31, 1, 0.5f);
  CHECK_THROWS_WITH(merge_bracket(mixed, b.exposures_us, o), Contains("image 2 is 64x31x1, image 0 is 64x32x1"));
  mixed[2] = Image(64, 32, 3, 0.5f);
  CHECK_THROWS_WITH(merge_bracket(mixed, b.exposures_us, o), Contains("same size and channels"));
  HdrOptions with_dark = o;
  with_dark.dark = Image(32, 32, 1, 0.03f);
  CHECK_THROWS_WITH(merge_bracket(b.images, b.exposures_us, with_dark), Contains("the dark frame is 32x32x1"));
  HdrOptions bad = o;
  bad.white_level = 0.01;
  CHECK_THROWS_WITH(merge_bracket(b.images, b.exposures_us, bad), Contains("white level"));
  // One image: nothing to estimate the noise from, unless it is given.
  CHECK_THROWS_WITH(merge_bracket({b.images[0]}, {250}, o), Contains("--gain"));
  o.gain = 1e-4;
  o.read_noise = 1e-4;
  CHECK_NOTHROW(merge_bracket({b.images[0]}, {250}, o));
}

TEST_CASE("hdr merge reports saturated pixels and masks all-saturated ones without NaN", "[hdr][calibration]") {
  Bracket b = make_bracket(128, 64, 5);
  // The top-left 10x10 block clips in every exposure (a light source), at full well.
  const float clipped = float(b.sensor.black + b.sensor.full_well_e / b.sensor.electrons_per_value);
  for (auto& im : b.images)
    for (int y = 0; y < 10; ++y)
      for (int x = 0; x < 10; ++x) im.at(x, y) = clipped;
  // A non-finite sample in every exposure of pixel (20, 20): masked, not propagated.
  for (auto& im : b.images) im.at(20, 20) = std::nanf("");
  HdrOptions o;
  o.black_level = b.sensor.black;
  const HdrResult r = merge_bracket(b.images, b.exposures_us, o);
  CHECK(r.all_saturated == 100);
  CHECK(r.no_valid_sample == 1);
  CHECK(r.masked() == 101);
  for (float v : r.radiance.pixels) REQUIRE(std::isfinite(v));
  // The lower bound: the shortest exposure's clipped value.
  CHECK(r.radiance.at(5, 5) == Approx((clipped - b.sensor.black) / 250.0).epsilon(1e-5));
  CHECK(r.samples_used.at(5, 5) == 0);
  CHECK(r.samples_used.at(20, 20) == 0);
  CHECK(r.radiance.at(20, 20) == 0);
  // Saturated counts grow with exposure and agree with a direct count.
  REQUIRE(r.saturated_per_exposure.size() == 3);
  for (size_t i = 0; i < 3; ++i) {
    long direct = 0;
    for (float v : b.images[i].pixels) direct += v >= r.saturation_threshold;
    CHECK(r.saturated_per_exposure[i] == direct);
  }
  CHECK(r.saturated_per_exposure[0] < r.saturated_per_exposure[1]);
  CHECK(r.saturated_per_exposure[1] < r.saturated_per_exposure[2]);
  // A pixel used by all three exposures somewhere, and counts never above 3.
  const auto [lo, hi] = std::minmax_element(r.samples_used.pixels.begin(), r.samples_used.pixels.end());
  CHECK(*lo == 0);
  CHECK(*hi == 3);
}

TEST_CASE("hdr merge masks and counts pixels where the dark frame is brighter than the photo", "[hdr][calibration]") {
  Bracket b = make_bracket(128, 64, 9);
  HdrOptions o;
  o.dark = Image(128, 64, 1, float(b.sensor.black));
  // A stripe of the dark frame far brighter than the photos (a dark taken with the light on, say).
  for (int y = 0; y < 64; ++y)
    for (int x = 100; x < 104; ++x) o.dark.at(x, y) = 0.99f;
  const HdrResult r = merge_bracket(b.images, b.exposures_us, o);
  // Pixels saturated in every exposure stay reported as such; the rest of the stripe is masked.
  long stripe_all_saturated = 0;
  for (int y = 0; y < 64; ++y)
    for (int x = 100; x < 104; ++x) {
      bool all = true;
      for (const auto& im : b.images) all = all && im.at(x, y) >= r.saturation_threshold;
      stripe_all_saturated += all;
      CHECK(r.samples_used.at(x, y) == 0);
      CHECK(std::isfinite(r.radiance.at(x, y)));
      CHECK(r.radiance.at(x, y) >= 0);
    }
  CHECK(r.dark_brighter == 256 - stripe_all_saturated);
  CHECK(r.no_valid_sample == r.dark_brighter);
  CHECK(r.samples_below_black > 0);
  // Elsewhere the dark frame is just the black level: the merge is as with black_level.
  HdrOptions flat;
  flat.black_level = b.sensor.black;
  flat.gain = r.noise.gain;
  flat.read_noise = r.noise.read_noise;
  o.gain = r.noise.gain;
  o.read_noise = r.noise.read_noise;
  const HdrResult a = merge_bracket(b.images, b.exposures_us, o), c = merge_bracket(b.images, b.exposures_us, flat);
  CHECK(a.radiance.at(10, 10) == Approx(c.radiance.at(10, 10)).epsilon(1e-5));
}
