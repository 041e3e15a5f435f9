#include "rectify/rectified_set.hpp"

#include <algorithm>

#include "core/atomic_file.hpp"
#include "core/error.hpp"
#include "core/json_io.hpp"
#include "core/jsonl_appender.hpp"
#include "core/output_paths.hpp"
#include "core/session.hpp"
#include "rectify/pose.hpp"

namespace btfkit::rectify {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {
constexpr const char* kManifest = "manifest.json";
constexpr const char* kRecords = "records.jsonl";

// What must match for a re-run to continue a directory.
json identity(const RectifiedSetHeader& h) {
  json j = h;
  j.erase("created_utc");
  j.erase("options");
  j.erase("camera_source");  // the models themselves are compared
  j.erase("planned");        // grows while a session is being captured
  return j;
}

template <typename T>
json optional_json(const std::optional<T>& v) {
  return v ? json(*v) : json(nullptr);
}
}  // namespace

const CameraModel* RectifiedSetHeader::camera_of(const std::string& id) const {
  const auto it = cameras.find(id);
  return it == cameras.end() ? nullptr : &it->second;
}

std::optional<Eigen::Vector3d> RectifiedRecord::measured_view_dir() const {
  if (!pose) return std::nullopt;
  return view_direction(*pose);
}

std::optional<Eigen::Vector3d> RectifiedRecord::view_dir() const {
  if (pose) return measured_view_dir();
  return context.view_dir;
}

std::optional<double> RectifiedRecord::view_deviation_deg() const {
  if (!pose || !context.view_dir) return std::nullopt;
  return angle_deg(*measured_view_dir(), *context.view_dir);
}

void to_json(json& j, const RectifiedSetHeader& h) {
  j = {{"format", "btfkit-rectified"}, {"version", 2},
       {"source_kind", h.source_kind},  {"source", h.source},
       {"board", h.board},              {"texture_frame", h.texture},
       {"cameras", h.cameras},          {"camera_source", h.camera_source},
       {"texture_format", h.texture_format},
       {"units", h.units},              {"radiometry", h.radiometry},
       {"options", h.options},          {"created_utc", h.created_utc}};
  if (h.planned) {
    // Compact: [index, view, light, turntable_deg], null for what the image has not.
    json list = json::array();
    for (const PlannedImage& p : *h.planned)
      list.push_back({p.index, optional_json(p.view), optional_json(p.light), optional_json(p.turntable_deg)});
    j["planned"] = list;
  }
}

void from_json(const json& j, RectifiedSetHeader& h) {
  const std::string ctx = "rectified set";
  if (json_field<std::string>(j, "format", ctx) != "btfkit-rectified")
    throw Error("rectified set: 'format' is not \"btfkit-rectified\"");
  const int version = json_field<int>(j, "version", ctx);
  if (version != 1 && version != 2)
    throw Error("rectified set: unsupported version " + std::to_string(version) + " (this btfkit reads 1 and 2)");
  h.source_kind = json_field<std::string>(j, "source_kind", ctx);
  h.source = json_field<std::string>(j, "source", ctx);
  h.board = json_field<Board>(j, "board", ctx);
  h.texture = json_field<TextureFrame>(j, "texture_frame", ctx);
  h.cameras.clear();
  if (version == 1) {  // one model (or none) for every image
    const json cam = json_field_or<json>(j, "camera", nullptr, ctx);
    if (!cam.is_null()) h.cameras["camera"] = json_field<CameraModel>(j, "camera", ctx);
    h.camera_source = cam.is_null() ? "none" : "single";
  } else {
    h.cameras = json_field<std::map<std::string, CameraModel>>(j, "cameras", ctx);
    h.camera_source = json_field_or<std::string>(j, "camera_source", "session", ctx);
  }
  h.texture_format = json_field<std::string>(j, "texture_format", ctx);
  h.units = json_field_or<std::string>(j, "units", "value", ctx);
  if (h.units != "value" && h.units != "value_per_us" && h.units != "reflectance")
    throw Error("rectified set: 'units' must be \"value\", \"value_per_us\" or \"reflectance\", not \"" + h.units + "\"");
  h.radiometry = json_field_or<json>(j, "radiometry", nullptr, ctx);
  h.options = json_field_or<json>(j, "options", json::object(), ctx);
  h.created_utc = json_field_or<std::string>(j, "created_utc", "", ctx);
  h.planned.reset();
  if (const json list = json_field_or<json>(j, "planned", nullptr, ctx); !list.is_null()) {
    if (!list.is_array()) throw Error(ctx + ": 'planned' must be a list");
    h.planned.emplace();
    for (const json& e : list) {
      const std::string what = ctx + ": a planned image";
      if (!e.is_array() || e.size() != 4) throw Error(what + " must be [index, view, light, turntable_deg]");
      PlannedImage p;
      p.index = long(json_whole_number(e[0], kMaxFrameIndex, what + "'s index"));
      if (!e[1].is_null()) p.view = int(json_whole_number(e[1], kMaxDirectionIndex, what + "'s view"));
      if (!e[2].is_null()) p.light = int(json_whole_number(e[2], kMaxDirectionIndex, what + "'s light"));
      if (!e[3].is_null()) {
        if (!e[3].is_number() || !std::isfinite(e[3].get<double>())) throw Error(what + "'s turntable_deg must be a number");
        p.turntable_deg = e[3].get<double>();
      }
      h.planned->push_back(p);
    }
  }
}

void to_json(json& j, const RectifiedRecord& r) {
  const ImageQuality& q = r.quality;
  json rejected = json::array();
  for (const auto& t : q.rejected_tags) rejected.push_back({{"id", t.id}, {"why", t.why}});
  const auto measured = r.measured_view_dir();
  const auto deviation = r.view_deviation_deg();
  j = {{"index", r.index},
       {"source", r.source},
       {"camera", r.camera.empty() ? json(nullptr) : json(r.camera)},
       {"verdict", r.accepted ? "accepted" : "rejected"},
       {"reason", r.reason},
       {"texture", r.texture},
       {"mask", r.mask},
       {"tags_detected", q.tags_detected},
       {"tags_used", q.tags_used},
       {"rejected_tags", rejected},
       {"refinement", q.refinement.empty() ? json(nullptr) : json(q.refinement)},
       {"rms_dlt_px", q.rms_dlt_px},
       {"rms_px", q.rms_px},
       {"edge_shift_px", q.edge_shift_px},
       {"edge_shift_range_px", q.edge_shift_range_px},
       {"condition", q.condition},
       {"coverage", q.coverage},
       {"valid_fraction", q.valid_fraction},
       {"clipped_texels", q.clipped_texels},
       {"homography", json_mat3(r.homography)},
       {"pose", r.pose ? json(*r.pose) : json(nullptr)},
       {"pose_rms_px", r.pose ? json(r.pose_rms_px) : json(nullptr)},
       {"view", optional_json(r.context.view)},
       {"light", optional_json(r.context.light)},
       {"view_dir", r.view_dir() ? json_vec3(*r.view_dir()) : json(nullptr)},
       {"view_dir_source", measured ? json("measured") : r.context.view_dir ? json("nominal") : json(nullptr)},
       {"view_dir_nominal", r.context.view_dir ? json_vec3(*r.context.view_dir) : json(nullptr)},
       {"view_deviation_deg", optional_json(deviation)},
       {"light_dir", r.context.light_dir ? json_vec3(*r.context.light_dir) : json(nullptr)},
       {"exposure_us", optional_json(r.context.exposure_us)},
       {"gain", optional_json(r.context.gain)},
       {"light_pos_mm", r.context.light_pos_mm ? json_vec3(*r.context.light_pos_mm) : json(nullptr)},
       {"turntable_deg", optional_json(r.context.turntable_deg)},
       {"sources", r.sources},
       {"hdr", r.hdr},
       {"transfer", r.transfer.empty() ? json(nullptr) : json(r.transfer)},
       {"decoded", r.decoded.empty() ? json(nullptr) : json(r.decoded)},
       {"registration", r.registration},
       {"view_frames", r.registration == "view" ? json(r.view_frames) : json(nullptr)},
       {"frame_deviation_px", optional_json(r.frame_deviation_px)},
       {"frame_reason", r.frame_reason.empty() ? json(nullptr) : json(r.frame_reason)},
       {"truth", r.truth},
       {"truth_error", r.truth_error.empty() ? json(nullptr) : json(r.truth_error)},
       {"seconds", r.seconds}};
}

void from_json(const json& j, RectifiedRecord& r) {
  const std::string ctx = "rectified record";
  r.index = long(json_whole_field(j, "index", kMaxFrameIndex, ctx));
  r.source = json_field<std::string>(j, "source", ctx);
  const json cam = json_field_or<json>(j, "camera", nullptr, ctx);
  r.camera = cam.is_null() ? "" : json_field<std::string>(j, "camera", ctx);
  const std::string verdict = json_field<std::string>(j, "verdict", ctx);
  if (verdict != "accepted" && verdict != "rejected")
    throw Error(ctx + ": 'verdict' must be \"accepted\" or \"rejected\"");
  r.accepted = verdict == "accepted";
  r.reason = json_field<std::string>(j, "reason", ctx);
  r.texture = json_field<std::string>(j, "texture", ctx);
  r.mask = json_field<std::string>(j, "mask", ctx);
  if (r.accepted && (r.texture.empty() || r.mask.empty()))
    throw Error(ctx + ": an accepted record needs 'texture' and 'mask'");
  for (const std::string* f : {&r.texture, &r.mask})
    if (!f->empty() && (fs::path(*f).is_absolute() || f->find("..") != std::string::npos))
      throw Error(ctx + ": '" + *f + "' must be a relative path inside the set");
  ImageQuality& q = r.quality;
  q.accepted = r.accepted;
  q.reason = r.reason;
  q.tags_detected = json_field<int>(j, "tags_detected", ctx);
  q.tags_used = json_field<int>(j, "tags_used", ctx);
  for (const auto& t : json_field<json>(j, "rejected_tags", ctx))
    q.rejected_tags.push_back({json_field<int>(t, "id", ctx), json_field<std::string>(t, "why", ctx)});
  // Absent before 2026-12-25 (null: no homography fitted).
  const json refinement = json_field_or<json>(j, "refinement", nullptr, ctx);
  q.refinement = refinement.is_string() ? refinement.get<std::string>() : "";
  q.rms_dlt_px = json_field<double>(j, "rms_dlt_px", ctx);
  q.rms_px = json_field<double>(j, "rms_px", ctx);
  // Absent before 2026-12-17.
  q.edge_shift_px = json_field_or<double>(j, "edge_shift_px", 0.0, ctx);
  q.edge_shift_range_px = json_field_or<std::array<double, 2>>(j, "edge_shift_range_px", {0.0, 0.0}, ctx);
  q.condition = json_field<double>(j, "condition", ctx);
  q.coverage = json_field<double>(j, "coverage", ctx);
  q.valid_fraction = json_field<double>(j, "valid_fraction", ctx);
  q.clipped_texels = json_field<long>(j, "clipped_texels", ctx);
  const auto h = json_field<std::array<std::array<double, 3>, 3>>(j, "homography", ctx);
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) r.homography(a, b) = h[size_t(a)][size_t(b)];
  auto opt_int = [&](const char* k) {
    return j.contains(k) && !j[k].is_null() ? std::optional<int>(int(json_whole_field(j, k, kMaxDirectionIndex, ctx)))
                                            : std::nullopt;
  };
  auto opt_double = [&](const char* k) {
    return j.contains(k) && !j[k].is_null() ? std::optional<double>(json_field<double>(j, k, ctx)) : std::nullopt;
  };
  auto opt_vec = [&](const char* k) {
    return j.contains(k) && !j[k].is_null() ? std::optional<Eigen::Vector3d>(json_vec3_field(j, k, ctx)) : std::nullopt;
  };
  // Since version 2, "view_dir" is the measured direction when there is a pose and the session's
  // is "view_dir_nominal"; before, "view_dir" was the session's.
  const bool has_nominal_field = j.contains("view_dir_nominal");
  r.context = {opt_int("view"), opt_int("light"), opt_vec(has_nominal_field ? "view_dir_nominal" : "view_dir"),
               opt_vec("light_dir"), opt_double("exposure_us"), opt_double("gain"),
               opt_vec("light_pos_mm"), opt_double("turntable_deg")};
  r.sources = json_field_or<json>(j, "sources", nullptr, ctx);
  r.hdr = json_field_or<json>(j, "hdr", nullptr, ctx);
  const json transfer = json_field_or<json>(j, "transfer", nullptr, ctx), decoded = json_field_or<json>(j, "decoded", nullptr, ctx);
  r.transfer = transfer.is_string() ? transfer.get<std::string>() : "";
  r.decoded = decoded.is_string() ? decoded.get<std::string>() : "";
  r.registration = json_field_or<std::string>(j, "registration", "frame", ctx);
  if (r.registration != "frame" && r.registration != "view")
    throw Error(ctx + ": registration must be \"frame\" or \"view\", not \"" + r.registration + "\"");
  r.view_frames = j.contains("view_frames") && !j["view_frames"].is_null()
                      ? long(json_whole_field(j, "view_frames", kMaxFrameIndex, ctx)) : 0;
  r.frame_deviation_px = opt_double("frame_deviation_px");
  const json frame_reason = json_field_or<json>(j, "frame_reason", nullptr, ctx);
  r.frame_reason = frame_reason.is_string() ? frame_reason.get<std::string>() : "";
  const json pose = json_field_or<json>(j, "pose", nullptr, ctx);
  r.pose.reset();
  if (!pose.is_null()) {
    r.pose = json_field<CameraPose>(j, "pose", ctx);
    r.pose_rms_px = json_field_or<double>(j, "pose_rms_px", 0.0, ctx);
  }
  r.truth = json_field_or<json>(j, "truth", nullptr, ctx);
  const json truth_error = json_field_or<json>(j, "truth_error", nullptr, ctx);
  r.truth_error = truth_error.is_string() ? truth_error.get<std::string>() : "";
  r.seconds = json_field_or<double>(j, "seconds", 0.0, ctx);
}

