// Finding mirror spheres and their highlights in photos rendered here by ray casting (a white
// board plane, chrome spheres reflecting a dim room and one LED as a small bright sphere): the
// sphere centres against the truth, the highlight centroids against the specular point's
// projection, an LED located from two spheres, and the refusals.
#include <catch2/catch.hpp>

#include <cmath>

#include "calibration/sphere_detection.hpp"
#include "core/error.hpp"

using namespace btfkit;
using namespace btfkit::calibration;
using Catch::Matchers::Contains;
using Eigen::Vector2d;
using Eigen::Vector3d;

namespace {

CameraModel camera() {
  CameraModel c;
  c.width = 640, c.height = 480, c.fx = c.fy = 1400, c.cx = 320, c.cy = 240;
  return c;
}

const CameraPose kPose = CameraPose::look_at({15, -25, 420}, {0, 0, 0}, {0, 1, 0});
const std::vector<Sphere> kSpheres = {{{-60, 20, 12.7}, 12.7}, {{55, -30, 12.7}, 12.7}};

Board board() {
  Board b;
  b.sample = {-20, -20, 20, 20};
  return b;
}

// 4 x 4 supersampled: a ray that meets a sphere reflects the room (0.03) or the LED (5.0, clipped
// at 1 later by nothing: linear values); else the board plane (0.7).
Image render(const std::optional<Vector3d>& led, double led_radius = 15) {
  const CameraModel cam = camera();
  Image im(cam.width, cam.height, 1);
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      double sum = 0;
      for (int sy = 0; sy < 4; ++sy)
        for (int sx = 0; sx < 4; ++sx) {
          const Vector2d px(x - 0.375 + 0.25 * sx, y - 0.375 + 0.25 * sy);
          const Ray ray{kPose.centre(), (kPose.R.transpose() * cam.unproject(px)).normalized()};
          double v = 0.7, best = INFINITY;
          for (const Sphere& s : kSpheres)
            if (const auto p = first_hit(ray, s); p && (*p - ray.origin).norm() < best) {
              best = (*p - ray.origin).norm();
              v = 0.03;
              if (led) {
                const Ray out{*p, reflect(ray.dir, (*p - s.centre).normalized())};
                if (first_hit(out, {*led, led_radius})) v = 5.0;
              }
            }
          sum += v;
        }
      im.at(x, y) = float(sum / 16);
    }
  return im;
}

}  // namespace

TEST_CASE("spheres: found from the median, centres within 0.2 mm, highlights on the specular point", "[lights]") {
  const CameraModel cam = camera();
  const Vector3d led(90, 70, 280);
  const Image lit = render(led), dark1 = render(std::nullopt), dark2 = render(Vector3d(-150, -40, 240));
  const Image median = median_luminance({&lit, &dark1, &dark2}, 15);
  SphereSearchOptions o;
  o.radius_mm = 12.7;
  o.count = 2;
  const std::vector<SphereFit> found = find_spheres(median, cam, kPose, board(), o);
  REQUIRE(found.size() == 2);
  for (const auto& f : found) {
    double nearest = INFINITY;
    for (const auto& s : kSpheres) nearest = std::min(nearest, (f.sphere.centre - s.centre).norm());
    INFO("silhouette RMS " << f.silhouette_rms_px << " px, " << f.edge_points << " edge points");
    CHECK(nearest < 0.2);
    CHECK(f.silhouette_rms_px < 0.2);
  }
  // The highlight: its centroid against the projection of the specular point of the LED's centre.
  std::vector<Ray> rays;
  for (const auto& s : kSpheres) {
    const Highlight h = find_highlight(lit, cam, kPose, s);
    INFO(h.note);
    REQUIRE(h.found);
    CHECK(h.blobs == 1);
    const Vector2d truth = cam.project(kPose.R * *specular_point(s, kPose.centre(), led) + kPose.t);
    CHECK((h.pixel - truth).norm() < 0.3);
    rays.push_back(*highlight_ray(cam, kPose, s, h.pixel));
    CHECK_FALSE(find_highlight(dark1, cam, kPose, s).found);
    CHECK_THAT(find_highlight(dark1, cam, kPose, s).note, Contains("no highlight"));
  }
  const RayIntersection x = closest_point(rays);
  std::printf("spheres: LED at 300 mm located within %.2f mm from two highlights\n", (x.point - led).norm());
  CHECK((x.point - led).norm() < 10);  // 0.3 px on the highlights, 115 mm between the spheres: mm at 300 mm
}

TEST_CASE("spheres: a wrong radius and a missing sphere are refused with what is wrong", "[lights]") {
  const CameraModel cam = camera();
  const Image median = render(std::nullopt);
  SphereSearchOptions o;
  o.radius_mm = 12.7;
  o.count = 3;
  CHECK_THROWS_WITH(find_spheres(median, cam, kPose, board(), o), Contains("found 2 of 3 spheres"));
  o.count = 2;
  o.radius_mm = 20;  // the silhouettes are of 12.7 mm spheres: fitted at 20 mm, the centres sink
  o.centres_mm = {kSpheres[0].centre + Vector3d(0, 0, 7.3), kSpheres[1].centre + Vector3d(0, 0, 7.3)};
  CHECK_THROWS_WITH(find_spheres(median, cam, kPose, board(), o), Contains("radius"));
}
