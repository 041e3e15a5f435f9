#pragma once
// Fitting the radiometric model (core/radiometry_model.hpp) to a rectified capture of a white
// diffuse reference tile under every LED: each texture is averaged over blocks of texels, each
// block's value divided by the near-field factor cos_i / r^2 and by the tile's albedo, and the log
// of it fitted, by linear least squares over all blocks of all images at once, with each LED's and
// each camera's log intensity per channel and their polynomial fields. Blocks that fit badly (dust,
// a glint on the tile) are dropped in a second round.
#include <string>
#include <vector>

#include "core/radiometry_model.hpp"
#include "core/session.hpp"
#include "rectify/rectified_set.hpp"

namespace btfkit::calibration {

struct RadiometryFitOptions {
  double white_albedo = 0.99;     // the tile's diffuse reflectance (Spectralon's nominal 99 %)
  int degree = 2;                 // of the LED and camera fields (0: intensities only)
  int block_texels = 8;           // blocks of block x block texels are averaged
  double min_valid_fraction = 0.75;  // of a block's texels, else the block is not used
  // Texels this close to the sample's edge are left out: the photo's blur mixes in the board
  // around the window (and its shadow, at grazing LEDs).
  double edge_margin_mm = 1.0;
  double outlier_sigmas = 5;      // second round: blocks further than this (robust sigmas) are dropped
  int threads = 0;                // texture decoding

  void validate() const;  // throws btfkit::Error
};

struct RadiometryFitReport {
  long images = 0, blocks = 0, outliers = 0;
  double rms_percent = 0;  // of the fit's residuals (log, as a percentage), after the outliers
  // Per image, after dividing by the model: the largest deviation of a block's mean from the
  // tile's albedo (percent, the worst channel), with the LED, camera and image's record index.
  struct Flatness {
    long index;
    int led;
    std::string camera;
    double max_deviation_percent;
  };
  std::vector<Flatness> flatness;
  double max_deviation_percent = 0;  // over all images
};

struct RadiometryFitResult {
  RadiometryModel model;
  RadiometryFitReport report;
};

// Throws btfkit::Error / FileError: a set that is not of a session (no LED positions), of
// reflectance already, an image without its exposure (single exposures need one), too few blocks.
RadiometryFitResult fit_radiometry(const rectify::RectifiedSet& white, const RadiometryFitOptions& options = {});

// The value-per-microsecond factor of a record's texture: 1 for a merged bracket, 1 / exposure for
// a single exposure. Throws Error for a set in reflectance, or a single exposure without one.
double per_us_factor(const rectify::RectifiedSetHeader& header, const rectify::RectifiedRecord& record);

}  // namespace btfkit::calibration

namespace btfkit::calibration {

// Throws Error naming the first LED of `session` that `model` lacks or has more than
// `max_led_shift_mm` elsewhere (rig frame), or the first camera it lacks: the model was made on
// another rig, or the rig changed since.
void check_radiometry_covers(const RadiometryModel& model, const SessionHeader& session, double max_led_shift_mm = 2.0);

}  // namespace btfkit::calibration
