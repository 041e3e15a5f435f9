// Cameras of a simulated rig that differ (camera.variation): each camera draws its own true model,
// the session and the truth record it, and its frames are rendered through it. Projections here
// are computed by hand from the pose and the intrinsics, not through the simulator's own helpers.
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "core/session.hpp"
#include "sim/sim_capture.hpp"
#include "sim/sim_rig.hpp"
#include "support/sim_fixture.hpp"
#include "support/tag_detection.hpp"
#include "truth/ground_truth.hpp"

using namespace btfkit;

namespace {

Eigen::Vector3d in_camera(const CameraPose& pose, const Eigen::Vector2d& mm) {
  return pose.R * Eigen::Vector3d(mm.x(), mm.y(), 0) + pose.t;
}

// Undistorted pixel of a board point: K (x/z, y/z).
Eigen::Vector2d undistorted_pixel(const CameraModel& m, const CameraPose& pose, const Eigen::Vector2d& mm) {
  const Eigen::Vector3d X = in_camera(pose, mm);
  return {m.fx * X.x() / X.z() + m.cx, m.fy * X.y() / X.z() + m.cy};
}

// Distorted pixel: K distort(x/z, y/z).
Eigen::Vector2d distorted_pixel(const CameraModel& m, const CameraPose& pose, const Eigen::Vector2d& mm) {
  const Eigen::Vector3d X = in_camera(pose, mm);
  const Eigen::Vector2d d = m.distort({X.x() / X.z(), X.y() / X.z()});
  return {m.fx * d.x() + m.cx, m.fy * d.y() + m.cy};
}

bool same_model(const CameraModel& a, const CameraModel& b) { return nlohmann::json(a) == nlohmann::json(b); }

int camera_index(const std::string& id) { return std::stoi(id.substr(3)); }  // "cam7" -> 7

sim::SimCameraVariation some_variation() {
  sim::SimCameraVariation v;
  v.focal_fraction = 0.01;
  v.principal_px = 2;
  v.k1 = 0.01;
  v.k2 = 0.005;
  v.p = 1e-4;
  return v;
}

struct Spread {
  double mean = 0, sd = 0;
};
Spread spread(const std::vector<double>& v) {
  Spread s;
  for (double x : v) s.mean += x / double(v.size());
  for (double x : v) s.sd += (x - s.mean) * (x - s.mean) / double(v.size() - 1);
  s.sd = std::sqrt(s.sd);
  return s;
}

}  // namespace

TEST_CASE("sim camera variation: none gives every camera the nominal model and the truth no per-camera map", "[sim][variation]") {
  const sim::SimConfig c = test::small_sim_config();
  for (std::uint64_t seed : {1ull, 99ull})
    for (int i = 0; i < 8; ++i) CHECK(same_model(c.camera.model_of(i, seed), c.camera.model()));
  const sim::SimRig rig(c);
  CHECK(rig.truth_header().cameras.empty());
  REQUIRE(rig.header().cameras.size() == 3);
  for (const auto& cam : rig.header().cameras) CHECK(same_model(cam.model, c.camera.model()));
  CHECK(nlohmann::json(rig.truth_header()).count("cameras") == 0);
}

TEST_CASE("sim camera variation: each camera draws its own model, reproducibly, with the configured 1-sigma spread", "[sim][variation]") {
  sim::SimCameraConfig cam = test::small_sim_config().camera;
  cam.variation = some_variation();
  const CameraModel nominal = cam.model();
  CHECK(!same_model(cam.model_of(0, 7), cam.model_of(1, 7)));
  CHECK(same_model(cam.model_of(3, 7), cam.model_of(3, 7)));
  CHECK(cam.model_of(3, 7).fx != cam.model_of(3, 8).fx);
  CHECK(cam.model_of(3, 7).width == nominal.width);
  // Over many cameras each parameter scatters about the nominal value by its 1-sigma spread
  // (400 draws: the sample sd is within 12% of sigma, the mean within 0.2 sigma, at > 3 sigma).
  std::map<std::string, std::vector<double>> d;
  for (int i = 0; i < 400; ++i) {
    const CameraModel m = cam.model_of(i, 11);
    d["fx"].push_back(m.fx / nominal.fx - 1);
    d["fy"].push_back(m.fy / nominal.fy - 1);
    d["cx"].push_back(m.cx - nominal.cx);
    d["cy"].push_back(m.cy - nominal.cy);
    d["k1"].push_back(m.distortion.k1 - nominal.distortion.k1);
    d["k2"].push_back(m.distortion.k2 - nominal.distortion.k2);
    d["p1"].push_back(m.distortion.p1 - nominal.distortion.p1);
    d["p2"].push_back(m.distortion.p2 - nominal.distortion.p2);
    CHECK(m.distortion.k3 == nominal.distortion.k3);
  }
  const sim::SimCameraVariation& v = cam.variation;
  const std::map<std::string, double> sigma = {{"fx", v.focal_fraction}, {"fy", v.focal_fraction}, {"cx", v.principal_px},
                                               {"cy", v.principal_px}, {"k1", v.k1}, {"k2", v.k2}, {"p1", v.p}, {"p2", v.p}};
  for (const auto& [name, values] : d) {
    const Spread s = spread(values);
    INFO(name << ": mean " << s.mean << ", sd " << s.sd << ", sigma " << sigma.at(name));
    CHECK(std::abs(s.sd / sigma.at(name) - 1) < 0.12);
    CHECK(std::abs(s.mean) < 0.2 * sigma.at(name));
  }
  // fx and fy are drawn separately: their deviations are uncorrelated.
  double cov = 0;
  const Spread sx = spread(d["fx"]), sy = spread(d["fy"]);
  for (size_t i = 0; i < d["fx"].size(); ++i) cov += (d["fx"][i] - sx.mean) * (d["fy"][i] - sy.mean) / 399;
  CHECK(std::abs(cov / (sx.sd * sy.sd)) < 0.2);
}

