// The simulated calibration capture: its truth against projections computed here by hand, the
// target inside every photo, poses spread over the field of view, photos that decode as the
// config says, and a folder never overwritten.
#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "core/atomic_file.hpp"
#include "core/error.hpp"
#include "core/image.hpp"
#include "sim/calibration_capture.hpp"
#include "support/sim_fixture.hpp"

using namespace btfkit;
using namespace btfkit::sim;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

// Six photos at 320 x 240 through a wide lens with strong barrel distortion, of a 4 x 3 tag grid.
SimConfig small_calibration_config() {
  SimConfig c = test::small_sim_config();
  c.camera.supersampling = 2;
  c.camera.focal_px = 300;
  c.camera.distortion = {-0.2, 0.05, 0, 3e-4, -2e-4};
  CalibrationCaptureConfig cal;
  cal.photos = 6;
  cal.grid.columns = 4;
  cal.grid.rows = 3;
  c.calibration = cal;
  return c;
}

Eigen::Vector3d in_camera(const CameraPose& pose, const Eigen::Vector2d& mm) {
  return pose.R * Eigen::Vector3d(mm.x(), mm.y(), 0) + pose.t;
}

Eigen::Vector2d distorted_pixel(const CameraModel& m, const CameraPose& pose, const Eigen::Vector2d& mm) {
  const Eigen::Vector3d X = in_camera(pose, mm);
  const Eigen::Vector2d d = m.distort({X.x() / X.z(), X.y() / X.z()});
  return {m.fx * d.x() + m.cx, m.fy * d.y() + m.cy};
}

// The printed sheet of a tag grid, from the board alone: each tag's bitmap reaches beyond its black
// border by one cell (tag36h11: 10 cells across, 8 inside the border), then 10 mm of paper.
RectMm grid_sheet(const Board& b) {
  RectMm r{1e9, 1e9, -1e9, -1e9};
  for (const auto& t : b.tags) {
    const double cell = (t.corners_mm[1] - t.corners_mm[0]).norm() / 8;
    for (const auto& q : t.corners_mm) {
      r.x0 = std::min(r.x0, q.x() - cell - 10), r.y0 = std::min(r.y0, q.y() - cell - 10);
      r.x1 = std::max(r.x1, q.x() + cell + 10), r.y1 = std::max(r.y1, q.y() + cell + 10);
    }
  }
  return r;
}

std::map<std::string, std::string> folder_contents(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) files[fs::relative(e.path(), dir).string()] = read_file(e.path());
  return files;
}

double tilt_deg(const CameraPose& p) {  // between the target's normal and the optical axis
  return std::acos(std::clamp(-p.R(2, 2), -1.0, 1.0)) * 180 / 3.14159265358979323846;
}

}  // namespace

TEST_CASE("calibration capture: the truth is the projection of the target through the true pose and K", "[sim][calibration][capture]") {
  test::TempDir dir("calibration");
  const SimConfig c = small_calibration_config();
  const auto summary = run_calibration_capture(c, dir / "cal", {.enabled = false});
  CHECK(summary.photos == 6);
  CHECK(summary.target == "grid");
  const CalibrationTruth truth = read_calibration_truth(dir / "cal");
  CHECK(nlohmann::json(truth.camera) == nlohmann::json(c.camera.model()));
  CHECK(nlohmann::json(truth.board) == nlohmann::json(make_tag_grid_board(c.calibration->grid)));
  CHECK(truth.bit_depth == 16);
  CHECK(truth.transfer == Transfer::Linear);
  CHECK(truth.generator.at("config").at("calibration").at("photos") == 6);
  REQUIRE(truth.photos.size() == 6);
  const CameraModel& m = truth.camera;
  for (size_t k = 0; k < truth.photos.size(); ++k) {
    const CalibrationPhotoTruth& p = truth.photos[k];
    char name[32];
    std::snprintf(name, sizeof name, "photos/%06zu.png", k);
    CHECK(p.file == name);
    CHECK(p.homography(2, 2) == 1.0);
    for (const auto& tag : truth.board.tags)
      for (const auto& q : tag.corners_mm) {
        const Eigen::Vector3d X = in_camera(p.pose, q);
        REQUIRE(X.z() > 0);
        const Eigen::Vector2d by_hand(m.fx * X.x() / X.z() + m.cx, m.fy * X.y() / X.z() + m.cy);
        CHECK((p.homography * Eigen::Vector3d(q.x(), q.y(), 1)).hnormalized().isApprox(by_hand, 1e-12));
        CHECK((truth.distorted_pixel(k, q) - distorted_pixel(m, p.pose, q)).norm() < 1e-9);
      }
  }
}

