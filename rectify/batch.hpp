#pragma once
// Rectifying many images: a session's frames or a folder of photos, in parallel, with progress,
// skipping what an earlier run finished, recording every image (rejected ones with the reason).
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/progress.hpp"
#include "core/radiometry_model.hpp"
#include "core/session.hpp"
#include "rectify/rectified_set.hpp"
#include "truth/ground_truth.hpp"

namespace btfkit::rectify {

// A photo made from more than one stored image (calibration/session_brackets.hpp: a merged
// bracket, a dark-subtracted frame).
struct PreparedPhoto {
  Image photo;
  Image valid;          // 1 channel, 0 = no usable value (clipped in every exposure); empty: judge by value
  nlohmann::json hdr;   // what the preparation found (saturated and masked pixels), for the record
};

struct BatchInput {
  long index = 0;
  std::filesystem::path path;
  std::string source;  // as recorded: relative to the session, or the path found
  // The camera that took it (session: the frame record's id). Empty: the set's only camera, if it
  // has exactly one model, else none.
  std::string camera;
  ImageLoadOptions load;
  FrameContext context;
  // Makes the photo when it is not the one stored image at `path`; empty: load_image(path, load).
  std::function<PreparedPhoto()> prepare;
  nlohmann::json sources;  // the images `prepare` reads, for the record (null: `source` alone)
  // Multiplies the texture before it is compared with the ideal texture of frame `index` (a merged
  // bracket is radiance per microsecond; the truth's ideal is at that frame's exposure).
  double truth_scale = 1;
};

// Every lit frame of a session, one input each (directions, exposure and transfer curve from its
// records). Dark frames (light -1) are not photos of the board and are left out; a session with
// exposure brackets or dark frames to subtract needs calibration::session_inputs instead.
std::vector<BatchInput> inputs_from_session(const Session& session);
// The record fields of a frame that an input carries.
FrameContext frame_context(const FrameRecord& record);
// A directory (its image files: .png .jpg .jpeg .tif .tiff .exr), or a pattern whose file-name
// part has * or ?, sorted by name. Throws btfkit::Error if nothing matches.
std::vector<BatchInput> inputs_from_images(const std::string& dir_or_glob);

// The lens models of a set made from a session: each camera's own model from session.json, by id,
// or `shared` for every camera (a --camera file: one model for the whole rig, as before each
// camera had its own).
std::map<std::string, CameraModel> session_camera_models(const SessionHeader& header,
                                                         const std::optional<CameraModel>& shared = std::nullopt);

struct BatchOptions {
  int threads = 0;  // 0: all cores. Images run in parallel; a lone image uses them inside.
  // Inputs with a view (a session's frames) are registered once per view: measured, then all
  // warped with the view's homography (rectify/view_registration.hpp). true: each on its own.
  bool per_frame = false;
  // A frame whose own homography is further than this from its view's (the largest displacement
  // over the sample's corners, undistorted px) is flagged: the camera or the sample moved.
  double max_frame_deviation_px = 0.5;
  bool force = false;  // start RECT_DIR anew instead of continuing it
  // A measured view direction further than this from the nominal one (the session's) is flagged
  // in the summary (a camera that was bumped, or a wrong rig file); never a rejection.
  double max_view_deviation_deg = 2;
  // Set: every texture is divided by the white of this radiometric calibration (reflectance;
  // rectify/reflectance.hpp). The header's units should then say "reflectance".
  const RadiometryModel* radiometry = nullptr;
  ProgressOptions progress;
};

struct BatchSummary {
  long total = 0, skipped = 0, accepted = 0, rejected = 0;
  double seconds = 0;
  StageTimes stage_seconds;               // summed over the images processed now
  std::vector<RectifiedRecord> records;   // all, including those of earlier runs
  long measured_poses = 0;                // records with a measured pose
  std::vector<long> view_deviating;       // indices of records beyond max_view_deviation_deg
  long registered_by_view = 0;            // records warped with their view's homography
  long rescued = 0;                       // of those, accepted although their own measurement failed
  std::vector<long> off_their_view;       // indices beyond max_frame_deviation_px
};

// `truth`, when given (a simulated session), adds errors against it to each record (using the
// true model of each frame's camera). Throws btfkit::Error before any work when an input names a
// camera the header has no model for (while it has models for others), or one that the
// radiometric calibration cannot normalise.
BatchSummary rectify_batch(const std::vector<BatchInput>& inputs, RectifiedSetHeader header,
                           const std::filesystem::path& out_dir, const RectifyOptions& options,
                           const BatchOptions& batch, const truth::GroundTruth* truth = nullptr);

}  // namespace btfkit::rectify