TEST_CASE("sim camera variation: session and truth hold each camera's model, and each frame's homography is its projection", "[sim][variation][capture]") {
  test::TempDir dir("variation");
  sim::SimConfig c = test::small_sim_config();
  c.camera.variation = some_variation();
  sim::run_sim_capture(c, dir / "s", {.enabled = false});
  const Session s = read_session(dir / "s");
  const truth::GroundTruth truth = truth::read_ground_truth(dir / "s");
  REQUIRE(s.header.cameras.size() == 3);
  REQUIRE(truth.header.cameras.size() == 3);
  for (int i = 0; i < 3; ++i) {
    const std::string id = "cam" + std::to_string(i);
    CHECK(s.header.cameras[size_t(i)].id == id);
    CHECK(same_model(s.header.cameras[size_t(i)].model, c.camera.model_of(i, c.seed)));
    CHECK(same_model(truth.header.camera_of(id), c.camera.model_of(i, c.seed)));
  }
  REQUIRE(s.frames.size() == 6);
  for (const auto& rec : s.frames) {
    const CameraModel model = c.camera.model_of(camera_index(rec.camera), c.seed);
    const truth::FrameTruth& t = truth.frame(rec.frame);
    CHECK(t.homography(2, 2) == Approx(1.0));
    for (const auto& tag : s.board.tags)
      for (const auto& corner : tag.corners_mm) {
        const Eigen::Vector3d h = t.homography * Eigen::Vector3d(corner.x(), corner.y(), 1);
        CHECK((h.hnormalized() - undistorted_pixel(model, t.pose, corner)).norm() < 1e-6);
      }
  }
}

TEST_CASE("sim camera variation: a camera's frames are rendered through its own model", "[sim][variation][truth]") {
  test::TempDir dir("variation-render");
  sim::SimConfig c = test::small_sim_config();
  c.camera.width = 640;
  c.camera.height = 480;
  c.camera.supersampling = 4;
  c.sensor.noise = false;
  c.views = {2, 30, {}};
  c.dome.layout = {1, 0, {}};  // one LED overhead
  c.camera.variation.focal_fraction = 0.01;
  c.camera.variation.principal_px = 2;
  sim::run_sim_capture(c, dir / "s", {.enabled = false});
  const Session s = read_session(dir / "s");
  const truth::GroundTruth truth = truth::read_ground_truth(dir / "s");
  REQUIRE(s.frames.size() == 2);
  for (const auto& rec : s.frames) {
    const int cam = camera_index(rec.camera);
    const CameraModel own = c.camera.model_of(cam, c.seed), other = c.camera.model_of(1 - cam, c.seed);
    const CameraPose& pose = truth.frame(rec.frame).pose;
    std::vector<double> to_own, to_other, own_vs_other;
    const auto tags = test::detect_tag36h11(load_image(s.dir / rec.file));
    CHECK(tags.size() == s.board.tags.size());
    for (const auto& d : tags) {
      const BoardTag* tag = s.board.find_tag(d.id);
      REQUIRE(tag != nullptr);
      for (size_t k = 0; k < 4; ++k) {
        const Eigen::Vector2d mine = distorted_pixel(own, pose, tag->corners_mm[k]);
        const Eigen::Vector2d theirs = distorted_pixel(other, pose, tag->corners_mm[k]);
        to_own.push_back((d.corners[k] - mine).norm());
        to_other.push_back((d.corners[k] - theirs).norm());
        own_vs_other.push_back((mine - theirs).norm());
      }
    }
    INFO(rec.camera << ": own model " << test::median_of(to_own) << " px, the other camera's "
                    << test::median_of(to_other) << " px; the models differ by " << test::median_of(own_vs_other) << " px");
    // The two cameras' projections differ visibly (a 1% focal change moves the board's corners
    // by more than a pixel), so only the camera's own model can explain its frame.
    REQUIRE(test::median_of(own_vs_other) > 1.0);
    CHECK(test::median_of(to_own) < 0.3);
    CHECK(test::median_of(to_other) > 0.8);
  }
}
