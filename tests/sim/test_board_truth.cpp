// The simulator's ground-truth homography against a real AprilTag detector: every board tag
// corner, mapped through H and the lens distortion, must land where the detector finds the
// rendered corner.
#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Geometry>
#include <catch2/catch.hpp>

#include "core/image.hpp"
#include "core/session.hpp"
#include "sim/sim_capture.hpp"
#include "support/sim_fixture.hpp"
#include "support/tag_detection.hpp"
#include "truth/ground_truth.hpp"

using namespace btfkit;

namespace {

// Where the ground truth puts a board point in the (distorted) image.
Eigen::Vector2d project(const truth::GroundTruth& truth, long frame, const Eigen::Vector2d& mm) {
  const CameraModel& cam = truth.header.camera;
  const Eigen::Vector3d u = truth.frame(frame).homography * Eigen::Vector3d(mm.x(), mm.y(), 1);
  return cam.pixel_from_normalized(cam.distort(cam.normalized_from_pixel(u.hnormalized())));
}

float bilinear(const Image& img, double x, double y) {
  const int i = int(std::floor(x)), j = int(std::floor(y));
  const double tx = x - i, ty = y - j;
  auto v = [&](int a, int b) { return double(img.at(a, b, 1)); };
  return float((v(i, j) * (1 - tx) + v(i + 1, j) * tx) * (1 - ty) +
               (v(i, j + 1) * (1 - tx) + v(i + 1, j + 1) * tx) * ty);
}

struct CornerErrors {
  std::vector<double> errors;  // px
  std::vector<Eigen::Vector2d> offsets;  // detected - truth
  int tags_found = 0;
};

// Detects tags in a frame (linear values scaled to 8 bits: no tone curve, so blurred edges keep
// their linear midpoint) and compares each corner with the ground truth.
CornerErrors compare_frame(const Session& s, const truth::GroundTruth& truth, const FrameRecord& rec) {
  CornerErrors out;
  for (const auto& d : test::detect_tag36h11(load_image(s.dir / rec.file))) {
    const BoardTag* tag = s.board.find_tag(d.id);
    REQUIRE(tag != nullptr);  // the detector reads only ids that are on the board
    ++out.tags_found;
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector2d ideal = project(truth, rec.frame, tag->corners_mm[size_t(k)]);
      out.errors.push_back((d.corners[size_t(k)] - ideal).norm());
      out.offsets.push_back(d.corners[size_t(k)] - ideal);
    }
  }
  return out;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

TEST_CASE("ground-truth homography maps board corners onto the detected tag corners", "[sim][truth]") {
  test::TempDir dir("truth");
  sim::SimConfig c = test::small_sim_config();
  c.camera.width = 640;
  c.camera.height = 480;
  c.camera.supersampling = 4;
  c.views = {3, 50, {}};
  c.dome.layout = {1, 0, {}};  // one LED overhead
  sim::run_sim_capture(c, dir.path / "s", {.enabled = false});
  const Session s = read_session(dir.path / "s");
  const truth::GroundTruth truth = truth::read_ground_truth(dir.path / "s");
  std::vector<double> all;
  std::vector<Eigen::Vector2d> offsets;
  for (const auto& rec : s.frames) {
    const CornerErrors e = compare_frame(s, truth, rec);
    INFO("frame " << rec.frame);
    CHECK(e.tags_found == int(s.board.tags.size()));
    all.insert(all.end(), e.errors.begin(), e.errors.end());
    offsets.insert(offsets.end(), e.offsets.begin(), e.offsets.end());
  }
  REQUIRE(all.size() >= 3 * 16 * 4);
  const double med = median(all), worst = *std::max_element(all.begin(), all.end());
  INFO("median corner error " << med << " px, max " << worst << " px over " << all.size());
  // apriltag 3.3.0's own corners scatter by about 0.15 px on these renders (its edge refinement
  // samples whole pixels); a wrong convention or geometry would show as a bias or a larger error.
  Eigen::Vector2d bias(0, 0);
  for (const auto& o : offsets) bias += o;
  bias /= double(offsets.size());
  INFO("mean offset (" << bias.x() << ", " << bias.y() << ") px");
  CHECK(med < 0.25);
  CHECK(worst < 0.6);
  CHECK(bias.norm() < 0.06);
}

// A sharper check than the detector allows: on a noise-free, unblurred frame, measure where each
// tag's outer edge really is in the rendered image, across the line where the ground truth puts it.
TEST_CASE("rendered tag edges lie where the ground truth puts them, without bias", "[sim][truth]") {
  test::TempDir dir("edges");
  sim::SimConfig c = test::small_sim_config();
  c.camera.width = 640;
  c.camera.height = 480;
  c.camera.supersampling = 8;
  c.camera.blur_sigma_px = 0;
  c.sensor.noise = false;
  c.views = {2, 45, {}};
  c.dome.layout = {1, 0, {}};
  sim::run_sim_capture(c, dir.path / "s", {.enabled = false});
  const Session s = read_session(dir.path / "s");
  const truth::GroundTruth truth = truth::read_ground_truth(dir.path / "s");
  std::vector<double> errors, signed_errors;
  for (const auto& rec : s.frames) {
    const Image img = load_image(s.dir / rec.file);
    for (const auto& tag : s.board.tags) {
      const auto& q = tag.corners_mm;
      const Eigen::Vector2d centre = (q[0] + q[1] + q[2] + q[3]) / 4;
      for (int e = 0; e < 4; ++e) {
        for (double f : {0.3, 0.5, 0.7}) {
          const Eigen::Vector2d a = q[size_t(e)], b = q[size_t((e + 1) % 4)];
          const Eigen::Vector2d on_edge = a + f * (b - a);
          const Eigen::Vector2d p = project(truth, rec.frame, on_edge);
          // Outward normal in the image: towards the projection of a point outside the tag.
          const Eigen::Vector2d outside = project(truth, rec.frame, on_edge + 0.2 * (on_edge - centre).normalized());
          const Eigen::Vector2d tangent = (project(truth, rec.frame, b) - project(truth, rec.frame, a)).normalized();
          Eigen::Vector2d n(-tangent.y(), tangent.x());
          if (n.dot(outside - p) < 0) n = -n;
          const double inner = bilinear(img, p.x() - 2.5 * n.x(), p.y() - 2.5 * n.y());
          const double outer = bilinear(img, p.x() + 2.5 * n.x(), p.y() + 2.5 * n.y());
          REQUIRE(outer > 4 * inner);  // black border inside, white paper outside
          // Area method: the integral of (value - inner) across the edge is (outer - inner) times
          // the distance from the edge to the end of the profile; exact for a box-filtered edge.
          double area = 0;
          const double step = 0.01;
          for (double t = -2.5 + step / 2; t < 2.5; t += step)
            area += (bilinear(img, p.x() + t * n.x(), p.y() + t * n.y()) - inner) * step;
          const double crossing = 2.5 - area / (outer - inner);
          signed_errors.push_back(crossing);
          errors.push_back(std::abs(crossing));
        }
      }
    }
  }
  const double med = median(errors), worst = *std::max_element(errors.begin(), errors.end());
  double bias = 0;
  for (double e : signed_errors) bias += e / double(signed_errors.size());
  INFO("edge offset median " << med << " px, mean signed " << bias << " px, max " << worst << " px over " << errors.size());
  // The measurement itself (bilinear sampling along oblique lines) scatters by ~0.02 px; a
  // systematic error in the truth or the renderer would show in the signed mean.
  CHECK(std::abs(bias) < 0.005);
  CHECK(med < 0.04);
  CHECK(worst < 0.1);
}
