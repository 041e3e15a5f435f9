// The capture-session dataset: writer/reader round trip, and the errors a damaged dataset gives.
#include <fstream>

#include <catch2/catch.hpp>

#include "core/checksum.hpp"
#include "core/error.hpp"
#include "core/session.hpp"
#include "support/temp_dir.hpp"

using namespace btfkit;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

SessionHeader small_header() {
  SessionHeader h;
  h.rig_name = "test rig";
  SessionCamera cam;
  cam.model.width = 8;
  cam.model.height = 6;
  cam.model.fx = cam.model.fy = 10;
  cam.model.cx = 3.5;
  cam.model.cy = 2.5;
  cam.model.distortion.k1 = -0.1;
  h.cameras.push_back(cam);
  h.lights.push_back({0, "north", {0, 100, 200}});
  h.lights.push_back({1, "south", {0, -100, 200}});
  SessionView v;
  v.pose = CameraPose::look_at({0, 0, 400}, {0, 0, 0}, {0, 1, 0});
  h.views.push_back(v);
  h.planned_frames = 3;
  h.generator = {{"program", "test"}};
  return h;
}

Image test_image(int seed) {
  Image img(8, 6, 3);
  for (size_t k = 0; k < img.pixels.size(); ++k) img.pixels[k] = float((k * 7 + seed * 13) % 97) / 96.0f;
  return img;
}

// Writes a three-frame session; returns the records as written.
std::vector<FrameRecord> write_small_session(const fs::path& dir) {
  SessionWriter w(dir, small_header(), make_ring_board({}));
  std::vector<FrameRecord> out;
  for (int i = 0; i < 3; ++i) {
    FrameRecord r;
    r.frame = i;
    r.light = i % 2;
    r.light_pos_mm = small_header().lights[size_t(r.light)].position_mm;
    r.light_dir = r.light_pos_mm.normalized();
    r.exposure_us = 1000 * (i + 1);
    r.gain = 1.5;
    r.t_capture_ns = 1000 + i;
    out.push_back(w.write_frame(r, test_image(i), {}));
  }
  return out;
}

void append_text(const fs::path& file, const std::string& text) {
  std::ofstream(file, std::ios::app | std::ios::binary) << text;
}

}  // namespace

TEST_CASE("session writer and reader round trip", "[core][session]") {
  test::TempDir dir("session");
  const auto written = write_small_session(dir.path / "s");
  const Session s = read_session(dir.path / "s", {.check_files = true, .verify_checksums = true});
  CHECK(s.header.rig_name == "test rig");
  CHECK(s.header.planned_frames == 3);
  REQUIRE(s.header.cameras.size() == 1);
  CHECK(s.header.cameras[0].model.distortion.k1 == -0.1);
  CHECK(s.header.lights[1].label == "south");
  CHECK(s.header.views[0].pose.centre().isApprox(Eigen::Vector3d(0, 0, 400), 1e-12));
  CHECK(s.header.generator["program"] == "test");
  CHECK(s.board.tags.size() == make_ring_board({}).tags.size());
  CHECK_FALSE(s.has_ground_truth);
  REQUIRE(s.frames.size() == 3);
  for (size_t i = 0; i < 3; ++i) {
    const FrameRecord& r = s.frames[i];
    CHECK(r.frame == written[i].frame);
    CHECK(r.file == written[i].file);
    CHECK(r.light == written[i].light);
    CHECK(r.exposure_us == written[i].exposure_us);
    CHECK(r.light_dir.isApprox(written[i].light_dir, 1e-15));
    CHECK(r.sha256 == sha256_file(dir.path / "s" / r.file));
    CHECK(r.bytes == fs::file_size(dir.path / "s" / r.file));
    CHECK(r.t_written_ns >= r.t_capture_ns);
    // The frame holds the pixels that were written (16-bit PNG: within half a step).
    const Image img = load_image(dir.path / "s" / r.file);
    const Image ref = test_image(int(i));
    REQUIRE(img.pixels.size() == ref.pixels.size());
    for (size_t k = 0; k < img.pixels.size(); ++k) REQUIRE(std::abs(img.pixels[k] - ref.pixels[k]) <= 0.5f / 65535 + 1e-6f);
  }
  // No temporary files are left behind.
  for (const auto& e : fs::recursive_directory_iterator(dir.path / "s"))
    CHECK(e.path().filename().string().find(".tmp") == std::string::npos);
}