namespace {

// A file this writer names: "<6+ digits>.<ext>" in textures/ or masks/.
bool written_by_us(const fs::path& file) {
  const std::string stem = file.stem().string();
  return stem.size() >= 6 && std::all_of(stem.begin(), stem.end(), [](char c) { return c >= '0' && c <= '9'; });
}

// Does `dir` hold anything a set would (a record list, or files in textures/ or masks/)?
bool holds_set_files(const fs::path& dir) {
  std::error_code ec;
  if (fs::exists(dir / kRecords, ec)) return true;
  for (const char* part : {"textures", "masks"})
    if (fs::is_directory(dir / part, ec) && !fs::is_empty(dir / part, ec)) return true;
  return false;
}

// --force on a set: its manifest and records, and in textures/ and masks/ only the files of
// btfkit's naming (and those folders when that empties them). Anything else stays.
void clear_set(const fs::path& dir) {
  std::error_code ec;
  for (const char* part : {"textures", "masks"}) {
    remove_stale_temporaries(dir / part);
    for (const auto& e : fs::directory_iterator(dir / part, ec))
      if (e.is_regular_file(ec) && written_by_us(e.path())) fs::remove(e.path(), ec);
    if (fs::is_directory(dir / part, ec) && fs::is_empty(dir / part, ec)) fs::remove(dir / part, ec);
  }
  for (const char* part : {kRecords, kManifest})
    if (fs::remove(dir / part, ec); ec) throw FileError(dir / part, "cannot remove: " + ec.message());
}

// The source as a place: "./s", "s" and "s/" are the same session.
json comparable(const RectifiedSetHeader& h) {
  json j = identity(h);
  j["source"] = resolved_path(h.source).string();
  return j;
}

}  // namespace

