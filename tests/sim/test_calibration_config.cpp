// The calibration section of the sim config: defaults, round trip, errors that name the field,
// the example configs, and pose plans that are reproducible.
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "core/error.hpp"
#include "core/json_io.hpp"
#include "sim/calibration_capture.hpp"
#include "sim/calibration_poses.hpp"
#include "sim/scene.hpp"
#include "support/sim_fixture.hpp"

using namespace btfkit;
using namespace btfkit::sim;
using Catch::Matchers::Contains;

namespace {

SimConfig with_calibration(const char* calibration_json) {
  SimConfig c;
  update_from_json(c, nlohmann::json::parse(std::string(R"({"calibration": )") + calibration_json + "}"));
  return c;
}

}  // namespace

TEST_CASE("calibration config: an empty section is a capture with the documented defaults", "[sim][calibration][config]") {
  const SimConfig c = with_calibration("{}");
  REQUIRE(c.calibration);
  const CalibrationCaptureConfig& k = *c.calibration;
  CHECK(k.photos == 20);
  CHECK(k.target == CalibrationTargetKind::TagGrid);
  CHECK(k.chessboard.columns == 9);
  CHECK(k.chessboard.rows == 6);
  CHECK(k.chessboard.square_mm == 25);
  CHECK(k.grid.columns == 7);
  CHECK(k.grid.rows == 5);
  CHECK(k.tilt_max_deg == 45);
  CHECK(k.distance_mm.empty());
  CHECK_NOTHROW(c.validate());
  const SimConfig plain;
  CHECK_FALSE(plain.calibration.has_value());  // no section: a capture session
}

TEST_CASE("calibration config: JSON round trip keeps every setting", "[sim][calibration][config]") {
  SimConfig c = with_calibration(R"({"photos": 7, "target": "chessboard", "chessboard": {"columns": 7, "rows": 4, "square_mm": 30},
      "grid": {"columns": 3, "rows": 2, "tag_size_mm": 12, "gap_mm": 4, "family": "tag36h11", "first_id": 5},
      "tilt_max_deg": 30, "roll_max_deg": 10, "distance_mm": [400, 700], "margin_px": 3, "white_level": 0.6, "seed": 9})");
  const nlohmann::json j = c;
  SimConfig r;
  update_from_json(r, j);
  CHECK(nlohmann::json(r) == j);
  CHECK(r.calibration->target == CalibrationTargetKind::Chessboard);
  CHECK(r.calibration->distance_mm == std::vector<double>{400, 700});
  CHECK(r.calibration->grid.first_id == 5);
  CHECK(r.calibration->seed == 9);
}

TEST_CASE("calibration config: bad fields are errors naming the field", "[sim][calibration][config]") {
  CHECK_THROWS_WITH(with_calibration(R"({"photoz": 3})"), Contains("unknown field 'calibration.photoz'"));
  CHECK_THROWS_WITH(with_calibration(R"({"chessboard": {"colums": 9}})"), Contains("unknown field 'calibration.chessboard.colums'"));
  CHECK_THROWS_WITH(with_calibration(R"({"grid": {"tag_size": 9}})"), Contains("unknown field 'calibration.grid.tag_size'"));
  CHECK_THROWS_WITH(with_calibration(R"({"photos": "many"})"), Contains("calibration.photos"));
  CHECK_THROWS_WITH(with_calibration(R"({"target": "circles"})"), Contains("calibration.target"));
  CHECK_THROWS_WITH(with_calibration("[1, 2]"), Contains("calibration must be an object"));
  const std::pair<const char*, const char*> invalid[] = {
      {R"({"photos": 0})", "calibration.photos"},
      {R"({"tilt_max_deg": 80})", "calibration.tilt_max_deg"},
      {R"({"roll_max_deg": -1})", "calibration.roll_max_deg"},
      {R"({"distance_mm": [600, 300]})", "calibration.distance_mm"},
      {R"({"distance_mm": [300]})", "calibration.distance_mm"},
      {R"({"margin_px": -2})", "calibration.margin_px"},
      {R"({"white_level": 1.5})", "calibration.white_level"},
      {R"({"target": "chessboard", "chessboard": {"columns": 1}})", "calibration.chessboard"},
      {R"({"target": "grid", "grid": {"gap_mm": 1}})", "calibration.grid"},
  };
  for (const auto& [json, field] : invalid) {
    INFO(json);
    const SimConfig c = with_calibration(json);
    CHECK_THROWS_WITH(c.validate(), Contains(field));
  }
}

TEST_CASE("calibration config: the example configs load, validate and fit their targets", "[sim][calibration][config][examples]") {
  for (const char* name : {"calibration.json", "calibration-chessboard.json"}) {
    INFO(name);
    SimConfig c;
    update_from_json(c, read_json_file(std::string(BTFKIT_SOURCE_DIR) + "/examples/sim/" + name));
    REQUIRE_NOTHROW(c.validate());
    REQUIRE(c.calibration);
    CHECK(c.calibration->photos == 20);
    const CameraModel m = c.camera.model();
    CHECK(m.width == 1280);
    CHECK(m.height == 960);
    CHECK(m.distortion.k1 == -0.25);
    CHECK(m.distortion.k2 != 0);
    CHECK(m.distortion.p1 != 0);
    CHECK(m.distortion.p2 != 0);
    CHECK(c.sensor.noise);
    CHECK(c.camera.blur_sigma_px > 0);
    const Board target = calibration_target(c);
    if (c.calibration->target == CalibrationTargetKind::Chessboard) {
      CHECK(target.chessboard->columns == 9);
      CHECK(target.chessboard->rows == 6);
      CHECK(target.chessboard->square_mm == 25);
    }
    const Scene scene(target);
    CHECK(plan_calibration_poses(m, scene.sheet(), *c.calibration).size() == 20);
  }
}

TEST_CASE("calibration poses: the same seed plans the same poses, another seed others", "[sim][calibration]") {
  CalibrationCaptureConfig k;
  k.photos = 5;
  const CameraModel m = test::small_sim_config().camera.model();
  const RectMm sheet{-60, -40, 60, 40};
  const auto a = plan_calibration_poses(m, sheet, k), b = plan_calibration_poses(m, sheet, k);
  k.seed = 2;
  const auto other = plan_calibration_poses(m, sheet, k);
  REQUIRE(a.size() == 5);
  for (size_t i = 0; i < a.size(); ++i) {
    CHECK(a[i].R == b[i].R);
    CHECK(a[i].t == b[i].t);
    CHECK(!a[i].R.isApprox(other[i].R, 1e-6));
    CHECK(outline_in_image(m, a[i], sheet, k.margin_px));
  }
  // The automatic distances: square on, the sheet fills 80% (near) and 40% (far) of the image.
  const auto range = calibration_distance_range(m, sheet, k);
  CHECK(range[0] == Approx(m.fx * 120 / (0.8 * m.width)));
  CHECK(range[1] == Approx(2 * range[0]));
}