TEST_CASE("a truncated journal line is reported with its line number", "[core][session]") {
  test::TempDir dir("session-trunc");
  write_small_session(dir.path / "s");
  append_text(dir.path / "s" / "journal.jsonl", R"({"frame": 3, "file": "frames/0000)");
  REQUIRE_THROWS_WITH(read_session(dir.path / "s"),
                      Contains("journal.jsonl:4:") && Contains("truncated"));
}

TEST_CASE("a malformed journal record is reported with its line and field", "[core][session]") {
  test::TempDir dir("session-bad");
  write_small_session(dir.path / "s");
  append_text(dir.path / "s" / "journal.jsonl", "{\"frame\": 3}\n");
  REQUIRE_THROWS_WITH(read_session(dir.path / "s"),
                      Contains("journal.jsonl:4:") && Contains("missing field 'file'"));
}

TEST_CASE("a record naming an unknown light is rejected", "[core][session]") {
  test::TempDir dir("session-light");
  auto recs = write_small_session(dir.path / "s");
  nlohmann::json j = recs[0];
  j["frame"] = 7;
  j["light"] = 5;
  append_text(dir.path / "s" / "journal.jsonl", j.dump() + "\n");
  REQUIRE_THROWS_WITH(read_session(dir.path / "s"),
                      Contains("journal.jsonl:4:") && Contains("light index 5"));
}

TEST_CASE("a frame recorded twice is rejected", "[core][session]") {
  test::TempDir dir("session-dup");
  auto recs = write_small_session(dir.path / "s");
  append_text(dir.path / "s" / "journal.jsonl", nlohmann::json(recs[1]).dump() + "\n");
  REQUIRE_THROWS_WITH(read_session(dir.path / "s"),
                      Contains("journal.jsonl:4:") && Contains("recorded twice"));
}

TEST_CASE("a missing frame file is named, with the journal line that records it", "[core][session]") {
  test::TempDir dir("session-missing");
  const auto recs = write_small_session(dir.path / "s");
  fs::remove(dir.path / "s" / recs[1].file);
  REQUIRE_THROWS_WITH(read_session(dir.path / "s"),
                      Contains(recs[1].file) && Contains("missing frame file") &&
                          Contains("journal line 2"));
  // Without file checks the journal alone still reads.
  CHECK(read_session(dir.path / "s", {.check_files = false}).frames.size() == 3);
}

TEST_CASE("a changed frame file fails checksum verification", "[core][session]") {
  test::TempDir dir("session-sum");
  const auto recs = write_small_session(dir.path / "s");
  const fs::path f = dir.path / "s" / recs[2].file;
  std::string bytes = test::slurp(f);
  bytes[bytes.size() / 2] ^= 0x01;
  std::ofstream(f, std::ios::binary | std::ios::trunc) << bytes;
  CHECK_NOTHROW(read_session(dir.path / "s"));  // same size: only the checksum can tell
  REQUIRE_THROWS_WITH(read_session(dir.path / "s", {.check_files = true, .verify_checksums = true}),
                      Contains(recs[2].file) && Contains("checksum mismatch"));
}

TEST_CASE("a new writer refuses a directory that holds a session, and changes nothing", "[core][session]") {
  test::TempDir dir("session-exists");
  write_small_session(dir.path / "s");
  const std::string journal = test::slurp(dir.path / "s" / "journal.jsonl");
  const std::string header = test::slurp(dir.path / "s" / "session.json");
  REQUIRE_THROWS_WITH(SessionWriter(dir.path / "s", small_header(), make_ring_board({})),
                      Contains("already holds a capture session"));
  CHECK(test::slurp(dir.path / "s" / "journal.jsonl") == journal);
  CHECK(test::slurp(dir.path / "s" / "session.json") == header);
}

TEST_CASE("a damaged session.json names the file and line", "[core][session]") {
  test::TempDir dir("session-json");
  write_small_session(dir.path / "s");
  std::ofstream(dir.path / "s" / "session.json", std::ios::trunc) << "{\n  \"format\": \"btfkit-session\",\n  oops\n}\n";
  REQUIRE_THROWS_WITH(read_session(dir.path / "s"), Contains("session.json:3:") && Contains("invalid JSON"));
}