RectifiedSetWriter::RectifiedSetWriter(const fs::path& dir, RectifiedSetHeader header, bool force)
    : dir_(dir), header_(std::move(header)) {
  if (header_.created_utc.empty()) header_.created_utc = utc_timestamp();
  const fs::path manifest = dir_ / kManifest;
  const bool is_set = fs::exists(manifest);
  RectifiedSetHeader previous;
  if (is_set) {
    // Only a set's manifest lets --force clear (or a re-run continue) the directory.
    previous = read_json_file_as<RectifiedSetHeader>(manifest);
    if (!force && comparable(previous) != comparable(header_))
      throw FileError(dir_, "holds a rectified set made from another source or with other settings "
                            "(board, texture frame, camera or format); use a new --out or --force");
  } else if (holds_set_files(dir_)) {
    throw FileError(dir_, "holds records.jsonl, textures/ or masks/ but no manifest.json: not a btfkit rectified "
                          "set, so nothing there is touched" + std::string(force ? ", even with --force" : "") +
                          "; choose another --out");
  }
  if (is_set && !force) {
    // Continuing: a record torn by a crash is cut off (its image is done again), and temporaries
    // of images being written then are removed.
    drop_truncated_last_line(dir_ / kRecords);
    for (const char* part : {"textures", "masks"}) remove_stale_temporaries(dir_ / part);
    existing_ = read_rectified_set(dir_, true).records;
    for (const auto& r : existing_) done_.insert(r.index);
    if (header_.planned != previous.planned) {  // the source holds more (or says so for the first time)
      header_.created_utc = previous.created_utc;
      write_json_file(manifest, json(header_));
    }
  } else {
    if (is_set) clear_set(dir_);
    const bool created = !fs::exists(dir_);
    std::error_code ec;
    fs::create_directories(dir_ / "textures", ec);
    fs::create_directories(dir_ / "masks", ec);
    if (ec) throw FileError(dir_, "cannot create directory: " + ec.message());
    write_json_file(manifest, json(header_));
    fsync_path(dir_);
    if (created) fsync_parent_of(dir_);  // the new directory's own entry
  }
  records_ = std::make_unique<JsonlAppender>(dir_ / kRecords);
}

