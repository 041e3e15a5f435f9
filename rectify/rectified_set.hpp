#pragma once
// The rectified set (docs/formats.md): what `btfkit rectify` writes and `btfkit build` reads.
//   RECT_DIR/manifest.json   source, board, texture frame, camera, options (written once)
//   RECT_DIR/records.jsonl   one record per input image, accepted or rejected, append-only
//   RECT_DIR/textures/       rectified textures (EXR float by default)
//   RECT_DIR/masks/          validity masks, 8-bit PNG, 255 = valid
// Written like a session: each texture and mask is durable before its record is appended, so a
// re-run can trust every record and skip what is done.
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "core/board.hpp"
#include "core/camera_model.hpp"
#include "core/image.hpp"
#include "core/texture_frame.hpp"
#include "rectify/rectify_image.hpp"

namespace btfkit {
class JsonlAppender;
}

namespace btfkit::rectify {

// An image the source holds, as rectify found it: what a complete set has a record of.
struct PlannedImage {
  long index = 0;
  std::optional<int> view, light;
  std::optional<double> turntable_deg;
  bool operator==(const PlannedImage&) const = default;
};

struct RectifiedSetHeader {
  std::string source_kind;  // "session" or "images"
  std::string source;       // the session directory or the image directory / pattern, as given
  Board board;
  TextureFrame texture;
  // The lens model of each camera, by id (COLMAP's habit: records name their camera). Empty: no
  // model known (plain photos without --camera; no distortion assumed, no pose measured).
  std::map<std::string, CameraModel> cameras;
  // Where the models came from: "session" (each camera's own), "file" (one --camera model for
  // every camera) or "none".
  std::string camera_source = "none";
  std::string texture_format = "exr";  // exr, png (16-bit), tiff (16-bit)
  // What a texture value is (docs/radiometry.md): "value" (as the photos stored it: linear, 1 =
  // full scale, at the photo's exposure), "value_per_us" (an HDR merge of a bracket: value per
  // microsecond of exposure) or "reflectance" (divided by the white reference: 1 = a perfect
  // white diffuser).
  std::string units = "value";
  // How the photos were made radiometric: dark frames, the HDR merge and its noise model per
  // camera, the radiometric calibration (null: nothing was done, the photos as stored).
  nlohmann::json radiometry;
  nlohmann::json options = nlohmann::json::object();  // the rectification settings used
  std::string created_utc;
  // Every image of the source (updated when a re-run finds more, as a session still being
  // captured has). None: a set written before 2026-12-17, which did not say.
  std::optional<std::vector<PlannedImage>> planned;

  const CameraModel* camera_of(const std::string& id) const;  // null when it has no model
};

// What the session's record says about an image (all empty for plain photos).
struct FrameContext {
  std::optional<int> view, light;
  std::optional<Eigen::Vector3d> view_dir, light_dir;
  std::optional<double> exposure_us, gain;
  std::optional<Eigen::Vector3d> light_pos_mm;  // sample frame (turntable applied)
  std::optional<double> turntable_deg;
};

struct RectifiedRecord {
  long index = 0;              // session frame index, or position in the sorted image list
  std::string source;          // the input image (relative to the session for sessions)
  std::string camera;          // the camera that took it (an id of the header's cameras); empty: unknown
  bool accepted = false;
  std::string reason;          // why rejected; empty when accepted
  std::string texture, mask;   // relative to RECT_DIR; empty when rejected
  ImageQuality quality;
  Eigen::Matrix3d homography = Eigen::Matrix3d::Identity();  // board mm -> undistorted px
  // The measured board pose (sample frame -> camera), from the homography and the camera model;
  // none without a model or a fitted homography.
  std::optional<CameraPose> pose;
  double pose_rms_px = 0;  // corner RMS of the pose fit (distorted px); above rms_px when the model is off
  FrameContext context;  // from the session, when known (context.view_dir is the nominal direction)
  nlohmann::json truth;  // errors against ground truth, for simulated sessions (else null)
  // Why the comparison with the ground truth failed (truth is then null); the verdict and the
  // texture stand. Empty when it did not fail (or there was no truth).
  std::string truth_error;
  // A merged bracket: the frames it was made from ([{frame, file, exposure_us, dark: [files]}]),
  // and the merge's counts (saturated, masked). Null for an image rectified as it was stored.
  nlohmann::json sources, hdr;
  // How the stored image was decoded (core/image.hpp): its curve ("srgb", "linear", "gamma:1.8")
  // and the words for people ("sRGB (8-bit, nothing declared)"). Empty for a merged bracket.
  std::string transfer, decoded;
  // "view": warped with its view's homography (batch.hpp); "frame": with its own. With a view:
  // how many frames the view was fitted to, how far the frame's own homography is from it
  // (none when it had none), and why its own measurement failed (empty when it did not).
  std::string registration = "frame";
  long view_frames = 0;
  std::optional<double> frame_deviation_px;
  std::string frame_reason;
  double seconds = 0;    // time to rectify (decode excluded)

  // From the sample centre to the measured camera centre; none without a pose.
  std::optional<Eigen::Vector3d> measured_view_dir() const;
  // The measured direction, or else the nominal one (or none).
  std::optional<Eigen::Vector3d> view_dir() const;
  // Angle between the measured and the nominal direction, degrees, when both are known.
  std::optional<double> view_deviation_deg() const;
};

void to_json(nlohmann::json& j, const RectifiedSetHeader& h);
void from_json(const nlohmann::json& j, RectifiedSetHeader& h);
void to_json(nlohmann::json& j, const RectifiedRecord& r);
void from_json(const nlohmann::json& j, RectifiedRecord& r);

class RectifiedSetWriter {
 public:
  // Creates RECT_DIR, or continues one made with the same header (source, board, texture frame,
  // camera, format); a different one is an error unless `force`, which starts it anew.
  RectifiedSetWriter(const std::filesystem::path& dir, RectifiedSetHeader header, bool force);
  ~RectifiedSetWriter();
  // Indices already recorded (skipped on a re-run) and their records.
  const std::vector<RectifiedRecord>& existing() const { return existing_; }
  bool done(long index) const { return done_.count(index) > 0; }
  // Stores texture and mask (for an accepted image) crash-safely, then appends the record.
  // Thread-safe.
  RectifiedRecord write(RectifiedRecord record, const Image* texture, const Image* mask);
  const std::filesystem::path& dir() const { return dir_; }

 private:
  std::filesystem::path dir_;
  RectifiedSetHeader header_;
  std::vector<RectifiedRecord> existing_;
  std::set<long> done_;
  std::unique_ptr<JsonlAppender> records_;
};

struct RectifiedSet {
  std::filesystem::path dir;
  RectifiedSetHeader header;
  std::vector<RectifiedRecord> records;  // in the order written
};

// The planned images without a record (a rectify that was stopped), in index order; none when
// the set does not list its plan.
std::optional<std::vector<PlannedImage>> missing_images(const RectifiedSet& set);
// "views 3, 4 and 7; lights 0-11" for people: the views and lights that `missing` touch.
std::string describe_missing(const std::vector<PlannedImage>& missing);

// Reads and validates; with check_files, every accepted record's texture and mask must exist.
// Reads version 1 sets (one "camera" for all images) too: that model becomes camera "camera" and
// their records name it; their "view_dir" is the nominal direction and they have no pose.
RectifiedSet read_rectified_set(const std::filesystem::path& dir, bool check_files = true);

}  // namespace btfkit::rectify
