#pragma once
// Ground truth beside a simulated session, in SESSION/truth/ (docs/formats.md):
//   truth.json      texture frame, true camera model, material, units of the ideal textures
//   frames.jsonl    one record per frame (same `frame` index as the journal)
//   textures/       the ideal rectified texture of each frame, linear float EXR
//   white/          optional: the ideal texture of a perfect white diffuser in the same frame
//                   (same light, view, exposure, vignetting), so reflectance = texture / white
// A hardware session has no truth/; everything else about the two is the same.
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "core/camera_model.hpp"
#include "core/image.hpp"
#include "core/texture_frame.hpp"

namespace btfkit {
class JsonlAppender;
}

namespace btfkit::truth {

struct TruthHeader {
  TextureFrame texture;   // frame of the ideal textures
  CameraModel camera;     // the true intrinsics and distortion (of the first camera)
  std::map<std::string, CameraModel> cameras;  // each camera's, by id, when they differ (else empty)
  std::string material;   // built-in material name
  // Ideal textures are in the units of the stored frames (normalised digital value, linear, 1 =
  // full scale) before noise, clipping and quantisation.
  nlohmann::json extra = nlohmann::json::object();
  // The true model of camera `id`: its own, or the shared one.
  const CameraModel& camera_of(const std::string& id) const;
};

struct FrameTruth {
  long frame = 0;
  // Sample plane (x, y in mm, z = 0) -> undistorted pixel (pixel-centre convention), H(2,2) = 1.
  Eigen::Matrix3d homography = Eigen::Matrix3d::Identity();
  CameraPose pose;                      // true pose, sample frame -> camera
  Eigen::Vector3d light_pos_mm{0, 0, 0};  // sample frame
  Eigen::Vector3d light_dir{0, 0, 1};   // sample centre -> light, unit
  Eigen::Vector3d view_dir{0, 0, 1};    // sample centre -> camera centre, unit
  std::string texture_file;             // relative to truth/, "textures/000123.exr"
  // Relative to truth/, "white/000123.exr"; empty: no white reference for this frame (older
  // truth files have none; the record holds the key only when it is set).
  std::string white_file;
  // With mirror spheres in the scene (sim `spheres`), one entry per sphere, else empty (and absent
  // from the record, so older truth files read): the image position (distorted, pixel-centre
  // convention) of the sphere's highlight of the lit LED, and of the sphere's centre. Empty
  // optional (null in the record): not visible (occluded, behind the sphere, off the image, or a
  // dark frame's highlight).
  std::vector<std::optional<Eigen::Vector2d>> highlights_px;
  std::vector<std::optional<Eigen::Vector2d>> sphere_centres_px;
};

void to_json(nlohmann::json& j, const TruthHeader& h);
void from_json(const nlohmann::json& j, TruthHeader& h);
void to_json(nlohmann::json& j, const FrameTruth& t);
void from_json(const nlohmann::json& j, FrameTruth& t);

// Writes truth/ of a session. Thread-safe like SessionWriter.
class TruthWriter {
 public:
  // `resume`: keep what truth/ holds and append (a truncated last record is cut off).
  TruthWriter(const std::filesystem::path& session_dir, const TruthHeader& header, bool resume = false);
  ~TruthWriter();
  TruthWriter(const TruthWriter&) = delete;
  TruthWriter& operator=(const TruthWriter&) = delete;
  // Stores the ideal texture (as float EXR) crash-safely, and the white reference when given (its
  // file named in white_file), then appends the record: a record never names a missing file.
  void write(FrameTruth truth, const Image& ideal_texture, const Image* white_texture = nullptr);

 private:
  std::filesystem::path dir_;
  std::unique_ptr<JsonlAppender> records_;
};

struct GroundTruth {
  std::filesystem::path dir;  // SESSION/truth
  TruthHeader header;
  std::map<long, FrameTruth> frames;
  const FrameTruth& frame(long index) const;  // throws Error if absent
};

// Reads SESSION/truth; FileError naming the file and line on bad input. A resumed session may
// record a frame twice (its truth was stored, its frame was not, and it was taken again): the
// last record wins.
GroundTruth read_ground_truth(const std::filesystem::path& session_dir);

}  // namespace btfkit::truth
