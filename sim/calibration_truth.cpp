#include "sim/calibration_truth.hpp"

#include <array>

#include "core/error.hpp"
#include "core/json_io.hpp"

namespace btfkit::sim {
namespace fs = std::filesystem;

namespace {
constexpr const char* kFormat = "btfkit-calibration-truth";
}

Eigen::Vector2d CalibrationTruth::distorted_pixel(std::size_t photo, const Eigen::Vector2d& board_mm) const {
  const CameraPose& pose = photos.at(photo).pose;
  return camera.project(pose.R * Eigen::Vector3d(board_mm.x(), board_mm.y(), 0) + pose.t);
}

void to_json(nlohmann::json& j, const CalibrationTruth& t) {
  nlohmann::json photos = nlohmann::json::array();
  for (const auto& p : t.photos) photos.push_back({{"file", p.file}, {"pose", p.pose}, {"homography", json_mat3(p.homography)}});
  j = {{"format", kFormat},
       {"version", 1},
       {"camera", t.camera},
       {"image", {{"bit_depth", t.bit_depth}, {"transfer", t.transfer == Transfer::SRGB ? "srgb" : "linear"}, {"channels", 3}}},
       {"generator", t.generator},
       {"photos", photos}};
}

void from_json(const nlohmann::json& j, CalibrationTruth& t) {
  const std::string ctx = "calibration truth";
  if (json_field<std::string>(j, "format", ctx) != kFormat)
    throw Error(ctx + ": 'format' is not \"" + std::string(kFormat) + "\"");
  if (json_field<int>(j, "version", ctx) != 1) throw Error(ctx + ": unsupported version");
  t.camera = json_field<CameraModel>(j, "camera", ctx);
  const auto image = json_field<nlohmann::json>(j, "image", ctx);
  t.bit_depth = json_field<int>(image, "bit_depth", ctx + ": image");
  if (t.bit_depth != 8 && t.bit_depth != 16) throw Error(ctx + ": image: bit_depth must be 8 or 16");
  const auto transfer = json_field<std::string>(image, "transfer", ctx + ": image");
  if (transfer != "linear" && transfer != "srgb") throw Error(ctx + ": image: transfer must be \"linear\" or \"srgb\"");
  t.transfer = transfer == "srgb" ? Transfer::SRGB : Transfer::Linear;
  t.generator = json_field_or<nlohmann::json>(j, "generator", nlohmann::json::object(), ctx);
  const auto photos = json_field<nlohmann::json>(j, "photos", ctx);
  if (!photos.is_array()) throw Error(ctx + ": 'photos' must be an array");
  t.photos.clear();
  for (size_t i = 0; i < photos.size(); ++i) {
    const std::string where = ctx + ": photos[" + std::to_string(i) + "]";
    CalibrationPhotoTruth p;
    p.file = json_field<std::string>(photos[i], "file", where);
    if (p.file.empty() || fs::path(p.file).is_absolute() || p.file.find("..") != std::string::npos)
      throw Error(where + ": 'file' must be a relative path inside the capture folder");
    p.pose = json_field<CameraPose>(photos[i], "pose", where);
    const auto h = json_field<std::array<std::array<double, 3>, 3>>(photos[i], "homography", where);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) p.homography(r, c) = h[size_t(r)][size_t(c)];
    if (!p.homography.allFinite()) throw Error(where + ": 'homography' is not finite");
    t.photos.push_back(std::move(p));
  }
}

CalibrationTruth read_calibration_truth(const fs::path& dir) {
  const fs::path path = dir / "truth.json";
  if (!fs::exists(path)) throw FileError(path, "missing: not a finished calibration capture");
  CalibrationTruth t = read_json_file_as<CalibrationTruth>(path);
  t.dir = dir;
  t.board = load_board(dir / "board.json");
  return t;
}

}  // namespace btfkit::sim