TEST_CASE("calibration capture: every photo shows the whole target, and the poses spread over the image", "[sim][calibration][capture]") {
  test::TempDir dir("calibration-spread");
  const SimConfig c = small_calibration_config();
  run_calibration_capture(c, dir / "cal", {.enabled = false});
  const CalibrationTruth truth = read_calibration_truth(dir / "cal");
  const CameraModel& m = truth.camera;
  const RectMm sheet = grid_sheet(truth.board);
  const Eigen::Vector2d sheet_centre((sheet.x0 + sheet.x1) / 2, (sheet.y0 + sheet.y1) / 2);
  const Eigen::Vector2d image_centre((m.width - 1) / 2.0, (m.height - 1) / 2.0);
  std::vector<double> tilts, distances;
  std::map<int, int> quadrants;
  Eigen::Vector2d lo(1e9, 1e9), hi(-1e9, -1e9);  // over every tag corner of every photo
  for (const auto& p : truth.photos) {
    // The sheet's outline, finely sampled (the lens bends straight edges), inside the image with
    // the configured margin.
    const Eigen::Vector2d corners[4] = {{sheet.x0, sheet.y0}, {sheet.x1, sheet.y0}, {sheet.x1, sheet.y1}, {sheet.x0, sheet.y1}};
    double closest = 1e9;
    for (int e = 0; e < 4; ++e)
      for (int k = 0; k < 64; ++k) {
        const Eigen::Vector2d q = corners[e] + (corners[(e + 1) % 4] - corners[e]) * (k / 64.0);
        const Eigen::Vector2d px = distorted_pixel(m, p.pose, q);
        closest = std::min({closest, px.x() + 0.5, px.y() + 0.5, m.width - 0.5 - px.x(), m.height - 0.5 - px.y()});
      }
    CHECK(closest >= c.calibration->margin_px - 0.05);  // the planner samples the edges more coarsely
    for (const auto& tag : truth.board.tags)
      for (const auto& q : tag.corners_mm) {
        const Eigen::Vector2d px = distorted_pixel(m, p.pose, q);
        lo = lo.cwiseMin(px), hi = hi.cwiseMax(px);
      }
    const Eigen::Vector2d centre = distorted_pixel(m, p.pose, sheet_centre);
    ++quadrants[(centre.x() > image_centre.x() ? 1 : 0) + (centre.y() > image_centre.y() ? 2 : 0)];
    tilts.push_back(tilt_deg(p.pose));
    distances.push_back(in_camera(p.pose, sheet_centre).norm());
    // The target faces the camera.
    CHECK(p.pose.R.col(2).dot(-in_camera(p.pose, sheet_centre).normalized()) > std::cos(80 * 3.14159265358979323846 / 180));
  }
  CHECK(quadrants.size() == 4);  // target centres in all four quadrants of the image
  const auto [tmin, tmax] = std::minmax_element(tilts.begin(), tilts.end());
  INFO("tilts from " << *tmin << " to " << *tmax << " deg");
  CHECK(*tmin < 5.0);                                     // one nearly square on
  CHECK(*tmax > 30.0);                                    // and strongly tilted ones
  CHECK(*tmax <= c.calibration->tilt_max_deg + 1e-9);
  CHECK(std::count_if(tilts.begin(), tilts.end(), [](double t) { return t >= 15; }) >= 4);
  const auto [dmin, dmax] = std::minmax_element(distances.begin(), distances.end());
  CHECK(*dmax / *dmin > 1.2);
  // Tag corners reach into every corner region of the image (within 15% of each border).
  INFO("tag corners span " << lo.transpose() << " to " << hi.transpose());
  CHECK(lo.x() < 0.15 * m.width);
  CHECK(lo.y() < 0.15 * m.height);
  CHECK(hi.x() > 0.85 * m.width);
  CHECK(hi.y() > 0.85 * m.height);
}

