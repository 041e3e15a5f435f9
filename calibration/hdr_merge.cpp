#include "calibration/hdr_merge.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <string>

#include "core/error.hpp"
#include "core/parallel.hpp"

namespace btfkit::calibration {

namespace {

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

void check_bracket(const std::vector<Image>& images, const std::vector<double>& exposures_us,
                   const HdrOptions& options) {
  options.validate();
  if (images.empty()) throw Error("hdr: no images to merge");
  if (exposures_us.size() != images.size())
    throw Error("hdr: " + std::to_string(exposures_us.size()) + " exposures for " + std::to_string(images.size()) +
                " images: give one exposure per image");
  const Image& first = images.front();
  if (first.empty()) throw Error("hdr: image 0 is empty");
  for (size_t i = 0; i < images.size(); ++i) {
    const Image& im = images[i];
    if (im.width != first.width || im.height != first.height || im.channels != first.channels)
      throw Error("hdr: image " + std::to_string(i) + " is " + std::to_string(im.width) + "x" +
                  std::to_string(im.height) + "x" + std::to_string(im.channels) + ", image 0 is " +
                  std::to_string(first.width) + "x" + std::to_string(first.height) + "x" +
                  std::to_string(first.channels) + ": a bracket's images must have the same size and channels");
    if (!(exposures_us[i] > 0) || !std::isfinite(exposures_us[i]))
      throw Error("hdr: exposure " + std::to_string(i) + " is " + num(exposures_us[i]) +
                  " us: exposures must be positive");
  }
  const auto check_dark = [&](const Image& d, const std::string& what) {
    if (!d.empty() && (d.width != first.width || d.height != first.height || d.channels != first.channels))
      throw Error("hdr: " + what + " is " + std::to_string(d.width) + "x" + std::to_string(d.height) + "x" +
                  std::to_string(d.channels) + ", the photos are " + std::to_string(first.width) + "x" +
                  std::to_string(first.height) + "x" + std::to_string(first.channels));
  };
  check_dark(options.dark, "the dark frame");
  if (!options.darks.empty()) {
    if (options.darks.size() != images.size())
      throw Error("hdr: " + std::to_string(options.darks.size()) + " dark frames for " + std::to_string(images.size()) +
                  " images: give one per image (or one for all)");
    for (size_t i = 0; i < images.size(); ++i) {
      if (!options.darks[i] || options.darks[i]->empty()) throw Error("hdr: dark frame " + std::to_string(i) + " is empty");
      check_dark(*options.darks[i], "dark frame " + std::to_string(i));
    }
  }
}

// The black of value k of image i: its own dark frame, the common one, or the black level.
class BlackLevels {
 public:
  explicit BlackLevels(const HdrOptions& o) : o_(o) {}
  double at(size_t i, size_t k) const {
    if (!o_.darks.empty()) return o_.darks[i]->pixels[k];
    if (!o_.dark.empty()) return o_.dark.pixels[k];
    return o_.black_level;
  }

