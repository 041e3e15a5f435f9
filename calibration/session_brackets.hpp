#pragma once
// A capture session's frames as rectification inputs, made radiometric: the frames of one (view,
// LED) are one input, merged from its exposure bracket (calibration/hdr_merge.hpp) in the photo,
// before rectification; each exposure has the mean of that view's dark frames at that exposure
// subtracted; dark frames themselves are never rectified. docs/radiometry.md says why the merge
// comes before the warp: the noise model and the saturation are per pixel of the photo, and one
// rectification serves the whole bracket (its geometry is the same in every exposure).
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "calibration/hdr_merge.hpp"
#include "core/session.hpp"
#include "rectify/batch.hpp"

namespace btfkit::calibration {

struct SessionMergeOptions {
  // Black and white levels, saturation margin, noise floor, weighting, and gain / read noise when
  // known. Gain and read noise not given are estimated once per camera, from its first bracket
  // (deterministic: whatever the thread count, every bracket of a camera uses the same values).
  // black_level is used only when the session has no dark frames (or use_dark_frames is off).
  HdrOptions hdr;
  bool use_dark_frames = true;  // subtract the view's dark frames (when the session has them)
  int dark_cache = 8;           // mean dark frames kept in memory (one per view and exposure)

  void validate() const;  // throws btfkit::Error
};

struct SessionInputs {
  std::vector<rectify::BatchInput> inputs;
  std::string units = "value";  // "value" (frames as stored, perhaps less the dark) or "value_per_us" (merged)
  nlohmann::json radiometry;    // for the rectified set's manifest; null when the frames are used as stored
  long brackets = 0;            // inputs made from more than one exposure
  long dark_frames = 0;         // dark frames in the session (used or not)
  std::map<std::string, SensorNoise> noise;  // per camera, for merged sessions
};

// Throws btfkit::Error before any work for a session that cannot be merged: two frames of one view
// and LED at the same exposure, a lit frame whose view has dark frames but none at its exposure,
// a noise fit that fails for every bracket of a camera (then give gain and read noise).
// A session of single exposures without dark frames (and black level 0) gives the plain inputs of
// rectify::inputs_from_session, unchanged. The inputs read `session` when prepared: it must
// outlive them.
SessionInputs session_inputs(const Session& session, const SessionMergeOptions& options = {});

}  // namespace btfkit::calibration
