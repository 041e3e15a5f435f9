#pragma once
// The capture-session dataset (docs/formats.md): one directory holding
//   session.json    the rig description and capture plan, written once, atomically
//   board.json      the fiducial board
//   journal.jsonl   one JSON record per stored frame, append-only
//   frames/         the images
//   truth/          ground truth, only for simulated sessions (truth/ground_truth.hpp)
// Crash safety: a frame file is written under a temporary name, fsynced and renamed before its
// record is appended (one write(2) of the whole line, then fsync). A record therefore never names
// a file that is not complete; a crash leaves at worst an unrecorded frame file or a truncated
// last journal line, both of which readers detect.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "core/board.hpp"
#include "core/camera_model.hpp"
#include "core/image.hpp"

namespace btfkit {

class JsonlAppender;

// Limits on what a journal may say (larger values are refused as corrupt): frame indices, and
// view and light indices.
constexpr std::uint64_t kMaxFrameIndex = 100'000'000;
constexpr std::uint64_t kMaxDirectionIndex = 65'535;

struct SessionCamera {
  std::string id = "cam0";
  CameraModel model;                   // nominal intrinsics (calibration may refine them)
  int bit_depth = 16;                  // 8 or 16, of the stored frames
  Transfer transfer = Transfer::Linear;  // transfer curve of the stored frames
  int channels = 3;
};

struct SessionLight {
  int index = 0;
  std::string label;                 // e.g. LED name or GPIO line
  Eigen::Vector3d position_mm{0, 0, 0};  // in the rig (dome) frame
};

struct SessionView {
  int index = 0;
  std::string camera = "cam0";
  double turntable_deg = 0;  // sample rotation about +z for this view
  CameraPose pose;           // nominal pose in the sample frame (turntable applied)
};

struct SessionHeader {
  std::string rig_name;
  std::string created_utc;  // ISO 8601; filled by SessionWriter::create when empty
  std::vector<SessionCamera> cameras;
  std::vector<SessionLight> lights;
  std::vector<SessionView> views;
  long planned_frames = 0;
  nlohmann::json generator = nlohmann::json::object();  // what made it: sim config, capture plan

  const SessionCamera& camera(const std::string& id) const;  // throws Error if unknown
};

struct FrameRecord {
  long frame = 0;           // index in the capture plan, unique
  std::string file;         // relative to the session directory, "frames/000123.png"
  std::string camera = "cam0";
  int view = 0;             // index into SessionHeader::views
  int light = 0;            // index into SessionHeader::lights; -1 for a dark frame
  double turntable_deg = 0;
  Eigen::Vector3d view_dir{0, 0, 1};   // sample frame, towards the camera (nominal)
  Eigen::Vector3d light_pos_mm{0, 0, 0};  // sample frame (turntable applied)
  Eigen::Vector3d light_dir{0, 0, 1};  // sample frame, from the sample centre to the light
  double exposure_us = 0;
  double gain = 1;
  std::string sha256;       // of the frame file, lowercase hex
  std::uint64_t bytes = 0;  // size of the frame file
  std::int64_t t_capture_ns = 0;  // CLOCK_REALTIME when the frame was exposed
  std::int64_t t_written_ns = 0;  // CLOCK_REALTIME when its file was durable
};

void to_json(nlohmann::json& j, const SessionHeader& h);
void from_json(const nlohmann::json& j, SessionHeader& h);
void to_json(nlohmann::json& j, const FrameRecord& r);
void from_json(const nlohmann::json& j, FrameRecord& r);

enum class SessionOpen {
  Create,  // a new session: the directory must not hold one
  Resume,  // continue one: session.json must match the header given (the same plan), a
           // truncated last journal line is cut off (its frame is taken again), temporary files
           // of interrupted frame writes are removed; without a session.json yet, as Create
};

// Writes a new session, or continues one. Thread-safe: write_frame may be called from several threads at once (the
// image encoding runs in parallel, the journal append is serialised).
class SessionWriter {
 public:
  // Creates `dir` (which must not already hold a session), frames/, session.json and board.json.
  // Resume: throws FileError if the session there was planned differently.
  SessionWriter(const std::filesystem::path& dir, SessionHeader header, const Board& board,
                SessionOpen mode = SessionOpen::Create);
  ~SessionWriter();
  SessionWriter(const SessionWriter&) = delete;
  SessionWriter& operator=(const SessionWriter&) = delete;

  // Stores the image crash-safely as record.file (default "frames/<frame:06>.png"), fills in
  // file, sha256, bytes and t_written_ns, then appends the record to the journal. Returns it.
  FrameRecord write_frame(FrameRecord record, const Image& image, const ImageWriteOptions& options);

  const std::filesystem::path& dir() const { return dir_; }
  const SessionHeader& header() const { return header_; }

 private:
  std::filesystem::path dir_;
  SessionHeader header_;
  std::unique_ptr<JsonlAppender> journal_;
};

struct Session {
  std::filesystem::path dir;
  SessionHeader header;
  Board board;
  std::vector<FrameRecord> frames;  // in journal order
  bool has_ground_truth = false;    // truth/truth.json exists
};

struct SessionReadOptions {
  bool check_files = true;        // every recorded frame file exists with the recorded size
  bool verify_checksums = false;  // and its SHA-256 matches (reads every byte)
};

// Reads and validates a session. Throws FileError naming the first bad file or journal line.
Session read_session(const std::filesystem::path& dir, const SessionReadOptions& options = {});

// Current CLOCK_REALTIME in nanoseconds, and as an ISO 8601 UTC string.
std::int64_t realtime_ns();
std::string utc_timestamp();

}  // namespace btfkit