TEST_CASE("calibration capture: photos decode to the configured size, with the paper at the white level", "[sim][calibration][capture]") {
  test::TempDir dir("calibration-photos");
  SimConfig c = small_calibration_config();
  c.calibration->photos = 3;
  run_calibration_capture(c, dir / "cal", {.enabled = false});
  const CalibrationTruth truth = read_calibration_truth(dir / "cal");
  const Board& b = truth.board;
  for (size_t k = 0; k < truth.photos.size(); ++k) {
    const Image img = load_image(dir / "cal" / truth.photos[k].file, {.transfer = truth.transfer});
    CHECK(img.width == 320);
    CHECK(img.height == 240);
    CHECK(img.channels == 3);
    // Paper midway between horizontally neighbouring tags, and ink at the tags' border corners.
    for (const auto& t : b.tags) {
      const BoardTag* right = b.find_tag(t.id + 1);
      if (!right || right->corners_mm[0].y() != t.corners_mm[0].y()) continue;
      const Eigen::Vector2d paper = (t.corners_mm[1] + right->corners_mm[0]) / 2 + Eigen::Vector2d(0, 4);
      const Eigen::Vector2d px = distorted_pixel(truth.camera, truth.photos[k].pose, paper);
      CHECK(img.at(int(std::lround(px.x())), int(std::lround(px.y())), 1) == Approx(c.calibration->white_level).epsilon(0.12));
      const Eigen::Vector2d ink = t.corners_mm[0] + (t.corners_mm[2] - t.corners_mm[0]) / 16;  // border cell centre
      const Eigen::Vector2d ipx = distorted_pixel(truth.camera, truth.photos[k].pose, ink);
      CHECK(img.at(int(std::lround(ipx.x())), int(std::lround(ipx.y())), 1) < 0.15);
    }
  }
  // 8-bit sRGB photos, as an 8-bit camera that applies the curve stores them.
  c.sensor.bit_depth = 8;
  c.sensor.transfer = Transfer::SRGB;
  c.calibration->photos = 1;
  run_calibration_capture(c, dir / "cal8", {.enabled = false});
  const CalibrationTruth t8 = read_calibration_truth(dir / "cal8");
  CHECK(t8.bit_depth == 8);
  CHECK(t8.transfer == Transfer::SRGB);
  const Image img8 = load_image(dir / "cal8" / t8.photos[0].file, {.transfer = Transfer::Linear});
  const Eigen::Vector2d centre = distorted_pixel(t8.camera, t8.photos[0].pose, Eigen::Vector2d(
      (b.sample.x0 + b.sample.x1) / 2, (b.sample.y0 + b.sample.y1) / 2));  // paper in the central gap
  // Stored with the sRGB curve: the raw code value of the white level is linear_to_srgb(0.75).
  CHECK(img8.at(int(std::lround(centre.x())), int(std::lround(centre.y())), 1) ==
        Approx(linear_to_srgb(float(c.calibration->white_level))).epsilon(0.08));
}

TEST_CASE("calibration capture: a folder holding a capture is refused and left as it was", "[sim][calibration][capture]") {
  test::TempDir dir("calibration-twice");
  SimConfig c = small_calibration_config();
  c.calibration->photos = 2;
  run_calibration_capture(c, dir / "cal", {.enabled = false});
  const auto before = folder_contents(dir / "cal");
  REQUIRE(before.size() == 4);  // board.json, truth.json, two photos
  c.calibration->seed = 2;  // another capture into the same folder
  CHECK_THROWS_WITH(run_calibration_capture(c, dir / "cal", {.enabled = false}), Contains("already holds a calibration capture"));
  CHECK(folder_contents(dir / "cal") == before);
  // An unfinished capture (killed before truth.json) is refused too; so is a capture session.
  fs::create_directories(dir / "unfinished" / "photos");
  CHECK_THROWS_WITH(run_calibration_capture(c, dir / "unfinished", {.enabled = false}), Contains("photos"));
  fs::create_directories(dir / "session");
  write_file_atomically(dir / "session" / "session.json", "{}");
  CHECK_THROWS_WITH(run_calibration_capture(c, dir / "session", {.enabled = false}), Contains("capture session"));
  CHECK_THROWS_AS(read_calibration_truth(dir / "unfinished"), FileError);
}

TEST_CASE("calibration capture: each target kind, and nothing written for a target that cannot fit", "[sim][calibration][capture]") {
  test::TempDir dir("calibration-kinds");
  SimConfig c = small_calibration_config();
  c.calibration->photos = 2;
  for (const auto kind : {CalibrationTargetKind::RingBoard, CalibrationTargetKind::Chessboard}) {
    c.calibration->target = kind;
    const std::string name = calibration_target_name(kind);
    const auto s = run_calibration_capture(c, dir / name, {.enabled = false});
    CHECK(s.target == name);
    const CalibrationTruth t = read_calibration_truth(dir / name);
    CHECK(t.photos.size() == 2);
    CHECK(nlohmann::json(t.board) == nlohmann::json(calibration_target(c)));
    CHECK(t.board.is_chessboard() == (kind == CalibrationTargetKind::Chessboard));
  }
  c.calibration->distance_mm = {20, 30};  // far too close for the chessboard to fit
  CHECK_THROWS_WITH(run_calibration_capture(c, dir / "too-close", {.enabled = false}), Contains("does not fit"));
  CHECK_FALSE(fs::exists(dir / "too-close"));
  SimConfig none = test::small_sim_config();
  CHECK_THROWS_WITH(run_calibration_capture(none, dir / "none", {.enabled = false}), Contains("no calibration section"));
}
