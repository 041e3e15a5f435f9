// btfkit rectify --images on linear PNGs from a camera that writes no colour information (the
// simulator's frames with their colour chunks removed): --transfer, the auto rule, and what the
// summary says; against the simulator's true homographies.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/board.hpp"
#include "core/json_io.hpp"
#include "core/png_chunks.hpp"
#include "core/session.hpp"
#include "support/median.hpp"
#include "support/run_btfkit.hpp"
#include "support/temp_dir.hpp"
#include "truth/ground_truth.hpp"

using namespace btfkit;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// A simulated session of linear `bits`-bit frames (noise, blur and the sim's lens), and its
// frames as a camera without colour information would write them, in DIR/photos.
void make_photos(const fs::path& dir, int bits) {
  std::ofstream(dir / "sim.json") << json{
      {"camera", {{"width", 640}, {"height", 480}, {"supersampling", 2}}},
      {"sensor", {{"bit_depth", bits}, {"transfer", "linear"}, {"noise", true}}},
      {"views", {{"count", 2}, {"theta_max_deg", 40}}},
      {"lights", {{"count", 2}, {"theta_max_deg", 50}}},
      {"truth", {{"texels_per_mm", 1}}}}.dump();
  const auto r = test::run_btfkit("sim --config " + (dir / "sim.json").string() + " --out " + (dir / "s").string() + " -q", dir);
  REQUIRE(r.code == 0);
  fs::create_directories(dir / "photos");
  for (const FrameRecord& f : read_session(dir / "s").frames)
    std::ofstream(dir / "photos" / fs::path(f.file).filename(), std::ios::binary) << strip_png_colour_chunks(test::slurp(dir / "s" / f.file));
  const SessionHeader h = read_session(dir / "s").header;
  write_json_file(dir / "camera.json", json(h.cameras.at(0).model));
}

// `rectify --images` of DIR/photos with the session's board, into DIR/OUT.
std::string rectify_photos(const fs::path& dir, const std::string& out) {
  return "rectify --images " + (dir / "photos").string() + " --board " + (dir / "s" / "board.json").string() + " --out " +
         (dir / out).string();
}

struct Run {
  test::CommandResult result;
  std::vector<double> errors_px;  // per accepted photo, in input order: homography against the truth
  long accepted = 0;
};

// Rectifies DIR/photos into OUT and compares each accepted homography with the truth: the largest
// distance over the sample's corners between where each maps them (undistorted px).
Run rectify(const fs::path& dir, const std::string& out, const std::string& extra) {
  Run run;
  run.result = test::run_btfkit(rectify_photos(dir, out) + " --camera " + (dir / "camera.json").string() + " --texels-per-mm 1 -q " + extra, dir);
  if (run.result.code != 0) return run;
  const Session s = read_session(dir / "s");
  const truth::GroundTruth truth = truth::read_ground_truth(dir / "s");
  const RectMm sample = load_board(dir / "s" / "board.json").sample;
  std::map<long, double> by_index;  // records are appended as photos finish
  std::ifstream records(dir / out / "records.jsonl");
  for (std::string line; std::getline(records, line);) {
    const json r = json::parse(line);
    if (r["verdict"] != "accepted") continue;
    ++run.accepted;
    const auto H = r["homography"].get<std::array<std::array<double, 3>, 3>>();
    const Eigen::Matrix3d& T = truth.frame(s.frames.at(r["index"].get<size_t>()).frame).homography;
    double worst = 0;
    for (const auto& [x, y] : {std::pair{sample.x0, sample.y0}, {sample.x1, sample.y0}, {sample.x0, sample.y1}, {sample.x1, sample.y1}}) {
      const Eigen::Vector3d t = T * Eigen::Vector3d(x, y, 1);
      Eigen::Vector3d m(0, 0, 0);
      for (int i = 0; i < 3; ++i) m[i] = H[size_t(i)][0] * x + H[size_t(i)][1] * y + H[size_t(i)][2];
      worst = std::max(worst, (m.head<2>() / m.z() - t.head<2>() / t.z()).norm());
    }
    by_index[r["index"].get<long>()] = worst;
  }
  for (const auto& [index, e] : by_index) run.errors_px.push_back(e);
  return run;
}

// Every one of the 4 photos accepted, with a homography within `bound_px` of the truth (median).
void check_all_accepted(const Run& run, double bound_px) {
  INFO(run.result.err);
  REQUIRE(run.result.code == 0);
  CHECK(run.accepted == 4);
  CHECK(test::median(run.errors_px) < bound_px);
}

}  // namespace

