// One lens model per camera and a measured pose per photo, against the simulator's ground truth:
// a rig whose cameras differ is rectified as accurately as one whose cameras are identical when
// each frame uses its own camera's model, and visibly worse with one shared model; measured view
// directions track the true ones where the rig's nominal directions do not, and a direction that
// is off the nominal one by more than the tolerance is flagged.
#include <algorithm>
#include <fstream>

#include <Eigen/Geometry>
#include <catch2/catch.hpp>

#include "core/direction.hpp"
#include "core/error.hpp"
#include "core/session.hpp"
#include "rectify/batch.hpp"
#include "rectify/pose.hpp"
#include "rectify/view_directions.hpp"
#include "sim/sim_capture.hpp"
#include "support/sim_fixture.hpp"
#include "truth/ground_truth.hpp"

using namespace btfkit;
using namespace btfkit::rectify;
namespace fs = std::filesystem;

namespace {

// 640 x 480, one light, views at the normal, 35 and 60 degrees (off the board's axes).
sim::SimConfig rig_config() {
  sim::SimConfig c = test::small_sim_config();
  c.material.name = "coins";
  c.camera.width = 640;
  c.camera.height = 480;
  c.camera.supersampling = 3;
  c.views.rings = {{0, 1, 0}, {35, 3, 20}, {60, 3, 50}};
  c.dome.layout = {1, 30, {}};
  return c;
}

struct Capture {
  test::TempDir dir{"rectify-cameras"};
  Session session;
  truth::GroundTruth truth;
  explicit Capture(const sim::SimConfig& c) {
    sim::run_sim_capture(c, dir.path / "s", {.enabled = false});
    session = read_session(dir.path / "s");
    truth = truth::read_ground_truth(dir.path / "s");
  }
  // Rectifies every frame; `shared`: one model for every camera instead of each camera's own.
  BatchSummary rectify(const std::string& out, const std::optional<CameraModel>& shared = std::nullopt,
                       std::vector<BatchInput> inputs = {}, double max_view_deviation_deg = 2) const {
    RectifiedSetHeader h;
    h.source_kind = "session";
    h.source = session.dir.string();
    h.board = session.board;
    h.texture = truth.header.texture;
    h.cameras = session_camera_models(session.header, shared);
    h.camera_source = shared ? "file" : "session";
    if (inputs.empty()) inputs = inputs_from_session(session);
    BatchOptions b;
    b.progress.enabled = false;
    b.max_view_deviation_deg = max_view_deviation_deg;
    b.force = true;
    return rectify_batch(inputs, h, dir.path / out, {}, b, &truth);
  }
};

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? NAN : v[v.size() / 2];
}

std::vector<double> truth_values(const BatchSummary& s, const char* key) {
  std::vector<double> v;
  for (const auto& r : s.records) v.push_back(r.truth.at(key).get<double>());
  return v;
}

// theta of the frame's true view direction.
double true_theta_deg(const Capture& c, long frame) {
  return rad_to_deg(spherical_from_direction(c.truth.frame(frame).view_dir).theta);
}

}  // namespace

