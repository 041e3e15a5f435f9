#include "truth/ground_truth.hpp"

#include "core/atomic_file.hpp"
#include "core/error.hpp"
#include "core/image.hpp"
#include "core/json_io.hpp"
#include "core/jsonl_appender.hpp"

namespace btfkit::truth {
namespace fs = std::filesystem;

namespace {
nlohmann::json points_json(const std::vector<std::optional<Eigen::Vector2d>>& points) {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& p : points) a.push_back(p ? nlohmann::json{p->x(), p->y()} : nlohmann::json(nullptr));
  return a;
}

std::vector<std::optional<Eigen::Vector2d>> points_field(const nlohmann::json& j, const char* key, const std::string& ctx) {
  std::vector<std::optional<Eigen::Vector2d>> out;
  const auto it = j.find(key);
  if (it == j.end()) return out;
  if (!it->is_array()) throw Error(ctx + ": field '" + key + "' must be an array");
  for (const auto& p : *it) {
    if (p.is_null()) {
      out.emplace_back();
      continue;
    }
    if (!(p.is_array() && p.size() == 2 && p[0].is_number() && p[1].is_number()))
      throw Error(ctx + ": field '" + key + "': each entry must be [x, y] or null");
    out.emplace_back(Eigen::Vector2d(p[0].get<double>(), p[1].get<double>()));
  }
  return out;
}
}  // namespace

void to_json(nlohmann::json& j, const TruthHeader& h) {
  j = {{"format", "btfkit-truth"}, {"version", 1},       {"texture_frame", h.texture},
       {"camera", h.camera},       {"material", h.material}, {"texture_units", "normalised digital value, linear"},
       {"extra", h.extra}};
  if (!h.cameras.empty()) j["cameras"] = h.cameras;
}

const CameraModel& TruthHeader::camera_of(const std::string& id) const {
  const auto it = cameras.find(id);
  return it == cameras.end() ? camera : it->second;
}

void from_json(const nlohmann::json& j, TruthHeader& h) {
  const std::string ctx = "truth";
  if (json_field<std::string>(j, "format", ctx) != "btfkit-truth")
    throw Error("truth: 'format' is not \"btfkit-truth\"");
  if (json_field<int>(j, "version", ctx) != 1) throw Error("truth: unsupported version");
  h.texture = json_field<TextureFrame>(j, "texture_frame", ctx);
  h.camera = json_field<CameraModel>(j, "camera", ctx);
  h.material = json_field<std::string>(j, "material", ctx);
  h.extra = json_field_or<nlohmann::json>(j, "extra", nlohmann::json::object(), ctx);
  h.cameras = json_field_or<std::map<std::string, CameraModel>>(j, "cameras", {}, ctx);
}

void to_json(nlohmann::json& j, const FrameTruth& t) {
  j = {{"frame", t.frame},
       {"homography", json_mat3(t.homography)},
       {"pose", t.pose},
       {"camera_centre_mm", json_vec3(t.pose.centre())},
       {"light_pos_mm", json_vec3(t.light_pos_mm)},
       {"light_dir", json_vec3(t.light_dir)},
       {"view_dir", json_vec3(t.view_dir)},
       {"texture", t.texture_file}};
  if (!t.white_file.empty()) j["white"] = t.white_file;
  if (!t.highlights_px.empty()) j["highlights_px"] = points_json(t.highlights_px);
  if (!t.sphere_centres_px.empty()) j["sphere_centres_px"] = points_json(t.sphere_centres_px);
}

void from_json(const nlohmann::json& j, FrameTruth& t) {
  const std::string ctx = "truth record";
  t.frame = json_field<long>(j, "frame", ctx);
  auto h = json_field<std::array<std::array<double, 3>, 3>>(j, "homography", ctx);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) t.homography(r, c) = h[r][c];
  t.pose = json_field<CameraPose>(j, "pose", ctx);
  t.light_pos_mm = json_vec3_field(j, "light_pos_mm", ctx);
  t.light_dir = json_vec3_field(j, "light_dir", ctx);
  t.view_dir = json_vec3_field(j, "view_dir", ctx);
  t.texture_file = json_field<std::string>(j, "texture", ctx);
  t.white_file = json_field_or<std::string>(j, "white", "", ctx);
  t.highlights_px = points_field(j, "highlights_px", ctx);
  t.sphere_centres_px = points_field(j, "sphere_centres_px", ctx);
}

TruthWriter::TruthWriter(const fs::path& session_dir, const TruthHeader& header, bool resume)
    : dir_(session_dir / "truth") {
  std::error_code ec;
  fs::create_directories(dir_ / "textures", ec);
  if (ec) throw FileError(dir_, "cannot create directory: " + ec.message());
  if (resume && fs::exists(dir_ / "truth.json"))
    drop_truncated_last_line(dir_ / "frames.jsonl");
  else
    write_json_file(dir_ / "truth.json", nlohmann::json(header));
  records_ = std::make_unique<JsonlAppender>(dir_ / "frames.jsonl");
}

TruthWriter::~TruthWriter() = default;

void TruthWriter::write(FrameTruth truth, const Image& ideal_texture, const Image* white_texture) {
  auto name_of = [&](const char* folder) {
    char name[48];
    std::snprintf(name, sizeof name, "%s/%06ld.exr", folder, truth.frame);
    return std::string(name);
  };
  if (truth.texture_file.empty()) truth.texture_file = name_of("textures");
  ImageWriteOptions exr;
  exr.depth = PixelDepth::Float;
  write_atomically(dir_ / truth.texture_file,
                   [&](const fs::path& tmp) { save_image(ideal_texture, tmp, exr); });
  if (white_texture) {
    if (truth.white_file.empty()) truth.white_file = name_of("white");
    std::error_code ec;
    fs::create_directories((dir_ / truth.white_file).parent_path(), ec);
    if (ec) throw FileError(dir_ / truth.white_file, "cannot create directory: " + ec.message());
    write_atomically(dir_ / truth.white_file, [&](const fs::path& tmp) { save_image(*white_texture, tmp, exr); });
  } else {
    truth.white_file.clear();
  }
  records_->append(nlohmann::json(truth));
}

const FrameTruth& GroundTruth::frame(long index) const {
  auto it = frames.find(index);
  if (it == frames.end()) throw Error("ground truth: no record for frame " + std::to_string(index));
  return it->second;
}

GroundTruth read_ground_truth(const fs::path& session_dir) {
  GroundTruth g;
  g.dir = session_dir / "truth";
  const fs::path header = g.dir / "truth.json";
  g.header = read_json_file_as<TruthHeader>(header);
  for_each_jsonl_record(g.dir / "frames.jsonl", [&](long, const nlohmann::json& j) {
    FrameTruth t = j.get<FrameTruth>();
    g.frames[t.frame] = t;
  });
  return g;
}

}  // namespace btfkit::truth
