// A lens model past its fold (strong barrel distortion: r (1 + k1 r^2) peaks at r = 1 / sqrt(-3 k1)
// and falls beyond): rectification neither throws nor uses the folded image. Against the closed
// form of the fold of a k1-only model.
#include <cmath>

#include <catch2/catch.hpp>

#include "core/direction.hpp"
#include "rectify/edge_refine.hpp"
#include "rectify/rectify_image.hpp"
#include "rectify/warp.hpp"
#include "sim/render.hpp"
#include "sim/sensor.hpp"
#include "sim/sim_config.hpp"

using namespace btfkit;
using namespace btfkit::rectify;
using Catch::Matchers::Contains;

namespace {

CameraModel barrel(double focal_px, double k1) {
  CameraModel c;
  c.width = 640;
  c.height = 480;
  c.fx = c.fy = focal_px;
  c.cx = 319.5;
  c.cy = 239.5;
  c.distortion.k1 = k1;
  return c;
}

// The closed form for a k1-only model (k1 < 0): the fold's undistorted normalised radius, and the
// largest distorted radius, which it reaches there.
double fold_of(double k1) { return 1 / std::sqrt(-3 * k1); }
double distorted_radius(double k1, double r) { return r * (1 + k1 * r * r); }

}  // namespace

TEST_CASE("warp: texels past the lens model's fold are masked, not folded back into the photo", "[rectify][warp][fold]") {
  // k1 = -0.5, f = 800: the fold at r = 0.8165; the photo's corners at r = 0.5 lie inside its
  // image (0.544), so every pixel undistorts, but rays from r = 1.14 on distort back into the
  // photo (r 0.40 to 0 at 1.41, then mirrored). The frame runs along x from the axis to r = 1.5.
  const double k1 = -0.5;
  const CameraModel cam = barrel(800, k1);
  const Image photo(640, 480, 1, 0.5f);
  const double s = 20;  // px per mm
  Eigen::Matrix3d H;
  H << s, 0, cam.cx, 0, s, cam.cy, 0, 0, 1;
  const TextureFrame frame{{-10, -5, 60, 5}, 1};  // 70 x 10 texels, r up to 1.5
  const WarpResult w = warp_to_texture(photo, H, &cam, frame);
  REQUIRE(w.texture.width == 70);
  int past_but_in_photo = 0, inside_checked = 0;
  for (int r = 0; r < frame.height(); ++r)
    for (int c = 0; c < frame.width(); ++c) {
      double r_min = 1e9, r_max = 0;
      bool corners_in_photo = true;
      for (double dc : {-0.5, 0.5})
        for (double dr : {-0.5, 0.5}) {
          const Eigen::Vector2d mm = frame.mm_from_texel(c + dc, r + dr);
          const double radius = s * mm.norm() / cam.fx;  // undistorted, normalised
          r_min = std::min(r_min, radius), r_max = std::max(r_max, radius);
          const double scale = 1 + k1 * radius * radius;  // the closed-form lens
          const double x = cam.cx + s * mm.x() * scale, y = cam.cy + s * mm.y() * scale;
          corners_in_photo = corners_in_photo && x >= 1 && y >= 1 && x <= 637 && y <= 477;
        }
      if (r_min > fold_of(k1) + 1e-3) {
        past_but_in_photo += corners_in_photo;  // where the old warp took the folded image as valid
        CHECK(w.mask.at(c, r) == 0);
      } else if (r_max < fold_of(k1) - 1e-3 && corners_in_photo) {
        ++inside_checked;
        CHECK(w.mask.at(c, r) == 1);
        CHECK(w.texture.at(c, r) == Approx(0.5));
      }
    }
  CHECK(past_but_in_photo >= 10 * 10);  // r 1.15 to 1.5: 14 columns of 10 rows
  CHECK(inside_checked >= 10 * 20);
}