TEST_CASE("cameras that differ: each frame with its own model is as accurate as identical cameras, a shared model is not",
          "[rectify][cameras]") {
  sim::SimConfig identical = rig_config();
  sim::SimConfig differing = identical;
  differing.camera.variation = {0.01, 5, 0.03, 0, 0};  // focal 1%, principal point 5 px, k1 0.03 (1 sigma)
  const Capture one(identical), many(differing);
  REQUIRE(many.truth.header.cameras.size() == 7);
  REQUIRE(many.truth.header.camera_of("cam3").fx != many.truth.header.camera_of("cam0").fx);

  const BatchSummary single = one.rectify("r");
  const BatchSummary own = many.rectify("own");
  const BatchSummary shared = many.rectify("shared", many.session.header.cameras[0].model);
  for (const auto* s : {&single, &own, &shared}) {
    std::string verdicts;
    for (const auto& r : s->records) {
      verdicts += r.source + ": " + (r.accepted ? "accepted" : r.reason) + ", " + std::to_string(r.quality.tags_detected) + " tags detected";
      for (const auto& t : r.quality.rejected_tags) verdicts += "; tag " + std::to_string(t.id) + " " + t.why;
      verdicts += "\n";
    }
    INFO(verdicts);
    REQUIRE(s->accepted == 7);
  }

  // Records name the camera that took them; the set holds every camera's model.
  for (const auto& r : own.records) {
    const auto it = std::find_if(many.session.frames.begin(), many.session.frames.end(),
                                 [&](const FrameRecord& f) { return f.frame == r.index; });
    REQUIRE(it != many.session.frames.end());
    CHECK(r.camera == it->camera);
  }
  const RectifiedSet set = read_rectified_set(many.dir.path / "own");
  REQUIRE(set.header.cameras.size() == 7);
  CHECK(set.header.camera_of("cam5")->fx == many.session.header.camera("cam5").model.fx);
  CHECK(set.header.camera_source == "session");
  for (const auto& r : set.records) CHECK(r.camera == "cam" + std::to_string(r.index));  // one camera per view

  const double h_single = median(truth_values(single, "homography_error_px"));
  const double h_own = median(truth_values(own, "homography_error_px"));
  const double h_shared = median(truth_values(shared, "homography_error_px"));
  const double v_own = median(truth_values(own, "view_dir_error_deg"));
  const double v_shared = median(truth_values(shared, "view_dir_error_deg"));
  INFO("homography error median: identical cameras " << h_single << " px, own models " << h_own
       << " px, one shared model " << h_shared << " px; view direction error median: own " << v_own
       << " deg, shared " << v_shared << " deg");
  CHECK(h_own <= 1.5 * h_single + 0.002);
  CHECK(h_shared > 2 * h_own);
  CHECK(v_shared > 10 * v_own);
  CHECK(v_shared > 0.1);
  // The shared model cannot explain the corners as well with a pose as with a free homography.
  double pose_excess_own = 0, pose_excess_shared = 0;
  for (const auto& r : own.records) pose_excess_own = std::max(pose_excess_own, r.pose_rms_px - r.quality.rms_px);
  for (const auto& r : shared.records) pose_excess_shared = std::max(pose_excess_shared, r.pose_rms_px - r.quality.rms_px);
  CHECK(pose_excess_shared > pose_excess_own);
}

