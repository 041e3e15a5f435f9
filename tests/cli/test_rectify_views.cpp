// btfkit rectify registers a session once per view: every LED frame of a view warped with one
// homography fitted to all of them (texels line up exactly), a dim LED's frames kept; --per-frame
// as before. Against the simulator's truth.
#include <catch2/catch.hpp>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "support/median.hpp"
#include "support/run_btfkit.hpp"
#include "support/temp_dir.hpp"

using namespace btfkit;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::vector<json> records(const fs::path& set) {
  std::vector<json> out;
  std::ifstream in(set / "records.jsonl");
  for (std::string line; std::getline(in, line);) out.push_back(json::parse(line));
  std::sort(out.begin(), out.end(), [](const json& a, const json& b) { return a["index"] < b["index"]; });
  return out;
}

}  // namespace

TEST_CASE("rectify registers each view once: one homography for all its LED frames, a dim LED's kept", "[cli][rectify][views]") {
  test::TempDir dir("rectify-views");
  // 3 views x 4 LEDs; LED 2 at 2 % of the others' intensity, LED 3 at 0.2 % (too dark alone).
  std::ofstream(dir.path / "sim.json") << json{{"camera", {{"width", 640}, {"height", 480}}},
                                               {"views", {{"count", 3}, {"theta_max_deg", 50}}},
                                               {"lights", {{"count", 4}, {"theta_max_deg", 60}, {"scale", {1, 1, 0.02, 0.002}}}},
                                               {"truth", {{"texels_per_mm", 1}}}}
                                              .dump();
  const fs::path s = dir.path / "s";
  REQUIRE(test::run_btfkit("sim --config " + (dir.path / "sim.json").string() + " --out " + s.string() + " -q", dir.path).code == 0);

  const auto by_view = test::run_btfkit("rectify " + s.string() + " --texels-per-mm 1 --out " + (dir.path / "v").string(), dir.path);
  INFO(by_view.err);
  REQUIRE(by_view.code == 0);
  CHECK_THAT(by_view.out, Contains("12 accepted, 0 rejected") && Contains("registration    once per view for 12 images") &&
                              Contains("3 of them found too little of the board alone and are kept"));
  const auto per_frame =
      test::run_btfkit("rectify " + s.string() + " --texels-per-mm 1 --per-frame --out " + (dir.path / "f").string(), dir.path);
  REQUIRE(per_frame.code == 0);
  CHECK_THAT(per_frame.out, Contains("9 accepted, 3 rejected"));

  const std::vector<json> v = records(dir.path / "v"), f = records(dir.path / "f");
  REQUIRE(v.size() == 12);
  REQUIRE(f.size() == 12);
  std::map<int, json> homography_of_view;
  std::vector<double> view_errors, frame_errors;
  for (size_t k = 0; k < v.size(); ++k) {
    INFO("frame " << v[k]["index"] << ", light " << v[k]["light"] << ", view " << v[k]["view"]);
    CHECK(v[k]["verdict"] == "accepted");
    CHECK(v[k]["registration"] == "view");
    CHECK(v[k]["view_frames"].get<int>() >= 3);
    // Exact: the same homography for every frame of a view, so their texels line up exactly.
    const int view = v[k]["view"];
    if (!homography_of_view.count(view)) homography_of_view[view] = v[k]["homography"];
    CHECK(v[k]["homography"] == homography_of_view[view]);
    view_errors.push_back(v[k]["truth"]["homography_error_px"]);
    CHECK(f[k]["registration"] == "frame");
    if (f[k]["verdict"] == "accepted") frame_errors.push_back(f[k]["truth"]["homography_error_px"]);
  }
  CHECK(homography_of_view.size() == 3);
  // Each frame on its own: the frames of a view get homographies that differ (sub-pixel jitter
  // between them), which is what this replaces.
  int differing = 0;
  for (size_t k = 1; k < f.size(); ++k)
    if (f[k]["view"] == f[k - 1]["view"] && f[k]["homography"] != f[k - 1]["homography"]) ++differing;
  CHECK(differing > 0);
  // Fitted to four frames' corners, the view's homography is closer to the truth than one frame's.
  std::printf("rectify: homography error median %.4f px once per view, %.4f px per frame (the %zu accepted alone)\n",
              test::median(view_errors), test::median(frame_errors), frame_errors.size());
  CHECK(test::median(view_errors) < test::median(frame_errors));
  // The darkest LED's frames: rejected alone, kept with their view's homography, and the record
  // says why they failed alone.
  for (size_t k = 0; k < v.size(); ++k)
    if (v[k]["light"] == 3) {
      CHECK(f[k]["verdict"] == "rejected");
      CHECK_FALSE(v[k]["texture"].get<std::string>().empty());
      CHECK_THAT(v[k]["frame_reason"].get<std::string>(), Contains("usable tag"));
      CHECK(v[k]["frame_deviation_px"].is_null());
    } else {
      CHECK(v[k]["frame_deviation_px"].get<double>() < 0.2);
    }
}

TEST_CASE("rectify per view: a frame whose own homography disagrees with its view's is flagged", "[cli][rectify][views]") {
  test::TempDir dir("rectify-views-moved");
  const fs::path s = dir.path / "s";
  REQUIRE(test::run_btfkit("sim --out " + s.string() + " --views 2 --lights 3 --width 640 --height 480 -q", dir.path).code == 0);
  // The tolerance below every frame's own difference from its view: every frame is flagged.
  const auto tight = test::run_btfkit("rectify " + s.string() + " --texels-per-mm 1 --max-frame-deviation 1e-6 --json --out " +
                                          (dir.path / "r").string(),
                                      dir.path);
  REQUIRE(tight.code == 0);
  const json j = json::parse(tight.out);
  CHECK(j["registration"]["by_view"] == 6);
  CHECK(j["registration"]["off_their_view"].size() == 6);
  const auto text = test::run_btfkit("rectify " + s.string() + " --texels-per-mm 1 --max-frame-deviation 1e-6 --force --out " +
                                         (dir.path / "r").string(),
                                     dir.path);
  CHECK_THAT(text.out, Contains("did the camera or the sample move?"));
  // At the default 0.5 px, none is.
  const auto loose = test::run_btfkit("rectify " + s.string() + " --texels-per-mm 1 --json --out " + (dir.path / "r2").string(), dir.path);
  REQUIRE(loose.code == 0);
  CHECK(json::parse(loose.out)["registration"]["off_their_view"].empty());
}
