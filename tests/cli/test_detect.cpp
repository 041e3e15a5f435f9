// btfkit detect on the simulator's photos, against its truth: exactly the board's tags, refined
// corners where the true homography and lens put them; a photo without tags; --draw; errors.
#include <catch2/catch.hpp>

#include <algorithm>
#include <array>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/board.hpp"
#include "core/image.hpp"
#include "core/json_io.hpp"
#include "core/session.hpp"
#include "support/median.hpp"
#include "support/run_btfkit.hpp"
#include "support/temp_dir.hpp"
#include "truth/ground_truth.hpp"

using namespace btfkit;
using Catch::Matchers::Contains;
using Catch::Matchers::StartsWith;
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// Board mm -> distorted pixel through the true homography (to undistorted pixels) and lens.
Eigen::Vector2d true_pixel(const Eigen::Matrix3d& H, const CameraModel& cam, const Eigen::Vector2d& mm) {
  const Eigen::Vector3d u = H * Eigen::Vector3d(mm.x(), mm.y(), 1);
  const Eigen::Vector2d n((u.x() / u.z() - cam.cx) / cam.fx, (u.y() / u.z() - cam.cy) / cam.fy);
  const Eigen::Vector2d d = cam.distort(n);
  return {cam.fx * d.x() + cam.cx, cam.fy * d.y() + cam.cy};
}

// A reported tag's four refined corners: their distances from where the truth puts them, in pixels.
std::array<double, 4> corner_errors_px(const json& t, const Board& board, const Eigen::Matrix3d& H, const CameraModel& cam) {
  const BoardTag* tag = board.find_tag(t["id"]);
  REQUIRE(tag);
  REQUIRE_FALSE(t["refined_px"].is_null());
  std::array<double, 4> errors{};
  for (size_t k = 0; k < 4; ++k) {
    const Eigen::Vector2d got(t["refined_px"][k][0].get<double>(), t["refined_px"][k][1].get<double>());
    errors[k] = (got - true_pixel(H, cam, tag->corners_mm[k])).norm();
  }
  return errors;
}

}  // namespace

TEST_CASE("btfkit detect lists the board's tags with refined corners where the truth puts them", "[cli][detect][heavy]") {
  test::TempDir dir("detect");
  // The rectification accuracy set (docs/rectify.md), one LED: 13 views to 65 degrees.
  REQUIRE(test::run_btfkit("sim --config " + std::string(BTFKIT_SOURCE_DIR) + "/examples/sim/rectify-accuracy.json --lights 1 --out " +
                               (dir.path / "s").string() + " -q",
                           dir.path)
              .code == 0);
  const Session s = read_session(dir.path / "s");
  const truth::GroundTruth truth = truth::read_ground_truth(dir.path / "s");
  const Board board = load_board(dir.path / "s" / "board.json");
  std::vector<double> errors;
  for (const FrameRecord& f : s.frames) {
    const CameraModel& cam = truth.header.camera_of(f.camera);
    write_json_file(dir.path / "camera.json", json(cam));
    for (const bool with_board : {true, false}) {
      const auto r = test::run_btfkit("detect " + (s.dir / f.file).string() + " --camera " + (dir.path / "camera.json").string() +
                                          (with_board ? " --board " + (dir.path / "s" / "board.json").string() : "") + " --json",
                                      dir.path);
      INFO(f.file << (with_board ? " with the board" : " alone") << ": " << r.err);
      REQUIRE(r.code == 0);
      const json report = json::parse(r.out)["images"][0];
      // Exactly the board's tags, each once.
      std::vector<int> ids;
      for (const auto& t : report["tags"]) ids.push_back(t["id"]);
      std::vector<int> expected;
      for (const auto& t : board.tags) expected.push_back(t.id);
      std::sort(expected.begin(), expected.end());
      CHECK(ids == expected);
      const Eigen::Matrix3d& H = truth.frame(f.frame).homography;
      for (const auto& t : report["tags"]) {
        for (const double e : corner_errors_px(t, board, H, cam)) {
          if (with_board) errors.push_back(e);
          CHECK(e < 0.3);  // every corner; the median below is the measure
        }
        if (with_board) CHECK(t["used"] == true);
      }
      if (with_board) {
        CHECK(report["board"]["verdict"] == "accepted");
        CHECK(report["board"]["missing"].empty());
      }
    }
  }
  std::printf("btfkit detect: refined corners against the truth, median %.4f px over %zu corners\n", test::median(errors), errors.size());
  CHECK(errors.size() == 13 * board.tags.size() * 4);
  CHECK(test::median(errors) <= 0.03);  // 0.0190 px measured, as bench/rectify_accuracy measures rectify's

}

