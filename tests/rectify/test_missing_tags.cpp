// Board tags that the first, decimated look misses: those wholly inside the photo are found where
// the other tags predict them (tags too small for decimation, a board partly out of the frame).
// Against the simulator's projection of every tag.
#include <catch2/catch.hpp>

#include <algorithm>
#include <set>

#include "core/direction.hpp"
#include "rectify/rectify_image.hpp"
#include "sim/render.hpp"
#include "sim/sensor.hpp"
#include "sim/sim_config.hpp"

using namespace btfkit;
using namespace btfkit::rectify;

namespace {

struct Shot {
  Image photo;
  CameraModel camera;
  Board board;
  std::set<int> inside;     // tags whose four corners project inside the photo, 10 px from its edges
  std::set<int> in_frame;   // the same without the margin
};

// A 1280x960 photo of `layout` from `distance_mm` along (theta, phi), noise and 1 px blur.
Shot shoot(const BoardLayoutOptions& layout, double distance_mm, double theta_deg, double phi_deg) {
  sim::SimConfig c;
  c.camera.width = 1280;
  c.camera.height = 960;
  c.material.spacing_mm = 0.1;
  Shot s;
  s.board = make_ring_board(layout);
  s.camera = c.camera.model();
  const sim::Scene scene(s.board, sim::make_material(c.material, s.board.sample));
  const Eigen::Vector3d eye = distance_mm * direction_from_spherical({deg_to_rad(theta_deg), deg_to_rad(phi_deg)});
  const CameraPose pose = CameraPose::look_at(eye, Eigen::Vector3d::Zero(), theta_deg == 0 ? Eigen::Vector3d::UnitY() : Eigen::Vector3d::UnitZ());
  const sim::SampleSet view = sim::camera_samples(scene, s.camera, pose, 2, 0);
  const Eigen::Vector3d led = 300 * direction_from_spherical({deg_to_rad(30), 1.0});
  const sim::ShadowMap shadows = scene.shadow_map(led, 0.2, 0);
  Image radiance = view.shade({led, kPi * 300 * 300, &shadows});
  sim::gaussian_blur(radiance, 1.0);
  s.photo = sim::expose(radiance, c.sensor, 7);
  for (const BoardTag& tag : s.board.tags) {
    auto within = [&](double margin) {
      for (const Eigen::Vector2d& mm : tag.corners_mm) {
        const Eigen::Vector2d px = s.camera.project(pose.R * Eigen::Vector3d(mm.x(), mm.y(), 0) + pose.t);
        if (!(px.x() >= margin && px.y() >= margin && px.x() <= s.camera.width - 1 - margin &&
              px.y() <= s.camera.height - 1 - margin))
          return false;
      }
      return true;
    };
    if (within(10)) s.inside.insert(tag.id);
    if (within(0)) s.in_frame.insert(tag.id);
  }
  return s;
}

std::set<int> ids(const std::vector<TagDetection>& found, const Board& board) {
  std::set<int> out;
  for (const TagDetection& d : found)
    if (board.find_tag(d.id)) out.insert(d.id);
  return out;
}

}  // namespace

TEST_CASE("tags too small for the decimated look are found where the others predict them", "[rectify][detect]") {
  // 20 tags of 5 mm about 60 px across, seen at 65 degrees: decimate 4 finds only some.
  const Shot s = shoot({.tag_size_mm = 5, .gap_mm = 2, .min_pitch_mm = 9}, 330, 65, 110);
  REQUIRE(s.inside.size() == s.board.tags.size());
  BoardCornerFinder finder(s.board, {});
  TagDetector plain(s.board.family, {});
  const std::set<int> decimated = ids(plain.detect(detector_input(s.photo, 1, 4), 1.0f), s.board);
  INFO("the decimated look alone finds " << decimated.size() << " of " << s.board.tags.size());
  CHECK(decimated.size() >= 2);
  CHECK(decimated.size() < s.board.tags.size());  // else this test would not test the windows
  CHECK(ids(finder.detect_board_tags(s.photo), s.board) == s.inside);
  // And rectification uses them all.
  Rectifier r(s.board, s.camera, {s.board.sample, 2}, {});
  const RectifiedImage out = r.measure(s.photo, &s.camera);
  CHECK(out.quality.accepted);
  CHECK(out.quality.tags_used == int(s.board.tags.size()));
}

TEST_CASE("a board partly out of the frame: the tags inside are found and only they are used", "[rectify][detect]") {
  for (const double theta : {0.0, 45.0}) {
    INFO("view at " << theta << " degrees");
    const Shot s = shoot({}, 250, theta, 20);
    REQUIRE(s.inside.size() >= 4);
    REQUIRE(s.inside.size() < s.board.tags.size());
    BoardCornerFinder finder(s.board, {});
    const std::set<int> found = ids(finder.detect_board_tags(s.photo), s.board);
    CHECK(std::includes(found.begin(), found.end(), s.inside.begin(), s.inside.end()));
    // apriltag also reports tags the frame cuts (a corner 17 px outside, measured); their edges
    // cannot all be measured, so rectification never uses them.
    Rectifier r(s.board, s.camera, {s.board.sample, 2}, {});
    std::set<int> used;
    for (const Correspondence& c : r.measure(s.photo, &s.camera).corners) used.insert(c.tag_id);
    CHECK(std::includes(used.begin(), used.end(), s.inside.begin(), s.inside.end()));
    CHECK(std::includes(s.in_frame.begin(), s.in_frame.end(), used.begin(), used.end()));
  }
}
