#pragma once
// Everything that defines a simulated capture, with the defaults of the demo. The JSON form
// (`btfkit sim --config FILE`, documented in docs/sim.md) uses the same names; a field left out
// keeps its default, an unknown field is an error (it is usually a typo).
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "core/board.hpp"
#include "core/camera_model.hpp"
#include "sim/calibration_config.hpp"
#include "sim/hemisphere.hpp"
#include "sim/material.hpp"
#include "sim/sensor.hpp"

namespace btfkit::sim {

// How much the rig's cameras differ from each other (1 sigma, per camera, drawn from the seed):
// real cameras of one model never share a calibration. All 0: identical cameras.
struct SimCameraVariation {
  double focal_fraction = 0;  // relative spread of fx and fy (drawn separately)
  double principal_px = 0;    // of cx and cy
  double k1 = 0, k2 = 0;      // absolute spread of the radial coefficients
  double p = 0;               // of p1 and p2
  bool any() const { return focal_fraction != 0 || principal_px != 0 || k1 != 0 || k2 != 0 || p != 0; }
};

struct SimCameraConfig {
  int width = 640, height = 480;
  double focal_px = 0;    // 0: 3.375 x width (the board fills about 70% of the height)
  double cx = -1, cy = -1;  // < 0: 3 px right of / 2 px above the image centre
  Distortion distortion{-0.05, 0.01, 0.0, 2e-4, -1e-4};
  int supersampling = 4;      // s x s sub-samples per pixel
  double blur_sigma_px = 0.5; // defocus, Gaussian; 0 = sharp
  double distance_mm = 450;   // from the sample centre
  double pose_jitter_mm = 0.5;   // true pose differs from the nominal one by about this much
  double pose_jitter_deg = 0.3;  // and this much rotation
  double frame_rate_hz = 0;      // > 0: frames come at this rate, as from a streaming camera
  SimCameraVariation variation;  // cameras that differ
  // Relative illumination cos^n of the field angle (natural vignetting: 4); 0 = none.
  double vignetting_power = 0;

  CameraModel model() const;  // intrinsics with the defaults resolved
  // The true model of camera `index` of the rig: model() varied by `variation` (keyed by `seed`).
  CameraModel model_of(int index, std::uint64_t seed) const;
};

struct SimDirectionsConfig {
  int count = 0;
  double theta_max_deg = 0;
  std::vector<RingSpec> rings;  // explicit rings; when non-empty, count and theta_max are ignored
  std::vector<Eigen::Vector3d> directions() const;
};

struct SimDomeConfig {
  SimDirectionsConfig layout{24, 75, {}};
  double radius_mm = 300;  // LEDs on a hemisphere of this radius (near field, 1/r^2 fall-off)
  double intensity = 1;    // 1: irradiance pi at normal incidence at the dome's radius
  // LEDs of one batch differ: relative 1-sigma of each LED's radiant intensity, and of each of
  // its R, G, B channels on top (drawn per LED from the config's seed; factors >= 0.2).
  double intensity_spread = 0;
  double colour_spread = 0;
  // Beam pattern cos^m of the angle off the LED's axis (which points at the sample centre);
  // 0 = isotropic, 1 = a Lambertian LED.
  double beam_exponent = 0;
  // No dome is built as drawn: each LED's true position is the nominal one plus a 3-D normal
  // offset of this 1 sigma per axis (drawn per LED from the config's seed). 0: as drawn.
  double position_jitter_mm = 0;
  // A factor on the radiant intensity of LED i (on top of the spread), for the first LEDs; the
  // rest 1. A dim or failing LED: [1, 1, 0.02].
  std::vector<double> scale;

  // The true positions of LEDs at `nominal` positions (the same when position_jitter_mm is 0).
  std::vector<Eigen::Vector3d> true_positions(const std::vector<Eigen::Vector3d>& nominal, std::uint64_t seed) const;
  // Each LED's true RGB radiant intensity relative to `intensity`, for `count` LEDs.
  std::vector<Eigen::Vector3d> led_factors(int count, std::uint64_t seed) const;
};

// Chrome spheres lying on the board for light calibration (docs/sim.md, "Mirror spheres").
struct SimSpheresConfig {
  double radius_mm = 12.7;  // a 1-inch ball
  // Sphere centres, sample frame; absent: two resting on the sheet (z = radius) at opposite sides
  // of the tag ring along x (default_centres). Empty: no spheres.
  std::optional<std::vector<Eigen::Vector3d>> centres_mm;
  double reflectance = 0.6;     // of the chrome, grey
  double led_radius_mm = 2.5;   // each LED, as the spheres reflect it, is an emitting sphere of this radius
  double environment = 0.01;    // radiance of the room in reflections that miss the LED
  double bloom_sigma_px = 2;    // highlights bloom: this fraction of the radiance above full scale
  double bloom_fraction = 0.01; // spreads into a Gaussian halo of this sigma

  std::vector<Eigen::Vector3d> centres(const BoardLayoutOptions& board) const;  // resolved
  static std::vector<Eigen::Vector3d> default_centres(const BoardLayoutOptions& board, double radius_mm);
};

struct SimConfig {
  std::string rig_name = "btfkit simulated rig";
  MaterialOptions material;
  // The rig's own variation (pose jitter, camera and LED spreads, dark-current pattern) and, unless
  // noise_seed is set, the noise; the material layout has its own seed.
  std::uint64_t seed = 1;
  // Set (not 0): the noise of the frames comes from this instead, so two sessions on one rig (the
  // same `seed`: the same cameras, poses and LEDs) have independent noise.
  std::uint64_t noise_seed = 0;
  int threads = 0;         // 0: all cores
  SimCameraConfig camera;
  SensorConfig sensor;
  SimDirectionsConfig views{12, 60, {}};
  SimDomeConfig dome;
  std::vector<double> turntable_deg{0};  // sample rotations; each multiplies the views
  BoardLayoutOptions board;
  double truth_texels_per_mm = 4;  // ideal texture density
  int truth_supersampling = 4;
  // Each lit frame's truth also gets the ideal texture of a perfect white diffuser (truth/white/).
  bool truth_white = false;
  double shadow_spacing_mm = 0.1;  // grid of the per-light visibility maps
  // Set: mirror spheres in the scene of a capture session (none when absent or with no centres).
  std::optional<SimSpheresConfig> spheres;
  // The spheres in the scene (resolved centres); empty without any.
  std::vector<Eigen::Vector3d> sphere_centres() const;
  // Set: `btfkit sim` makes a calibration capture (sim/calibration_capture.hpp) with this camera
  // and sensor instead of a capture session; views, lights and the turntable are not used.
  std::optional<CalibrationCaptureConfig> calibration;

  void validate() const;  // throws btfkit::Error naming the bad field
  long frame_count() const;
};

void to_json(nlohmann::json& j, const SimConfig& c);
// Starts from `c` as it is, so defaults (or earlier settings) survive for absent fields.
void update_from_json(SimConfig& c, const nlohmann::json& j);

}  // namespace btfkit::sim
