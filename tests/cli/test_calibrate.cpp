// btfkit calibrate camera as a user meets it: a simulated calibration capture in, a camera model
// file and its report out; refusals and bad boards as one-line errors that leave nothing behind.
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>

#include "core/camera_model.hpp"
#include "core/json_io.hpp"
#include "support/run_btfkit.hpp"

using Catch::Matchers::Contains;
using Catch::Matchers::StartsWith;
namespace fs = std::filesystem;
using btfkit::test::run_btfkit;

namespace {

// Eight photos of an AprilTag grid at 640x480 through a lens with k1 = -0.2.
void write_capture_config(const fs::path& file) {
  std::ofstream(file) << R"({"seed": 3,
    "camera": {"width": 640, "height": 480, "focal_px": 560, "supersampling": 2,
               "distortion": {"k1": -0.2, "k2": 0.05, "k3": 0, "p1": 0, "p2": 0}},
    "calibration": {"photos": 8, "target": "grid", "grid": {"columns": 6, "rows": 4, "tag_size_mm": 30, "gap_mm": 9}}})";
}

}  // namespace

TEST_CASE("btfkit calibrate camera on a simulated capture", "[cli][calibration]") {
  btfkit::test::TempDir dir("cli-calibrate");
  write_capture_config(dir / "capture.json");
  const fs::path capture = dir / "capture", camera = dir / "camera.json";
  REQUIRE(run_btfkit("sim --config " + (dir / "capture.json").string() + " --out " + capture.string() + " -q", dir.path).code == 0);
  const std::string common = "calibrate camera --images " + (capture / "photos").string() + " --board " +
                             (capture / "board.json").string() + " -q";

  const auto r = run_btfkit(common + " --out " + camera.string(), dir.path);
  INFO(r.err);
  REQUIRE(r.code == 0);
  CHECK_THAT(r.out, Contains("8 of 8 photos used") && Contains("1-sigma") && Contains("OpenCV") &&
                        Contains("cross-validation") && Contains("projection uncertainty") && Contains("000007.png"));
  // The simulator's photos say they are linear (a gAMA chunk of 1.0), and the summary says how they were read.
  CHECK_THAT(r.out, Contains("decoded         8 as linear (the file says so)"));
  // The camera file is a camera model every reader takes, close to the truth.
  const auto model = btfkit::read_json_file_as<btfkit::CameraModel>(camera);
  const auto truth = btfkit::read_json_file(capture / "truth.json")["camera"].get<btfkit::CameraModel>();
  CHECK(std::abs(model.fx / truth.fx - 1) < 1e-3);
  CHECK(std::abs(model.distortion.k1 - truth.distortion.k1) < 5e-3);
  const auto report = btfkit::read_json_file(camera)["calibration"];
  CHECK(report["photos_used"] == 8);
  CHECK(report["parameters"].size() == 9);
  CHECK(fs::exists(dir / "camera.residuals.svg"));
  CHECK_THAT(btfkit::test::slurp(dir / "camera.residuals.svg"), StartsWith("<svg") && Contains("<line"));

  SECTION("--json, --drop and --fix-aspect") {
    const auto j = run_btfkit(common + " --out " + (dir / "c2.json").string() + " --json --drop 000002.png,5 --fix-aspect", dir.path);
    REQUIRE(j.code == 0);
    const auto doc = nlohmann::json::parse(j.out);
    CHECK(doc["photos_used"] == 6);
    CHECK(doc["photos"][2]["note"] == "dropped (--drop)");
    CHECK(doc["photos"][5]["note"] == "dropped (--drop)");
    CHECK(doc["photos"][0]["decoded"] == "linear (the file says so)");
    const auto c2 = btfkit::read_json_file_as<btfkit::CameraModel>(dir / "c2.json");
    CHECK(c2.fx == c2.fy);
    CHECK(doc["parameters"][1]["fixed"] == true);
  }
  SECTION("too few photos: refused, nothing written") {
    const auto two = run_btfkit("calibrate camera --images '" + (capture / "photos").string() + "/00000[01].png' --board " +
                                    (capture / "board.json").string() + " -q --out " + (dir / "c3.json").string(),
                                dir.path);
    CHECK(two.code != 0);
    CHECK_THAT(two.err, StartsWith("btfkit: error: ") && Contains("only 2 usable photos of 2"));
    CHECK_FALSE(fs::exists(dir / "c3.json"));
    CHECK_FALSE(fs::exists(dir / "c3.residuals.svg"));
  }
}

TEST_CASE("board files with both tags and a chessboard, or neither, are errors naming the file", "[cli][calibration]") {
  btfkit::test::TempDir dir("cli-calibrate-board");
  fs::create_directories(dir / "photos");
  std::ofstream(dir / "photos" / "a.png") << "not a png";
  std::ofstream(dir / "both.json") << R"({"family": "tag36h11", "sample": {"x0": -1, "y0": -1, "x1": 1, "y1": 1},
    "tags": [{"id": 0, "corners": [[-9, -9], [-5, -9], [-5, -5], [-9, -5]]}],
    "chessboard": {"columns": 9, "rows": 6, "square_mm": 25}})";
  std::ofstream(dir / "neither.json") << R"({"format": "btfkit-board", "version": 1, "units": "mm"})";
  for (const char* name : {"both.json", "neither.json"}) {
    const auto r = run_btfkit("calibrate camera --images " + (dir / "photos").string() + " --board " + (dir / name).string() +
                                  " --out " + (dir / "c.json").string(),
                              dir.path);
    INFO(name);
    CHECK(r.code != 0);
    CHECK_THAT(r.err, StartsWith("btfkit: error: ") && Contains(name) &&
                          Contains(std::string(name) == "both.json" ? "both 'tags' and 'chessboard'" : "neither 'tags' nor 'chessboard'"));
    CHECK_FALSE(fs::exists(dir / "c.json"));
  }
}