TEST_CASE("edge refinement: a tag past the fold's image is not measured, without an exception", "[rectify][fold]") {
  // f = 480: the photo's corners at r = 0.83, beyond the largest distorted radius of k1 = -0.5
  // (0.544): no ray distorts there, so those pixels cannot be undistorted.
  const CameraModel cam = barrel(480, -0.5);
  Image photo(640, 480, 1, 0.8f);
  auto square = [&](int x0, int y0, int size) {
    for (int y = y0; y < y0 + size; ++y)
      for (int x = x0; x < x0 + size; ++x) photo.at(x, y) = 0.05f;
    // Corners in the tag's order, (-1, 1), (1, 1), (1, -1), (-1, -1): pixel centres of the edges.
    const double a = x0 - 0.5, b = x0 + size - 0.5, top = y0 - 0.5, bottom = y0 + size - 0.5;
    return std::array<Eigen::Vector2d, 4>{Eigen::Vector2d(a, bottom), {b, bottom}, {b, top}, {a, top}};
  };
  const auto corner_tag = square(560, 400, 60);  // its outer edges at r 0.75 .. 0.83
  const auto centre_tag = square(290, 210, 60);  // within r 0.09 of the axis
  REQUIRE(distorted_radius(-0.5, fold_of(-0.5)) < cam.normalized_from_pixel({560, 400}).norm());
  std::optional<RefinedTag> corner, centre;
  REQUIRE_NOTHROW(corner = refine_tag_corners(photo, corner_tag, 8, &cam));
  CHECK_FALSE(corner.has_value());
  REQUIRE_NOTHROW(centre = refine_tag_corners(photo, centre_tag, 8, &cam));
  REQUIRE(centre.has_value());
  // The model bends the photo's straight edges by about 0.06 px over the tag: the corners are
  // where its lines meet.
  for (int k = 0; k < 4; ++k) CHECK((centre->corners[size_t(k)] - centre_tag[size_t(k)]).norm() < 0.25);
}

TEST_CASE("rectify with a lens model whose fold lies inside the photo: a verdict, no exception", "[rectify][fold]") {
  // A photo through a lens without distortion, rectified with a model of k1 = -40: its fold's
  // image (distorted radius 0.061, 131 px) cuts through the board's ring of tags.
  sim::SimConfig c;
  c.material.spacing_mm = 0.1;
  c.camera.distortion = {};
  const Board board = make_ring_board({});
  const CameraModel truth = c.camera.model();
  const sim::Scene scene(board, sim::make_material(c.material, board.sample));
  const CameraPose pose = CameraPose::look_at({0, 0, 450}, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitY());
  const Eigen::Vector3d led = 300 * direction_from_spherical({deg_to_rad(30), 1.0});
  const sim::ShadowMap shadows = scene.shadow_map(led, 0.2, 0);
  Image radiance = sim::camera_samples(scene, truth, pose, 2, 0).shade({led, kPi * 300 * 300, &shadows});
  sim::gaussian_blur(radiance, 0.6);
  const Image photo = sim::expose(radiance, c.sensor, 7);
  CameraModel folded = truth;
  folded.distortion.k1 = -40;
  const double fold_image = distorted_radius(-40, fold_of(-40));
  int past = 0, within = 0;  // tags wholly past the fold's image (no ray of the model reaches them), and wholly within
  for (const BoardTag& tag : board.tags) {
    double r_min = 1e9, r_max = 0;
    for (const Eigen::Vector2d& mm : tag.corners_mm) {
      const Eigen::Vector2d px = truth.project(pose.R * Eigen::Vector3d(mm.x(), mm.y(), 0) + pose.t);
      const double r = folded.normalized_from_pixel(px).norm();
      r_min = std::min(r_min, r), r_max = std::max(r_max, r);
    }
    past += r_min > fold_image;
    within += r_max < fold_image;
  }
  INFO("tags past the fold's image: " << past << ", within: " << within << " of " << board.tags.size());
  REQUIRE(past >= 2);

  RectifyOptions o;
  o.detector.threads = 2;
  Rectifier r(board, folded, TextureFrame{board.sample, 4}, o);
  RectifiedImage out;
  REQUIRE_NOTHROW(out = r.rectify(photo));
  CHECK(out.quality.tags_detected == int(board.tags.size()));
  int unmeasured = 0;
  for (const TagNote& n : out.quality.rejected_tags) unmeasured += n.why == "edges could not be measured";
  CHECK(unmeasured >= past);
  if (!out.quality.accepted) CHECK_FALSE(out.quality.reason.empty());
  // The same photo with its own lens: accepted (the fold was the only problem).
  Rectifier plain(board, truth, TextureFrame{board.sample, 4}, o);
  const RectifiedImage good = plain.rectify(photo);
  CHECK(good.quality.accepted);
}
