// Every stage of rectifying a photo fails into a verdict of its own, never an exception: detection,
// the refinement (the DLT kept), the warp, and, in a batch, the comparison with the ground truth
// (which keeps the accepted texture). Reading is tested in test_rectify_sim.cpp.
#include <fstream>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "core/session.hpp"
#include "rectify/batch.hpp"
#include "sim/sim_capture.hpp"
#include "support/sim_fixture.hpp"
#include "truth/ground_truth.hpp"

using namespace btfkit;
using namespace btfkit::rectify;
using Catch::Matchers::Contains;
using Catch::Matchers::StartsWith;
namespace fs = std::filesystem;

namespace {

// One view from above, two LEDs: two frames of one view.
struct Capture {
  test::TempDir dir{"stage-verdicts"};
  Session session;
  truth::GroundTruth truth;
  Capture() {
    sim::SimConfig c = test::small_sim_config();
    c.camera.width = 640;
    c.camera.height = 480;
    c.camera.supersampling = 2;
    c.views.rings = {{0, 1, 0}};
    c.dome.layout = {2, 30, {}};
    sim::run_sim_capture(c, dir.path / "s", {.enabled = false});
    session = read_session(dir.path / "s");
    truth = truth::read_ground_truth(dir.path / "s");
  }
};

const Capture& capture() {
  static const Capture c;
  return c;
}

RectifiedSetHeader header_of(const Capture& c) {
  RectifiedSetHeader h;
  h.source_kind = "session";
  h.source = c.session.dir.string();
  h.board = c.session.board;
  h.texture = c.truth.header.texture;
  h.cameras = session_camera_models(c.session.header);
  h.camera_source = "session";
  return h;
}

// records.jsonl as written, by index.
std::map<long, nlohmann::json> records_of(const fs::path& set) {
  std::map<long, nlohmann::json> out;
  std::ifstream in(set / "records.jsonl");
  for (std::string line; std::getline(in, line);)
    if (!line.empty()) {
      const nlohmann::json j = nlohmann::json::parse(line);
      out[j.at("index").get<long>()] = j;
    }
  return out;
}

Eigen::Matrix3d homography_of(const nlohmann::json& record) {
  Eigen::Matrix3d H;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) H(r, c) = record.at("homography").at(size_t(r)).at(size_t(c)).get<double>();
  return H;
}

BatchOptions quiet() {
  BatchOptions b;
  b.progress.enabled = false;
  return b;
}

}  // namespace

TEST_CASE("rectify: a photo too small to measure is a detection failure, not an exception", "[rectify][verdict]") {
  const Board board = make_ring_board({});
  Rectifier r(board, std::nullopt, TextureFrame{board.sample, 2}, {});
  RectifiedImage out;
  REQUIRE_NOTHROW(out = r.rectify(Image(20, 20, 3, 0.5f)));
  CHECK_FALSE(out.quality.accepted);
  CHECK_THAT(out.quality.reason, StartsWith("detection failed: ") && Contains("20x20") && Contains("too small"));
}

TEST_CASE("rectify: a warp that cannot be done is a verdict, not an exception", "[rectify][verdict]") {
  const Capture& c = capture();
  const CameraModel& cam = c.session.header.cameras[0].model;
  Rectifier r(c.session.board, cam, c.truth.header.texture, {});
  const Image photo = load_image(c.session.dir / c.session.frames[0].file);
  REQUIRE(r.measure(photo, &cam).quality.accepted);
  const Image wrong(photo.width / 2, photo.height, 1, 1.0f);  // a validity image of another size
  RectifiedImage out;
  REQUIRE_NOTHROW(out = r.rectify(photo, &cam, &wrong));
  CHECK_FALSE(out.quality.accepted);
  CHECK_THAT(out.quality.reason, StartsWith("warp failed: ") && Contains("validity"));
  CHECK(out.texture.empty());
}