TEST_CASE("rectify --images: 16-bit linear PNGs without colour information are linear by default", "[cli][rectify][transfer]") {
  test::TempDir dir("rectify-transfer-16");
  make_photos(dir.path, 16);
  const Run automatic = rectify(dir.path, "auto", "");
  check_all_accepted(automatic, 0.05);  // 0.036 px measured
  std::ifstream records(dir.path / "auto" / "records.jsonl");
  for (std::string line; std::getline(records, line);) {
    const json r = json::parse(line);
    CHECK(std::abs(r["edge_shift_px"].get<double>()) < 0.03);  // the right curve: no shift to speak of
    CHECK(r["edge_shift_range_px"][0].get<double>() <= r["edge_shift_px"].get<double>());
  }
  const Run linear = rectify(dir.path, "linear", "--transfer linear");
  CHECK(linear.errors_px == automatic.errors_px);  // the same decoding, the same result
  // The JSON says how each photo was decoded.
  const auto j = test::run_btfkit(rectify_photos(dir.path, "auto-json") + " --json -q", dir.path);
  REQUIRE(j.code == 0);
  const json listed = json::parse(j.out);  // named: a range-for over a temporary's element dangles
  REQUIRE(listed["images"].size() == 4);
  for (const auto& im : listed["images"]) {
    CHECK(im["decoded"] == "linear (more than 8 bits, nothing declared)");
    CHECK(std::abs(im["edge_shift_px"].get<double>()) < 0.03);  // the right curve: no shift to speak of
  }
  std::printf("rectify --images, 16-bit linear PNGs without colour chunks, auto: homography error median %.4f px\n",
              test::median(automatic.errors_px));
}

TEST_CASE("rectify --images: 8-bit linear PNGs without colour information need --transfer linear", "[cli][rectify][transfer]") {
  test::TempDir dir("rectify-transfer-8");
  make_photos(dir.path, 8);
  const Run linear = rectify(dir.path, "linear", "--transfer linear");
  check_all_accepted(linear, 0.05);  // 0.029 px measured
  const auto shown = test::run_btfkit(rectify_photos(dir.path, "shown") + " --transfer linear", dir.path);
  CHECK_THAT(shown.out, Contains("decoded         4 as linear (asked)"));
  // By default 8-bit means sRGB, and the summary says so: the photos are decoded wrongly. Every
  // tag border then measures about a quarter of a pixel too far out; the edge-shift estimate takes
  // that out of the corners, and the summary asks whether --transfer is right.
  const auto as_srgb = test::run_btfkit(rectify_photos(dir.path, "auto-shown"), dir.path);
  CHECK_THAT(as_srgb.out, Contains("decoded         4 as sRGB (8-bit, nothing declared)"));
  CHECK_THAT(as_srgb.out, Contains("edge shift      median +0.2") && Contains("is --transfer right?"));
  CHECK_THAT(shown.out, !Contains("is --transfer right?"));
  const Run automatic = rectify(dir.path, "auto", "");
  check_all_accepted(automatic, 0.05);
  std::ifstream records(dir.path / "auto" / "records.jsonl");
  for (std::string line; std::getline(records, line);) {
    const json r = json::parse(line);
    CHECK(r["edge_shift_px"].get<double>() > 0.2);  // every tag measured too large
    CHECK(r["edge_shift_range_px"][1].get<double>() >= r["edge_shift_px"].get<double>());
  }
  CHECK(test::median(automatic.errors_px) < 1.2 * test::median(linear.errors_px));
  // Without the estimate the wrong curve shows in every corner.
  const Run unestimated = rectify(dir.path, "auto-no-shift", "--no-edge-shift");
  REQUIRE(unestimated.result.code == 0);
  if (unestimated.accepted > 0) CHECK(test::median(unestimated.errors_px) > 3 * test::median(linear.errors_px));
  std::printf("rectify --images, 8-bit linear PNGs without colour chunks: --transfer linear %.4f px; decoded as sRGB "
              "%.4f px, without the edge-shift estimate %ld of 4 accepted%s\n",
              test::median(linear.errors_px), test::median(automatic.errors_px), unestimated.accepted,
              unestimated.accepted ? (", median " + std::to_string(test::median(unestimated.errors_px)) + " px").c_str() : "");
}

TEST_CASE("rectify --transfer: a bad curve or a session is a one-line error, nothing written", "[cli][rectify][transfer][errors]") {
  test::TempDir dir("rectify-transfer-errors");
  fs::create_directories(dir.path / "photos");
  const auto bad = test::run_btfkit("rectify --images " + (dir.path / "photos").string() + " --board b.json --transfer gamma:9 --out " +
                                        (dir.path / "r").string(),
                                    dir.path);
  CHECK(bad.code != 0);
  CHECK_THAT(bad.err, Contains("--transfer") && Contains("outside 0.2..5"));
  const auto unknown = test::run_btfkit("rectify --images " + (dir.path / "photos").string() + " --board b.json --transfer log --out " +
                                            (dir.path / "r").string(),
                                        dir.path);
  CHECK(unknown.code != 0);
  CHECK_THAT(unknown.err, Contains("unknown transfer curve 'log'"));
  fs::create_directories(dir.path / "s");
  const auto session = test::run_btfkit("rectify " + (dir.path / "s").string() + " --transfer linear --out " + (dir.path / "r").string(),
                                        dir.path);
  CHECK(session.code == 1);
  CHECK_THAT(session.err, Contains("--transfer is for --images"));
  CHECK_FALSE(fs::exists(dir.path / "r"));
}