TEST_CASE("jittered rig: measured view directions track the truth, nominal ones do not, deviations are flagged",
          "[rectify][pose][cameras]") {
  sim::SimConfig c = rig_config();
  c.camera.pose_jitter_deg = 1.5;
  c.camera.pose_jitter_mm = 5;
  c.views.rings = {{0, 1, 0}, {30, 4, 20}, {60, 4, 60}};
  static const Capture cap(c);  // Catch runs the case once per section
  const BatchSummary s = cap.rectify("r");
  REQUIRE(s.accepted == 9);
  REQUIRE(s.measured_poses == 9);
  int nominal_off = 0;
  for (const auto& r : s.records) {
    const double measured = r.truth.at("view_dir_error_deg"), nominal = r.truth.at("view_dir_nominal_error_deg");
    const double theta = true_theta_deg(cap, r.index);
    INFO("frame " << r.index << " (theta " << theta << "): measured " << measured << " deg, nominal " << nominal
                  << " deg from the truth");
    // At the normal the pose is least determined (tilt trades against sideways shift); at 640 x
    // 480 with corners good to ~0.04 px that costs about 0.1 degrees (docs/rectify.md).
    CHECK(measured < (theta < 5 ? 0.15 : 0.05));
    nominal_off += nominal > 0.3;
    // The reported deviation is the nominal direction's true error, to the measurement's accuracy.
    CHECK(*r.view_deviation_deg() == Approx(nominal).margin(measured + 1e-9));
    CHECK(r.truth.at("camera_centre_error_mm").get<double>() < (theta < 5 ? 1.0 : 0.3));
  }
  CHECK(nominal_off >= 7);  // of 9: the rig's jitter is visible in the nominal directions
  CHECK(s.view_deviating.empty());  // all within 2 degrees

  SECTION("a frame whose nominal direction is 3 degrees off (a wrong rig file) is flagged, and only it") {
    std::vector<BatchInput> inputs = inputs_from_session(cap.session);
    BatchInput& bad = inputs.at(4);
    const Eigen::Vector3d axis = bad.context.view_dir->cross(Eigen::Vector3d::UnitZ()).normalized();
    bad.context.view_dir = Eigen::AngleAxisd(deg_to_rad(3), axis) * *bad.context.view_dir;
    const BatchSummary flagged = cap.rectify("wrong", std::nullopt, inputs);
    REQUIRE(flagged.view_deviating.size() == 1);
    CHECK(flagged.view_deviating[0] == bad.index);
    CHECK(flagged.accepted == 9);  // a flag, never a rejection
    // A tighter tolerance flags exactly the frames whose true deviation exceeds it: take one in
    // the middle of the widest gap between the frames' true deviations.
    std::vector<double> offs = truth_values(s, "view_dir_nominal_error_deg");
    std::sort(offs.begin(), offs.end());
    size_t gap = 1;
    for (size_t k = 1; k < offs.size(); ++k)
      if (offs[k] - offs[k - 1] > offs[gap] - offs[gap - 1]) gap = k;
    const double tol = (offs[gap] + offs[gap - 1]) / 2;
    const BatchSummary tight = cap.rectify("tight", std::nullopt, {}, tol);
    std::vector<long> expected;
    for (const auto& r : s.records) {
      const double truth_off = r.truth.at("view_dir_nominal_error_deg");
      REQUIRE(std::abs(truth_off - tol) > r.truth.at("view_dir_error_deg").get<double>());  // the truth decides
      if (truth_off > tol) expected.push_back(r.index);
    }
    CHECK(tight.view_deviating == expected);
    CHECK_FALSE(expected.empty());
  }

  SECTION("the model's view directions: per view, the mean of its images' measured directions") {
    const RectifiedSet set = read_rectified_set(cap.dir.path / "r");
    const ModelViewDirections m = model_view_directions(set.records, DirectionSource::Measured);
    const ModelViewDirections n = model_view_directions(set.records, DirectionSource::Nominal);
    REQUIRE(m.views.size() == 9);
    CHECK(m.without_pose == 0);
    for (const auto& v : m.views) {
      REQUIRE(v.images == 1);
      const FrameRecord& f = *std::find_if(cap.session.frames.begin(), cap.session.frames.end(),
                                           [&](const FrameRecord& x) { return x.view == v.view; });
      CHECK(angle_deg(v.dir, cap.truth.frame(f.frame).view_dir) < 0.15);
      CHECK(angle_deg(n.views[size_t(v.view)].dir, f.view_dir) < 1e-9);
      CHECK(v.spread_deg < 1e-6);  // one image per view
    }
  }
}

TEST_CASE("a view's direction: the mean of its images' measured directions, else the nominal one", "[rectify][pose]") {
  // Poses of cameras 450 mm from the centre towards given directions (look_at: closed form).
  auto record = [](long index, int view, int light, const Eigen::Vector3d& nominal, std::optional<Eigen::Vector3d> true_dir,
                   bool accepted = true) {
    RectifiedRecord r;
    r.index = index;
    r.accepted = accepted;
    r.context.view = view;
    r.context.light = light;
    r.context.view_dir = nominal.normalized();
    r.context.light_dir = Eigen::Vector3d::UnitZ();
    if (true_dir) r.pose = CameraPose::look_at(450 * true_dir->normalized(), Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ());
    return r;
  };
  const Eigen::Vector3d n0(0.3, 0, 1), a(0.31, 0.01, 1), b(0.29, 0.02, 1), n1(0, 0.5, 1), n2(-0.4, 0, 1);
  const std::vector<RectifiedRecord> records = {
      record(0, 0, 0, n0, a), record(1, 0, 1, n0, b),
      record(2, 0, -1, n0, Eigen::Vector3d(1, 0, 1)),         // a dark frame: not modelled, ignored
      record(3, 0, 2, n0, Eigen::Vector3d(0, 1, 1), false),   // rejected: ignored
      record(4, 1, 0, n1, std::nullopt), record(5, 1, 1, n1, std::nullopt),  // no camera model: no pose
      record(6, 2, 0, n2, std::nullopt, false)};              // every image of view 2 rejected
  const ModelViewDirections m = model_view_directions(records, DirectionSource::Measured);
  REQUIRE(m.views.size() == 3);
  const Eigen::Vector3d mean = (a.normalized() + b.normalized()).normalized();
  CHECK(angle_deg(m.views[0].dir, mean) < 1e-9);
  CHECK(m.views[0].images == 2);
  CHECK(m.views[0].measured == 2);
  CHECK(m.views[0].spread_deg == Approx(angle_deg(a, b) / 2).epsilon(1e-6));
  CHECK(m.views[0].from_nominal_deg == Approx(angle_deg(mean, n0)).epsilon(1e-9));
  CHECK(angle_deg(m.views[1].dir, n1) < 1e-12);
  CHECK(m.views[1].fell_back);
  CHECK(angle_deg(m.views[2].dir, n2) < 1e-12);
  CHECK(m.views[2].images == 0);
  CHECK(m.images == 4);
  CHECK(m.without_pose == 2);
  CHECK(m.views_fell_back == 1);
  CHECK(m.max_spread_deg == m.views[0].spread_deg);
  const ModelViewDirections n = model_view_directions(records, DirectionSource::Nominal);
  CHECK(angle_deg(n.views[0].dir, n0) < 1e-12);
  CHECK(n.views_fell_back == 0);
  CHECK(n.views[0].spread_deg == Approx(m.views[0].spread_deg));  // reported either way
  CHECK(parse_direction_source("nominal") == DirectionSource::Nominal);
  CHECK_THROWS_AS(parse_direction_source("true"), Error);
}