RectifiedSetWriter::~RectifiedSetWriter() = default;

RectifiedRecord RectifiedSetWriter::write(RectifiedRecord record, const Image* texture, const Image* mask) {
  if (record.accepted) {
    if (!texture || !mask) throw Error("rectified set: an accepted image needs a texture and a mask");
    char name[32];
    std::snprintf(name, sizeof name, "%06ld", record.index);
    record.texture = "textures/" + std::string(name) + "." + (header_.texture_format == "tiff" ? "tif" : header_.texture_format);
    record.mask = "masks/" + std::string(name) + ".png";
    ImageWriteOptions tex;
    tex.depth = header_.texture_format == "exr" ? PixelDepth::Float : PixelDepth::U16;
    tex.transfer = Transfer::Linear;
    write_atomically(dir_ / record.texture, [&](const fs::path& tmp) { save_image(*texture, tmp, tex); });
    ImageWriteOptions m;
    m.depth = PixelDepth::U8;
    m.transfer = Transfer::Linear;
    write_atomically(dir_ / record.mask, [&](const fs::path& tmp) { save_image(*mask, tmp, m); });
  }
  records_->append(json(record));
  return record;
}

std::optional<std::vector<PlannedImage>> missing_images(const RectifiedSet& set) {
  if (!set.header.planned) return std::nullopt;
  std::set<long> recorded;
  for (const auto& r : set.records) recorded.insert(r.index);
  std::vector<PlannedImage> missing;
  for (const PlannedImage& p : *set.header.planned)
    if (!recorded.count(p.index)) missing.push_back(p);
  std::sort(missing.begin(), missing.end(), [](const auto& a, const auto& b) { return a.index < b.index; });
  return missing;
}

