#pragma once
// HDR merge of an exposure bracket: per pixel, the maximum-likelihood radiance of a linear sensor
// with shot and read noise (Granados et al. 2010), from samples that are neither saturated nor
// below the noise floor. The sensor's gain and read noise come from the bracket itself (pairs of
// exposures of the same pixel) unless given. docs/radiometry.md states the model and the units.
//
// Units: pixel values as decoded by core/image (linear, 1 = the file's full scale). The merged
// radiance is (value - black) / t, t in microseconds: "value per microsecond of exposure".
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/image.hpp"

namespace btfkit::calibration {

// The noise model of one sample, in value units: var(value) = gain * (value - black) + read_noise^2.
// `gain` is the variance slope (value units per electron: 1 / electrons-per-full-scale), `read_noise`
// the standard deviation of a black sample.
struct SensorNoise {
  double gain = 0;
  double read_noise = 0;
  bool estimated = false;  // true if either came from the bracket (not both given)
  long samples = 0;        // exposure-pair samples the estimate used (0 when given)
};

enum class HdrWeighting {
  NoiseOptimal,  // t^2 / (g t X + sigma^2), iterated on the estimate X (the default; the ML merge)
  Equal,         // every used sample the same weight (for comparison only: noisier in the shadows)
};

struct HdrOptions {
  // The black to subtract: a dark frame of the same size and channels as the photos (a mean of many
  // dark frames, so its own noise is small), or, when `dark` is empty, a constant black level.
  Image dark;
  // Or one dark frame per image, in the order of the images: for a sensor with dark current, which
  // grows with the exposure, each exposure needs its own. Overrides `dark` when not empty. Shared,
  // not copied: a session's mean dark frames serve every bracket of their view.
  std::vector<std::shared_ptr<const Image>> darks;
  double black_level = 0.0;  // value units; ignored when `dark` or `darks` is given
  double white_level = 1.0;  // value units; the file's full scale by default
  // A sample at or above white_level * (1 - saturation_margin) is saturated and dropped. 2 % covers
  // sensors whose clipping is soft or a few DN below full scale.
  double saturation_margin = 0.02;
  // A sample (other than the longest unsaturated one, always kept) whose expected signal t * X is
  // below this many read-noise sigmas is dropped: it adds nothing and only brings in offsets.
  double noise_floor_sigmas = 1.0;
  // A merged value below -dark_brighter_sigmas standard errors means the dark frame (or black level)
  // is brighter than the photo there: the pixel is masked (0, count 0) and counted.
  double dark_brighter_sigmas = 5.0;
  int iterations = 3;  // re-weightings on the estimate X after the first (from the longest sample)
  HdrWeighting weighting = HdrWeighting::NoiseOptimal;
  // Given noise parameters (value units). Each one not given is estimated from the bracket.
  std::optional<double> gain;
  std::optional<double> read_noise;
  // The noise fit uses at most this many exposure-pair samples in all (evenly strided over the image).
  long max_noise_samples = 1500000;
  int threads = 0;  // 0: all cores

  // Throws btfkit::Error naming the bad option.
  void validate() const;
};

struct HdrResult {
  Image radiance;      // width x height x channels, float, value per microsecond; masked pixels 0
  Image samples_used;  // width x height x 1: samples merged (the minimum over channels); 0 = masked
  std::vector<long> saturated_per_exposure;  // pixels with a saturated channel, per input image
  long all_saturated = 0;    // pixels whose every sample of some channel is saturated: radiance is the
                             // shortest exposure's clipped value (a lower bound), count 0
  long no_valid_sample = 0;  // pixels masked to 0 for another reason (non-finite input, dark brighter)
  long dark_brighter = 0;    // of those, the ones where the dark frame/black is brighter than the photo
  long samples_below_black = 0;  // samples below the black (negative after subtraction): kept as measured
  SensorNoise noise;
  double saturation_threshold = 0;  // white_level * (1 - margin), value units
  long pixels() const { return long(radiance.width) * radiance.height; }
  long masked() const { return all_saturated + no_valid_sample; }
};

// Merges `images` (same size and channels, linear) taken with `exposures_us` (microseconds, > 0, in
// any order). Throws btfkit::Error for bad input: no images, sizes or channels that differ, a count
// of exposures that does not match, non-positive exposures, a dark frame of another size (or a count
// of per-image dark frames that does not match), or a noise
// fit that has too few samples (then give gain and read noise).
HdrResult merge_bracket(const std::vector<Image>& images, const std::vector<double>& exposures_us,
                        const HdrOptions& options = {});

// The noise fit alone (what merge_bracket does when gain or read noise is not given): for every pair
// of exposures i, j and pixel where both are unsaturated, d = v_i/t_i - v_j/t_j has variance
// g X (1/t_i + 1/t_j) + sigma^2 (1/t_i^2 + 1/t_j^2); a weighted least-squares fit of d^2 over all
// samples gives g and sigma^2.
SensorNoise estimate_sensor_noise(const std::vector<Image>& images, const std::vector<double>& exposures_us,
                                  const HdrOptions& options = {});

}  // namespace btfkit::calibration
