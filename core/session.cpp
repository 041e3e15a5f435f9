#include "core/session.hpp"

#include <cmath>
#include <ctime>
#include <set>

#include "core/atomic_file.hpp"
#include "core/checksum.hpp"
#include "core/error.hpp"
#include "core/json_io.hpp"
#include "core/jsonl_appender.hpp"
#include "core/output_paths.hpp"

namespace btfkit {
namespace fs = std::filesystem;

namespace {

constexpr const char* kSessionFile = "session.json";
constexpr const char* kBoardFile = "board.json";
constexpr const char* kJournalFile = "journal.jsonl";

std::string transfer_name(Transfer t) { return t == Transfer::SRGB ? "srgb" : "linear"; }
Transfer transfer_from(const std::string& s, const std::string& ctx) {
  if (s == "linear") return Transfer::Linear;
  if (s == "srgb") return Transfer::SRGB;
  throw Error(ctx + ": transfer must be \"linear\" or \"srgb\", not \"" + s + "\"");
}

}  // namespace

std::int64_t realtime_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return std::int64_t(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

std::string utc_timestamp() {
  std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

const SessionCamera& SessionHeader::camera(const std::string& id) const {
  for (const auto& c : cameras)
    if (c.id == id) return c;
  throw Error("session: unknown camera '" + id + "'");
}

void to_json(nlohmann::json& j, const SessionHeader& h) {
  j = {{"format", "btfkit-session"}, {"version", 1}, {"rig", h.rig_name},
       {"created_utc", h.created_utc}, {"planned_frames", h.planned_frames},
       {"generator", h.generator}};
  auto& cams = j["cameras"] = nlohmann::json::array();
  for (const auto& c : h.cameras)
    cams.push_back({{"id", c.id}, {"model", c.model}, {"bit_depth", c.bit_depth},
                    {"transfer", transfer_name(c.transfer)}, {"channels", c.channels}});
  auto& lights = j["lights"] = nlohmann::json::array();
  for (const auto& l : h.lights)
    lights.push_back({{"index", l.index}, {"label", l.label}, {"position_mm", json_vec3(l.position_mm)}});
  auto& views = j["views"] = nlohmann::json::array();
  for (const auto& v : h.views)
    views.push_back({{"index", v.index}, {"camera", v.camera}, {"turntable_deg", v.turntable_deg},
                     {"pose", v.pose}});
}

void from_json(const nlohmann::json& j, SessionHeader& h) {
  const std::string ctx = "session";
  if (json_field<std::string>(j, "format", ctx) != "btfkit-session")
    throw Error("session: 'format' is not \"btfkit-session\"");
  int version = json_field<int>(j, "version", ctx);
  if (version != 1) throw Error("session: unsupported version " + std::to_string(version));
  h = SessionHeader{};
  h.rig_name = json_field<std::string>(j, "rig", ctx);
  h.created_utc = json_field_or<std::string>(j, "created_utc", "", ctx);
  h.planned_frames = json_field<long>(j, "planned_frames", ctx);
  h.generator = json_field_or<nlohmann::json>(j, "generator", nlohmann::json::object(), ctx);
  auto cams = json_field<nlohmann::json>(j, "cameras", ctx);
  for (size_t i = 0; i < cams.size(); ++i) {
    std::string c_ctx = "session: cameras[" + std::to_string(i) + "]";
    SessionCamera c;
    c.id = json_field<std::string>(cams[i], "id", c_ctx);
    c.model = json_field<CameraModel>(cams[i], "model", c_ctx);
    c.bit_depth = json_field<int>(cams[i], "bit_depth", c_ctx);
    if (c.bit_depth != 8 && c.bit_depth != 16) throw Error(c_ctx + ": bit_depth must be 8 or 16");
    c.transfer = transfer_from(json_field<std::string>(cams[i], "transfer", c_ctx), c_ctx);
    c.channels = json_field<int>(cams[i], "channels", c_ctx);
    h.cameras.push_back(c);
  }
  if (h.cameras.empty()) throw Error("session: no cameras");
  auto lights = json_field<nlohmann::json>(j, "lights", ctx);
  for (size_t i = 0; i < lights.size(); ++i) {
    std::string l_ctx = "session: lights[" + std::to_string(i) + "]";
    SessionLight l;
    l.index = json_field<int>(lights[i], "index", l_ctx);
    if (l.index != int(i)) throw Error(l_ctx + ": index must equal its position in the list");
    l.label = json_field_or<std::string>(lights[i], "label", "", l_ctx);
    l.position_mm = json_vec3_field(lights[i], "position_mm", l_ctx);
    h.lights.push_back(l);
  }
  auto views = json_field<nlohmann::json>(j, "views", ctx);
  for (size_t i = 0; i < views.size(); ++i) {
    std::string v_ctx = "session: views[" + std::to_string(i) + "]";
    SessionView v;
    v.index = json_field<int>(views[i], "index", v_ctx);
    if (v.index != int(i)) throw Error(v_ctx + ": index must equal its position in the list");
    v.camera = json_field<std::string>(views[i], "camera", v_ctx);
    h.camera(v.camera);
    v.turntable_deg = json_field_or<double>(views[i], "turntable_deg", 0.0, v_ctx);
    v.pose = json_field<CameraPose>(views[i], "pose", v_ctx);
    h.views.push_back(v);
  }
}

void to_json(nlohmann::json& j, const FrameRecord& r) {
  j = {{"frame", r.frame},
       {"file", r.file},
       {"camera", r.camera},
       {"view", r.view},
       {"light", r.light},
       {"turntable_deg", r.turntable_deg},
       {"view_dir", json_vec3(r.view_dir)},
       {"light_pos_mm", json_vec3(r.light_pos_mm)},
       {"light_dir", json_vec3(r.light_dir)},
       {"exposure_us", r.exposure_us},
       {"gain", r.gain},
       {"sha256", r.sha256},
       {"bytes", r.bytes},
       {"t_capture_ns", r.t_capture_ns},
       {"t_written_ns", r.t_written_ns}};
}

namespace {

// A direction as written: finite, of unit length (to rounding) and, when it must, above the surface.
Eigen::Vector3d recorded_direction(const nlohmann::json& j, const char* key, const std::string& ctx, bool upper) {
  const Eigen::Vector3d d = json_vec3_field(j, key, ctx);
  if (std::abs(d.norm() - 1) > 1e-6) throw Error(ctx + ": '" + key + "' is not a unit vector");
  if (upper && d.z() < 0) throw Error(ctx + ": '" + key + "' points below the sample's surface");
  return d;
}

}  // namespace

void from_json(const nlohmann::json& j, FrameRecord& r) {
  const std::string ctx = "frame record";
  r.frame = long(json_whole_field(j, "frame", kMaxFrameIndex, ctx));
  r.file = json_field<std::string>(j, "file", ctx);
  r.camera = json_field<std::string>(j, "camera", ctx);
  r.view = int(json_whole_field(j, "view", kMaxDirectionIndex, ctx));
  // -1 is a dark frame.
  const nlohmann::json light = json_field<nlohmann::json>(j, "light", ctx);
  r.light = light.is_number_integer() && light.get<std::int64_t>() == -1
                ? -1
                : int(json_whole_number(light, kMaxDirectionIndex, ctx + ": field 'light' (-1 for a dark frame, else)"));
  r.turntable_deg = json_field_or<double>(j, "turntable_deg", 0.0, ctx);
  if (!std::isfinite(r.turntable_deg)) throw Error(ctx + ": 'turntable_deg' is not finite");
  r.view_dir = recorded_direction(j, "view_dir", ctx, true);
  r.light_pos_mm = json_vec3_field(j, "light_pos_mm", ctx);
  r.light_dir = recorded_direction(j, "light_dir", ctx, false);
  r.exposure_us = json_field<double>(j, "exposure_us", ctx);
  r.gain = json_field<double>(j, "gain", ctx);
  r.sha256 = json_field<std::string>(j, "sha256", ctx);
  r.bytes = json_field<std::uint64_t>(j, "bytes", ctx);
  r.t_capture_ns = json_field<std::int64_t>(j, "t_capture_ns", ctx);
  r.t_written_ns = json_field<std::int64_t>(j, "t_written_ns", ctx);
  if (!(r.exposure_us >= 0) || !std::isfinite(r.exposure_us)) throw Error(ctx + ": 'exposure_us' must be 0 or more");
  if (!(r.gain > 0) || !std::isfinite(r.gain)) throw Error(ctx + ": 'gain' must be positive");
  if (r.file.empty() || fs::path(r.file).is_absolute() || r.file.find("..") != std::string::npos)
    throw Error(ctx + ": 'file' must be a relative path inside the session");
  if (r.sha256.size() != 64 || r.sha256.find_first_not_of("0123456789abcdef") != std::string::npos)
    throw Error(ctx + ": 'sha256' must be 64 lowercase hex digits");
}

SessionWriter::SessionWriter(const fs::path& dir, SessionHeader header, const Board& board, SessionOpen mode)
    : dir_(dir), header_(std::move(header)) {
  // Resuming where no session.json was written yet (killed while starting): start it. Nothing
  // was recorded, since the journal is created after session.json.
  if (mode == SessionOpen::Resume && fs::exists(dir_ / kSessionFile)) {
    const fs::path path = dir_ / kSessionFile;
    SessionHeader stored = read_json_file_as<SessionHeader>(path);
    header_.created_utc = stored.created_utc;
    // The same plan, or resuming would mix two captures: compare everything but the date.
    if (nlohmann::json(stored) != nlohmann::json(header_))
      throw FileError(path, "was planned differently (another rig file or plan?); resume with the same one, or start a new directory");
    drop_truncated_last_line(dir_ / kJournalFile);
    // Temporary files of frames being written when the run was killed: never renamed, not needed.
    remove_stale_temporaries(dir_ / "frames");
    journal_ = std::make_unique<JsonlAppender>(dir_ / kJournalFile);
    return;
  }
  if (fs::exists(dir_ / kJournalFile) || fs::exists(dir_ / kSessionFile))
    throw FileError(dir_, "already holds a capture session; choose a new directory");
  if (header_.created_utc.empty()) header_.created_utc = utc_timestamp();
  std::error_code ec;
  const bool created = !fs::exists(dir_);
  fs::create_directories(dir_ / "frames", ec);
  if (ec) throw FileError(dir_, "cannot create directory: " + ec.message());
  save_board(board, dir_ / kBoardFile);
  write_json_file(dir_ / kSessionFile, nlohmann::json(header_));
  journal_ = std::make_unique<JsonlAppender>(dir_ / kJournalFile);
  fsync_path(dir_);
  if (created) fsync_parent_of(dir_);  // the new directory's own entry
}

SessionWriter::~SessionWriter() = default;

FrameRecord SessionWriter::write_frame(FrameRecord record, const Image& image,
                                       const ImageWriteOptions& options) {
  if (record.file.empty()) {
    char name[32];
    std::snprintf(name, sizeof name, "frames/%06ld.png", record.frame);
    record.file = name;
  }
  const fs::path path = dir_ / record.file;
  write_atomically(path, [&](const fs::path& tmp) { save_image(image, tmp, options); });
  record.sha256 = sha256_file(path);
  record.bytes = fs::file_size(path);
  record.t_written_ns = realtime_ns();
  journal_->append(nlohmann::json(record));
  return record;
}

Session read_session(const fs::path& dir, const SessionReadOptions& options) {
  Session s;
  s.dir = dir;
  if (!fs::is_directory(dir)) throw FileError(dir, "not a directory");
  const fs::path header_path = dir / kSessionFile;
  if (!fs::exists(header_path)) throw FileError(header_path, "missing: not a capture session");
  s.header = read_json_file_as<SessionHeader>(header_path);
  s.board = load_board(dir / kBoardFile);
  s.has_ground_truth = fs::exists(dir / "truth" / "truth.json");

  const fs::path journal = dir / kJournalFile;
  std::set<long> seen;
  for_each_jsonl_record(journal, [&](long line_no, const nlohmann::json& j) {
    FrameRecord r = j.get<FrameRecord>();
    if (!seen.insert(r.frame).second)
      throw Error("frame " + std::to_string(r.frame) + " is recorded twice");
    if (r.view < 0 || r.view >= int(s.header.views.size()))
      throw Error("view index " + std::to_string(r.view) + " is not in session.json");
    if (r.light < -1 || r.light >= int(s.header.lights.size()))
      throw Error("light index " + std::to_string(r.light) + " is not in session.json");
    s.header.camera(r.camera);
    if (options.check_files) {
      const fs::path file = dir / r.file;
      const std::string where = " (journal line " + std::to_string(line_no) + ")";
      // Frames live inside the session: a link out of it (even to a file whose checksum matches) is refused.
      if (!path_within(file, dir)) throw FileError(file, "leads outside the session (a symbolic link?)" + where);
      std::error_code ec;
      auto size = fs::file_size(file, ec);
      if (ec) throw FileError(file, "missing frame file" + where);
      if (size != r.bytes)
        throw FileError(file, "size " + std::to_string(size) + " differs from the recorded " +
                                  std::to_string(r.bytes) + where);
      if (options.verify_checksums && sha256_file(file) != r.sha256)
        throw FileError(file, "checksum mismatch" + where);
    }
    s.frames.push_back(std::move(r));
  });
  return s;
}

}  // namespace btfkit