 private:
  const HdrOptions& o_;
};

}  // namespace

void HdrOptions::validate() const {
  if (!std::isfinite(black_level) || black_level < 0 || black_level >= 1)
    throw Error("hdr: black level " + num(black_level) + " is outside [0, 1) of full scale");
  if (!std::isfinite(white_level) || white_level <= black_level)
    throw Error("hdr: white level " + num(white_level) + " must be above the black level " + num(black_level));
  if (!(saturation_margin >= 0 && saturation_margin < 0.5))
    throw Error("hdr: saturation margin " + num(saturation_margin) + " is outside [0, 0.5)");
  if (!(noise_floor_sigmas >= 0) || !std::isfinite(noise_floor_sigmas))
    throw Error("hdr: noise floor " + num(noise_floor_sigmas) + " sigmas must be >= 0");
  if (!(dark_brighter_sigmas > 0) || !std::isfinite(dark_brighter_sigmas))
    throw Error("hdr: dark-brighter threshold " + num(dark_brighter_sigmas) + " sigmas must be > 0");
  if (iterations < 0 || iterations > 100) throw Error("hdr: iterations must be in 0..100");
  if (gain && (!(*gain > 0) || !std::isfinite(*gain))) throw Error("hdr: gain " + num(*gain) + " must be positive");
  if (read_noise && (!(*read_noise > 0) || !std::isfinite(*read_noise)))
    throw Error("hdr: read noise " + num(*read_noise) + " must be positive");
  if (max_noise_samples < 1000) throw Error("hdr: max_noise_samples must be at least 1000");
}

SensorNoise estimate_sensor_noise(const std::vector<Image>& images, const std::vector<double>& exposures_us,
                                  const HdrOptions& options) {
  check_bracket(images, exposures_us, options);
  SensorNoise noise;
  noise.estimated = !(options.gain && options.read_noise);
  if (!noise.estimated) {
    noise.gain = *options.gain;
    noise.read_noise = *options.read_noise;
    return noise;
  }
  const size_t n = images.size();
  if (n < 2)
    throw Error("hdr: gain and read noise cannot be estimated from one image: give them (--gain, --read-noise)");
  // Samples near saturation are left out: clipping truncates their distribution and lowers the variance.
  const double thr = options.white_level * (1 - options.saturation_margin);
  const double fit_limit = options.black_level + 0.9 * (thr - options.black_level);
  const size_t values = images[0].pixels.size();
  const size_t pairs = n * (n - 1) / 2;
  const size_t per_pair = size_t(options.max_noise_samples) / pairs;
  size_t stride = std::max<size_t>(1, (values + per_pair - 1) / std::max<size_t>(1, per_pair));
  const size_t channels = size_t(images[0].channels);
  if (stride > 1 && stride % channels == 0) ++stride;  // visit every channel, not the first only
  struct Sample {
    double y, a, b;  // d^2 = y, model g a + s b
  };
  std::vector<Sample> samples;
  samples.reserve(std::min(values / stride + 1, per_pair + 1) * pairs);
  const BlackLevels blacks(options);
  for (size_t i = 0; i < n; ++i)
    for (size_t j = i + 1; j < n; ++j) {
      const double ti = exposures_us[i], tj = exposures_us[j];
      const double b = 1 / (ti * ti) + 1 / (tj * tj);
      const double sa = 1 / ti + 1 / tj;
      const float* pi = images[i].pixels.data();
      const float* pj = images[j].pixels.data();
      for (size_t k = 0; k < values; k += stride) {
        const double ri = pi[k], rj = pj[k];
        if (!(ri < fit_limit) || !(rj < fit_limit)) continue;  // also drops NaN
        const double bi = blacks.at(i, k), bj = blacks.at(j, k);
        if (!std::isfinite(bi) || !std::isfinite(bj)) continue;
        const double vi = ri - bi, vj = rj - bj;
        // Far below the black is no noise (read noise is a few DN): a dark frame brighter than the photo.
        if (vi < -0.01 || vj < -0.01) continue;
        const double d = vi / ti - vj / tj;
        const double x = (vi + vj) / (ti + tj);
        samples.push_back({d * d, x * sa, b});
      }
    }
  if (samples.size() < 200)
    throw Error("hdr: only " + std::to_string(samples.size()) +
                " pixels are unsaturated in two exposures: too few to estimate gain and read noise; give them "
                "(--gain, --read-noise)");
  // Weighted least squares on d^2 (variance of d^2 is 2 m^2 for Gaussian d, m the model): iteratively
  // reweighted, starting with weights that put the pairs on one scale. Samples beyond 30 m (5.5 sigma)
  // are left out of later rounds (a moving object, a hot pixel).
  const bool fit_g = !options.gain, fit_s = !options.read_noise;
  double g = options.gain.value_or(0), s = options.read_noise ? *options.read_noise * *options.read_noise : 0;
  long used = 0;
  for (int round = 0; round < 8; ++round) {
    double saa = 0, sab = 0, sbb = 0, say = 0, sby = 0;
    used = 0;
    const double gp = std::max(g, 1e-15), sp = std::max(s, 1e-20);
    for (const Sample& q : samples) {
      double w;
      if (round == 0) {
        w = 1 / (q.b * q.b);
      } else {
        const double m = gp * std::max(q.a, 0.0) + sp * q.b;
        if (q.y > 30 * m) continue;
        w = 1 / (m * m);
      }
      double y = q.y;
      if (!fit_g) y -= g * q.a;
      if (!fit_s) y -= s * q.b;
      saa += w * q.a * q.a;
      sab += w * q.a * q.b;
      sbb += w * q.b * q.b;
      say += w * q.a * y;
      sby += w * q.b * y;
      ++used;
    }
    if (fit_g && fit_s) {
      const double det = saa * sbb - sab * sab;
      if (!(std::abs(det) > 0)) throw Error("hdr: the noise fit is degenerate (all samples at one level?): give --gain");
      g = (sbb * say - sab * sby) / det;
      s = (saa * sby - sab * say) / det;
    } else if (fit_g) {
      g = say / saa;
    } else {
      s = sby / sbb;
    }
  }
  if (!(g > 0) || !std::isfinite(g))
    throw Error("hdr: the noise fit gave a gain of " + num(g) +
                " (the bracket has too little range of brightness?): give --gain");
  if (!(s > 0) || !std::isfinite(s)) {
    // Read noise below what the data resolve (very clean sensor, or few dark pixels): a quantisation
    // floor of half a 16-bit step keeps the weights finite.
    s = std::pow(0.5 / 65535.0, 2);
  }
  noise.gain = g;
  noise.read_noise = std::sqrt(s);
  noise.samples = used;
  return noise;
}

HdrResult merge_bracket(const std::vector<Image>& images, const std::vector<double>& exposures_us,
                        const HdrOptions& options) {
  check_bracket(images, exposures_us, options);
  HdrResult result;
  result.noise = estimate_sensor_noise(images, exposures_us, options);
  const size_t n = images.size();
  const int w = images[0].width, h = images[0].height, channels = images[0].channels;
  result.radiance = Image(w, h, channels, 0.0f);
  result.samples_used = Image(w, h, 1, 0.0f);
  const double thr = options.white_level * (1 - options.saturation_margin);
  result.saturation_threshold = thr;
  const double g = result.noise.gain, s2 = result.noise.read_noise * result.noise.read_noise;
  const double floor = options.noise_floor_sigmas * result.noise.read_noise;
  const bool equal = options.weighting == HdrWeighting::Equal;
  const BlackLevels blacks(options);

  // Exposures from longest to shortest: the first unsaturated one starts the estimate.
  std::vector<size_t> order(n);
  std::iota(order.begin(), order.end(), size_t(0));
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return exposures_us[a] > exposures_us[b]; });
  const size_t shortest = order.back();

  // Per row: saturated per exposure, all saturated, no valid sample, dark brighter, samples below black.
  const size_t counters = n + 4;
  std::vector<long> row_counts(size_t(h) * counters, 0);
  parallel_for(size_t(h), options.threads, [&](size_t y) {
    long* count = &row_counts[y * counters];
    std::vector<double> v(n), t(n), rate(n), inv_t(n), s2_tt(n), black(n);
    for (size_t i = 0; i < n; ++i) {
      t[i] = exposures_us[i];
      inv_t[i] = 1 / t[i];
      s2_tt[i] = s2 / (t[i] * t[i]);
    }
    std::vector<char> ok(n), sat(n), pixel_sat(n);
    for (size_t x = 0; x < size_t(w); ++x) {
      std::fill(pixel_sat.begin(), pixel_sat.end(), char(0));
      bool pixel_all_sat = false, pixel_invalid = false, pixel_dark = false;
      int pixel_used = 1 << 30;
      for (int c = 0; c < channels; ++c) {
        const size_t k = (y * size_t(w) + x) * size_t(channels) + size_t(c);
        bool any_ok = false, all_sat = true;
        for (size_t i = 0; i < n; ++i) {
          const double raw = images[i].pixels[k];
          black[i] = blacks.at(i, k);
          v[i] = raw - black[i];
          rate[i] = v[i] * inv_t[i];
          const bool finite = std::isfinite(raw) && std::isfinite(black[i]);
          sat[i] = finite && raw >= thr;
          ok[i] = finite && !sat[i];
          if (sat[i]) pixel_sat[i] = 1;
          if (ok[i] && v[i] < 0) ++count[n + 3];
          any_ok = any_ok || ok[i];
          all_sat = all_sat && sat[i];
        }
        float& out = result.radiance.pixels[k];
        if (!any_ok) {
          if (all_sat) {  // a lower bound, from the exposure that clipped at the highest radiance
            out = float(std::max(0.0, v[shortest]) / t[shortest]);
            pixel_all_sat = true;
          } else {
            out = 0;
            pixel_invalid = true;
          }
          pixel_used = 0;
          continue;
        }
        size_t longest = n;
        for (size_t i : order)
          if (ok[i]) {
            longest = i;
            break;
          }
        double X = v[longest] / t[longest];
        double sum_w = 0;
        int used = 0;
        for (int it = 0; it <= options.iterations; ++it) {
          const double xp = std::max(X, 0.0);
          double sw = 0, swx = 0;
          int u = 0;
          for (size_t i = 0; i < n; ++i) {
            if (!ok[i]) continue;
            if (i != longest) {
              const double expected = t[i] * xp;
              // Predicted to clip (noise took it just below the threshold: keeping it would bias low).
              if (black[i] + expected >= thr) continue;
              if (expected < floor) continue;  // below the noise floor
            }
            // t^2 / (g t X + s^2), the inverse variance of the rate v / t
            const double wi = equal ? 1.0 : 1 / (g * xp * inv_t[i] + s2_tt[i]);
            sw += wi;
            swx += wi * rate[i];
            ++u;
          }
          const double previous = X;
          X = swx / sw;
          used = u;
          if (equal) {
            // The standard error of an equal-weight mean, for the dark-brighter test below.
            double var = 0;
            for (size_t i = 0; i < n; ++i)
              if (ok[i]) var += (g * t[i] * xp + s2) / (t[i] * t[i]);
            sum_w = double(u) * double(u) / std::max(var, 1e-300);
          } else {
            sum_w = sw;
          }
          // Converged far below the noise (weights change little once X is known to 1e-6).
          if (it > 0 && std::abs(X - previous) <= 1e-6 * std::abs(X)) break;
        }
        if (X < -options.dark_brighter_sigmas / std::sqrt(sum_w)) {
          out = 0;
          pixel_dark = true;
          pixel_used = 0;
          continue;
        }
        out = float(X);
        pixel_used = std::min(pixel_used, used);
      }
      for (size_t i = 0; i < n; ++i) count[i] += pixel_sat[i];
      if (pixel_all_sat) ++count[n];
      else if (pixel_invalid || pixel_dark) ++count[n + 1];
      if (pixel_dark && !pixel_all_sat) ++count[n + 2];
      result.samples_used.pixels[y * size_t(w) + x] = float(pixel_all_sat || pixel_invalid || pixel_dark ? 0 : pixel_used);
    }
  });
  result.saturated_per_exposure.assign(n, 0);
  for (size_t y = 0; y < size_t(h); ++y) {
    const long* count = &row_counts[y * counters];
    for (size_t i = 0; i < n; ++i) result.saturated_per_exposure[i] += count[i];
    result.all_saturated += count[n];
    result.no_valid_sample += count[n + 1];
    result.dark_brighter += count[n + 2];
    result.samples_below_black += count[n + 3];
  }
  return result;
}

}  // namespace btfkit::calibration
