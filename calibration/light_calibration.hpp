#pragma once
// Light calibration from mirror spheres (`btfkit calibrate lights`, docs/calibration.md): photos of
// one fixed camera, one per LED, of the board with chrome spheres on it. The board's pose from its
// tags (rectify's own measurement, on the photos' median); the spheres from their silhouettes
// (calibration/sphere_detection.hpp); per LED, the highlight on each sphere, its reflected ray,
// and with two spheres or more the LED's position (the rays' closest point, refined by the
// highlights' image-space error), with one sphere its direction only.
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "calibration/session_brackets.hpp"
#include "calibration/sphere_detection.hpp"
#include "core/board.hpp"
#include "core/camera_model.hpp"
#include "core/image.hpp"

namespace btfkit::calibration {

struct LightPhoto {
  std::filesystem::path path;
  std::string name;  // as reported
  int led = 0;
  ImageLoadOptions load;
  // Makes the photo when it is not the one image at `path` (a merged exposure bracket); empty:
  // load_image(path, load).
  std::function<Image()> prepare;
};

// A session's photos for light calibration: one per LED of one view (`view` < 0: the first view
// with lit frames), each LED's exposure bracket merged and its dark frames subtracted
// (calibration/session_brackets.hpp) so that highlights are not clipped; a session of single
// exposures gives each LED's first frame. With the rig's nominal positions (sample frame) and the
// first camera's model. The photos read `session` when prepared: it must outlive them.
struct SessionLightPhotos {
  std::vector<LightPhoto> photos;
  std::map<int, Eigen::Vector3d> nominal;
  int view = -1;
  long brackets = 0;  // photos merged from more than one exposure
  std::string camera;  // the id of the camera of that view
};
SessionLightPhotos session_light_photos(const Session& session, int view, const SessionMergeOptions& merge = {});

struct LightCalibrationOptions {
  SphereSearchOptions spheres;
  HighlightOptions highlights;
  // An LED whose position (or, with one sphere, direction) is this far from the nominal one is
  // flagged (a wrong rig file, or an LED that moved); never dropped.
  double max_nominal_shift_mm = 10;
  double max_nominal_angle_deg = 2;
  // A photo whose lit level (the 90th percentile of its luminance) is below this fraction of the
  // photos' median's is dark (a dark frame, an LED that did not fire) and left out.
  double min_lit_fraction = 0.1;
  // A position's uncertainty: how far it moves per pixel of highlight error along its weakest
  // direction, times this (the highlights' error: 0.004-0.08 px against the simulator's truth).
  // Beyond max_position_sigma_mm the LED is flagged as poorly placed (in line with the spheres);
  // its direction is still sound.
  double highlight_sigma_px = 0.05;
  double max_position_sigma_mm = 3;
  int threads = 0;
  void validate() const;
};

struct LedCalibration {
  int led = 0;
  std::string photo;
  bool located = false;                    // a position or a direction was measured
  std::optional<Eigen::Vector3d> position;  // sample frame, mm (two spheres or more)
  Eigen::Vector3d direction{0, 0, 1};       // from the sample centre, unit
  double residual_px = 0;                  // highlights' RMS, predicted against measured
  double ray_spread_mm = 0;                // the rays' RMS distance from their closest point
  double position_sigma_mm = 0;            // along the worst-determined direction (options)
  int highlights = 0;                      // spheres whose highlight was used
  // Per sphere: the highlight's centre (distorted pixels, pixel-centre convention); empty where
  // none was used.
  std::vector<std::optional<Eigen::Vector2d>> highlight_px;
  std::vector<std::string> notes;          // per sphere: what was missing or odd
  std::optional<double> from_nominal_mm, from_nominal_deg;
  bool flagged = false;  // far from the nominal, or a position poorly determined: see notes
};

struct LightCalibration {
  CameraPose pose;                 // the board's pose (sample frame -> camera)
  double pose_rms_px = 0;
  std::vector<SphereFit> spheres;
  std::vector<std::string> spheres_left_out;  // why a sphere could not be measured (and is not used)
  std::vector<LedCalibration> leds;  // in the photos' order
  long located = 0, positions = 0;
};

// `nominal`: the rig's LED positions by index (sample frame), for the comparison; may be null.
// Throws Error when the board or no sphere at all can be measured; a sphere that cannot be is left
// out (spheres_left_out), and a photo without a usable highlight is an LED not located, with its
// notes. One sphere (or one usable highlight) gives an LED's direction only: from the sample centre
// to where the reflected ray reaches the nominal distance when `nominal` has the LED, else the
// ray's own direction (an LED far away).
LightCalibration calibrate_lights(const std::vector<LightPhoto>& photos, const Board& board, const CameraModel& camera,
                                  const LightCalibrationOptions& options,
                                  const std::map<int, Eigen::Vector3d>* nominal = nullptr);

// lights.json (docs/formats.md) and relight's .lp (directions, one line per photo).
nlohmann::json lights_json(const LightCalibration& c, double radius_mm);
std::string lights_lp(const LightCalibration& c);

}  // namespace btfkit::calibration