// The same on a small photo (640 x 480, the simulator's default lens), cheap enough for the
// sanitizer tree: the tags and their refined corners, the text report and the picture.
TEST_CASE("btfkit detect on a small simulated photo: the board's tags, the text report and the picture", "[cli][detect]") {
  test::TempDir dir("detect-small");
  REQUIRE(test::run_btfkit("sim --views 1 --lights 1 --supersampling 3 --out " + (dir.path / "s").string() + " -q", dir.path).code == 0);
  const Session s = read_session(dir.path / "s");
  const truth::GroundTruth truth = truth::read_ground_truth(dir.path / "s");
  const Board board = load_board(dir.path / "s" / "board.json");
  REQUIRE(s.frames.size() == 1);
  const fs::path photo = s.dir / s.frames.front().file;
  const CameraModel& cam = truth.header.camera_of(s.frames.front().camera);
  write_json_file(dir.path / "camera.json", json(cam));
  const auto r = test::run_btfkit("detect " + photo.string() + " --camera " + (dir.path / "camera.json").string() + " --board " +
                                      (dir.path / "s" / "board.json").string() + " --json",
                                  dir.path);
  INFO(r.err);
  REQUIRE(r.code == 0);
  const json report = json::parse(r.out)["images"][0];
  CHECK(report["tags"].size() == board.tags.size());
  CHECK(report["board"]["verdict"] == "accepted");
  const Eigen::Matrix3d& H = truth.frame(s.frames.front().frame).homography;
  for (const auto& t : report["tags"]) {
    CHECK(t["used"] == true);
    for (const double e : corner_errors_px(t, board, H, cam)) CHECK(e < 0.3);
  }

  // The text report and the picture.
  const auto text = test::run_btfkit("detect " + photo.string() + " --board " + (dir.path / "s" / "board.json").string() +
                                         " --draw " + (dir.path / "d.png").string(),
                                     dir.path);
  CHECK(text.code == 0);
  CHECK_THAT(text.out, Contains("16 tags detected") && Contains("rectify would accept it") && Contains("decoded as linear"));
  const Image drawn = load_image(dir.path / "d.png");
  CHECK(drawn.width == 640);
  CHECK(drawn.height == 480);
  long red = 0;  // the detector's quads
  for (size_t k = 0; k < size_t(drawn.width) * size_t(drawn.height); ++k)
    red += drawn.pixels[3 * k] > 0.8f && drawn.pixels[3 * k + 1] < 0.2f && drawn.pixels[3 * k + 2] < 0.2f;
  CHECK(red > 16 * 4 * 20);
}

TEST_CASE("btfkit detect: a photo without tags says so and exits non-zero, and bad input is a clear error", "[cli][detect][errors]") {
  test::TempDir dir("detect-none");
  save_image(Image(200, 150, 3, 0.5f), dir.path / "grey.png");
  const auto none = test::run_btfkit("detect " + (dir.path / "grey.png").string(), dir.path);
  CHECK(none.code == 1);
  CHECK_THAT(none.out, Contains("0 tags detected") && Contains("no tag36h11 tags found"));
  CHECK_THAT(none.err, Contains("1 of 1 photo without tags or unreadable"));
  const auto j = test::run_btfkit("detect " + (dir.path / "grey.png").string() + " --json", dir.path);
  CHECK(j.code == 1);
  CHECK(json::parse(j.out)["images"][0]["tags"].empty());

  std::ofstream(dir.path / "broken.png") << "not a png";
  const auto broken = test::run_btfkit("detect " + (dir.path / "broken.png").string() + " " + (dir.path / "grey.png").string(), dir.path);
  CHECK(broken.code == 1);
  CHECK_THAT(broken.err, Contains("broken.png") && Contains("2 of 2 photos"));
  CHECK_THAT(broken.out, Contains("grey.png"));  // the other photo is still reported

  const auto family = test::run_btfkit("detect " + (dir.path / "grey.png").string() + " --family tag99", dir.path);
  CHECK(family.code == 1);
  CHECK_THAT(family.err, StartsWith("btfkit: error: ") && Contains("tag99"));
  const auto draw = test::run_btfkit("detect " + (dir.path / "grey.png").string() + " --draw out.jpg", dir.path);
  CHECK(draw.code == 1);
  CHECK_THAT(draw.err, Contains("--draw takes a .png"));
  CHECK_FALSE(fs::exists(dir.path / "out.jpg"));
}