namespace {

// "3", "3 and 4", "0-11, 14 and 20": runs of three or more consecutive numbers shortened.
std::string number_list(const std::set<int>& values) {
  std::vector<std::string> runs;
  for (auto it = values.begin(); it != values.end();) {
    int first = *it, last = *it;
    for (++it; it != values.end() && *it == last + 1; ++it) last = *it;
    if (last - first >= 2) {
      runs.push_back(std::to_string(first) + "-" + std::to_string(last));
    } else {
      for (int v = first; v <= last; ++v) runs.push_back(std::to_string(v));
    }
  }
  std::string out;
  for (size_t k = 0; k < runs.size(); ++k)
    out += (k == 0 ? "" : k + 1 == runs.size() ? " and " : ", ") + runs[k];
  return out;
}

}  // namespace

std::string describe_missing(const std::vector<PlannedImage>& missing) {
  std::set<int> views, lights;
  for (const PlannedImage& p : missing) {
    if (p.view) views.insert(*p.view);
    if (p.light) lights.insert(*p.light);
  }
  std::string out;
  if (!views.empty()) out += std::string(views.size() == 1 ? "view " : "views ") + number_list(views);
  if (!lights.empty()) out += std::string(out.empty() ? "" : "; ") + (lights.size() == 1 ? "light " : "lights ") + number_list(lights);
  return out.empty() ? "images without a view or light" : out;
}

RectifiedSet read_rectified_set(const fs::path& dir, bool check_files) {
  RectifiedSet s;
  s.dir = dir;
  const fs::path manifest = dir / kManifest;
  if (!fs::exists(manifest)) throw FileError(dir, "not a rectified set (no manifest.json)");
  s.header = read_json_file_as<RectifiedSetHeader>(manifest);
  const fs::path records = dir / kRecords;
  if (!fs::exists(records)) return s;
  std::set<long> seen;
  for_each_jsonl_record(records, [&](long line_no, const json& j) {
    RectifiedRecord r = j.get<RectifiedRecord>();
    // Version 1 records name no camera: they were all taken with the set's one model.
    if (!j.contains("camera") && s.header.cameras.size() == 1) r.camera = s.header.cameras.begin()->first;
    if (!seen.insert(r.index).second) throw Error("image " + std::to_string(r.index) + " is recorded twice");
    if (check_files && r.accepted)
      for (const auto& f : {r.texture, r.mask}) {
        const std::string where = " (recorded at " + records.string() + ":" + std::to_string(line_no) + ")";
        if (!fs::exists(dir / f)) throw FileError(dir / f, "missing" + where);
        if (!path_within(dir / f, dir)) throw FileError(dir / f, "leads outside the set (a symbolic link?)" + where);
      }
    s.records.push_back(std::move(r));
  });
  return s;
}

}  // namespace btfkit::rectify