TEST_CASE("a rectified set of version 1 (one \"camera\" for all) reads: its records name that camera", "[rectify][cameras]") {
  test::TempDir dir("rectify-v1");
  CameraModel cam;
  cam.width = 640, cam.height = 480, cam.fx = cam.fy = 2160, cam.cx = 323, cam.cy = 238;
  nlohmann::json board = nlohmann::json::parse(R"({"family": "tag36h11", "sample": {"x0": -20, "y0": -20, "x1": 20, "y1": 20},
    "tags": [{"id": 0, "corners": [[-38, -38], [-28, -38], [-28, -28], [-38, -28]]}]})");
  nlohmann::json manifest = {{"format", "btfkit-rectified"}, {"version", 1}, {"source_kind", "session"}, {"source", "s"},
                             {"board", board}, {"texture_frame", {{"rect_mm", {-20, -20, 20, 20}}, {"texels_per_mm", 1}, {"width", 40}, {"height", 40}}},
                             {"camera", cam}, {"texture_format", "exr"}, {"options", nlohmann::json::object()}};
  std::ofstream(dir.path / "manifest.json") << manifest.dump();
  std::ofstream(dir.path / "records.jsonl")
      << R"({"index": 3, "source": "frames/000003.png", "verdict": "rejected", "reason": "only 0 usable tags", "texture": "", "mask": "",)"
         R"( "tags_detected": 0, "tags_used": 0, "rejected_tags": [], "rms_dlt_px": 0, "rms_px": 0, "condition": 0, "coverage": 0,)"
         R"( "valid_fraction": 0, "clipped_texels": 0, "homography": [[1,0,0],[0,1,0],[0,0,1]], "view": 1, "light": 0,)"
         R"( "view_dir": [0, 0.6, 0.8], "light_dir": [0, 0, 1], "exposure_us": 20000, "gain": 1, "truth": null, "seconds": 0.1})" "\n";
  const RectifiedSet set = read_rectified_set(dir.path);
  REQUIRE(set.header.cameras.size() == 1);
  CHECK(set.header.camera_of("camera")->fx == 2160);
  CHECK(set.header.camera_source == "single");
  REQUIRE(set.records.size() == 1);
  const RectifiedRecord& r = set.records[0];
  CHECK(r.camera == "camera");
  CHECK_FALSE(r.pose);
  CHECK(r.context.view_dir->isApprox(Eigen::Vector3d(0, 0.6, 0.8)));  // version 1's view_dir is the nominal one
  CHECK(r.view_dir()->isApprox(Eigen::Vector3d(0, 0.6, 0.8)));
  CHECK_FALSE(r.view_deviation_deg());
  // Written again, it is a version 2 record with the direction marked nominal.
  const nlohmann::json again = r;
  CHECK(again["view_dir_source"] == "nominal");
  CHECK(again["camera"] == "camera");
  manifest["version"] = 3;
  std::ofstream(dir.path / "manifest.json", std::ios::trunc) << manifest.dump();
  CHECK_THROWS_WITH(read_rectified_set(dir.path), Catch::Matchers::Contains("unsupported version 3"));
}