TEST_CASE("batch: a failed truth comparison keeps the accepted texture and says why", "[rectify][verdict][batch]") {
  const Capture& c = capture();
  REQUIRE(c.session.frames.size() == 2);
  truth::GroundTruth truth = c.truth;
  const long lost = c.session.frames[0].frame, kept = c.session.frames[1].frame;
  truth.frames.erase(lost);  // its truth record is missing: the comparison cannot be made
  test::TempDir out("stage-verdicts-truth");
  const BatchSummary s = rectify_batch(inputs_from_session(c.session), header_of(c), out.path / "r", {}, quiet(), &truth);
  CHECK(s.accepted == 2);
  auto records = records_of(out.path / "r");
  REQUIRE(records.size() == 2);
  const nlohmann::json& a = records.at(lost);
  CHECK(a.at("verdict") == "accepted");
  CHECK(a.at("reason") == "");
  CHECK(a.at("truth").is_null());
  REQUIRE(a.contains("truth_error"));
  REQUIRE(a.at("truth_error").is_string());
  CHECK_THAT(a.at("truth_error").get<std::string>(),
             StartsWith("truth comparison failed: ") && Contains("no record for frame " + std::to_string(lost)));
  CHECK(fs::exists(out.path / "r" / a.at("texture").get<std::string>()));
  CHECK(fs::exists(out.path / "r" / a.at("mask").get<std::string>()));
  const nlohmann::json& b = records.at(kept);
  CHECK(b.at("verdict") == "accepted");
  CHECK(b.at("truth").at("homography_error_px").get<double>() < 0.1);
  CHECK(b.value("truth_error", nlohmann::json()).is_null());
  // The set reads back with the comparison's error.
  const RectifiedSet set = read_rectified_set(out.path / "r");
  for (const RectifiedRecord& r : set.records)
    CHECK(r.truth_error.empty() == (r.index == kept));
}

TEST_CASE("batch: a refinement Ceres refuses keeps the DLT, and the record says why", "[rectify][verdict][batch]") {
  const Capture& c = capture();
  const auto inputs = inputs_from_session(c.session);
  test::TempDir out("stage-verdicts-ceres");
  RectifyOptions dlt_only;
  dlt_only.refine_homography = false;
  RectifyOptions refused;
  refused.refine.max_iterations = -1;  // Ceres refuses the options: every refinement fails
  for (bool per_frame : {false, true}) {
    BatchOptions b = quiet();
    b.per_frame = per_frame;
    const std::string tag = per_frame ? "-frame" : "-view";
    rectify_batch(inputs, header_of(c), out.path / ("normal" + tag), {}, b);
    rectify_batch(inputs, header_of(c), out.path / ("dlt" + tag), dlt_only, b);
    rectify_batch(inputs, header_of(c), out.path / ("refused" + tag), refused, b);
    const auto normal = records_of(out.path / ("normal" + tag));
    const auto dlt = records_of(out.path / ("dlt" + tag));
    const auto failed = records_of(out.path / ("refused" + tag));
    REQUIRE(failed.size() == 2);
    for (const auto& [index, r] : failed) {
      INFO((per_frame ? "per frame" : "per view") << ", frame " << index);
      REQUIRE(r.contains("refinement"));
      CHECK(normal.at(index).at("refinement") == "ceres");
      CHECK(dlt.at(index).at("refinement") == "dlt");
      CHECK_THAT(r.at("refinement").get<std::string>(), StartsWith("dlt (ceres failed: ") && Contains("max_num_iterations"));
      CHECK(r.at("verdict") == "accepted");
      // The DLT's homography, exactly; the refined one differs from it.
      CHECK(homography_of(r) == homography_of(dlt.at(index)));
      CHECK(homography_of(normal.at(index)) != homography_of(dlt.at(index)));
      CHECK(r.at("pose").is_null());  // the pose refinement failed too: no pose rather than a wrong one
      CHECK_FALSE(normal.at(index).at("pose").is_null());
    }
  }
}
