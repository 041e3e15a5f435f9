// Calibration targets in the simulator: the chessboard's squares and corners where the board
// says they are (in the reflectance field and in a rendered photo), and the AprilTag grid.
#include <cmath>
#include <set>
#include <vector>

#include <Eigen/Geometry>
#include <catch2/catch.hpp>

#include "core/error.hpp"
#include "sim/render.hpp"
#include "sim/scene.hpp"
#include "sim/sim_devices.hpp"
#include "sim/tag_grid_board.hpp"

using namespace btfkit;
using namespace btfkit::sim;
using Catch::Matchers::Contains;

namespace {

Board chessboard_target(int columns, int rows, double square_mm) {
  Board b;
  b.chessboard = Chessboard{columns, rows, square_mm};
  return b;
}

// Where the reflectance changes along the segment a -> b: each change located by bisection.
std::vector<double> colour_changes_along(const Scene& s, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  std::vector<double> changes;
  const int steps = 4000;
  auto at = [&](double t) { const Eigen::Vector2d p = a + t * (b - a); return s.board_reflectance(p.x(), p.y()); };
  for (int k = 0; k < steps; ++k) {
    double lo = double(k) / steps, hi = double(k + 1) / steps;
    if (at(lo) == at(hi)) continue;
    const float left = at(lo);
    for (int it = 0; it < 60; ++it) {
      const double mid = (lo + hi) / 2;
      (at(mid) == left ? lo : hi) = mid;
    }
    changes.push_back(((a + hi * (b - a)) - a).norm());
  }
  return changes;
}

double bilinear_green(const Image& img, double x, double y) {
  const int i = int(std::floor(x)), j = int(std::floor(y));
  const double tx = x - i, ty = y - j;
  auto v = [&](int a, int b) { return double(img.at(a, b, 1)); };
  return (v(i, j) * (1 - tx) + v(i + 1, j) * tx) * (1 - ty) + (v(i, j + 1) * (1 - tx) + v(i + 1, j + 1) * tx) * ty;
}

// The saddle of a chessboard corner, measured without the truth: a quadratic surface
// a + b x + c y + d x^2 + e x y + f y^2 fitted over a (2r+1)^2 window, re-centred on its stationary
// point until it stops moving. A corner is point-symmetric, so the fit centred on it has no slope.
struct Stationary {
  Eigen::Vector2d point;
  bool saddle = false;
};
Stationary measured_saddle(const Image& img, Eigen::Vector2d p, int r) {
  Stationary st{p, false};
  for (int iteration = 0; iteration < 8; ++iteration) {
    Eigen::MatrixXd A((2 * r + 1) * (2 * r + 1), 6);
    Eigen::VectorXd v(A.rows());
    int row = 0;
    for (int dy = -r; dy <= r; ++dy)
      for (int dx = -r; dx <= r; ++dx, ++row) {
        A.row(row) << 1, dx, dy, dx * dx, dx * dy, dy * dy;
        v(row) = bilinear_green(img, st.point.x() + dx, st.point.y() + dy);
      }
    const Eigen::VectorXd q = A.colPivHouseholderQr().solve(v);
    Eigen::Matrix2d hessian;
    hessian << 2 * q(3), q(4), q(4), 2 * q(5);
    const Eigen::Vector2d step = hessian.colPivHouseholderQr().solve(-Eigen::Vector2d(q(1), q(2)));
    st.saddle = hessian.determinant() < 0;
    st.point += step.cwiseMax(-1).cwiseMin(1);
    if (step.norm() < 1e-4) break;
  }
  return st;
}

}  // namespace

TEST_CASE("chessboard target: squares change colour exactly on the edges of the squares", "[sim][calibration][chessboard]") {
  const double s = 12.5;
  const Board board = chessboard_target(5, 4, s);
  const Scene scene(board);
  const BoardAppearance look;
  CHECK_FALSE(scene.has_window());
  CHECK_THROWS_AS(scene.material(), Error);
  // The paper margin beyond the outer squares is at least one square (a chessboard detector's
  // quiet zone); the squares span [-s, columns s] x [-s, rows s].
  const RectMm sheet = scene.sheet();
  CHECK(sheet.x0 <= -2 * s);
  CHECK(sheet.y0 <= -2 * s);
  CHECK(sheet.x1 >= 6 * s);
  CHECK(sheet.y1 >= 5 * s);
  // Along a line through a row of squares, the colour changes only on square edges (multiples of
  // s in [-s, 5 s]) and on every edge between two squares (0 .. 4 s); a white outer square meets
  // the paper margin without a change. Likewise along a column ([-s, 4 s], inner edges 0 .. 3 s).
  auto check_changes = [&](const std::vector<double>& at, int last_edge) {
    std::set<long> edges;
    for (double x : at) {
      const double k = x / s;
      CHECK(std::abs(k - std::round(k)) * s < 1e-9);
      CHECK(std::round(k) >= -1);
      CHECK(std::round(k) <= last_edge);
      edges.insert(std::lround(k));
    }
    for (long k = 0; k < last_edge; ++k) CHECK(edges.count(k) == 1);
    CHECK(at.size() == edges.size());
  };
  for (int b = 0; b <= 4; ++b) {
    const double y = (b - 0.5) * s;
    std::vector<double> xs;
    for (double d : colour_changes_along(scene, {sheet.x0 + 1e-6, y}, {sheet.x1 - 1e-6, y})) xs.push_back(sheet.x0 + 1e-6 + d);
    INFO("row of squares " << b);
    check_changes(xs, 5);
  }
  for (int a = 0; a <= 5; ++a) {
    const double x = (a - 0.5) * s;
    std::vector<double> ys;
    for (double d : colour_changes_along(scene, {x, sheet.y0 + 1e-6}, {x, sheet.y1 - 1e-6})) ys.push_back(sheet.y0 + 1e-6 + d);
    INFO("column of squares " << a);
    check_changes(ys, 4);
  }
  // At every inner corner four squares meet: diagonal neighbours alike, adjacent ones not.
  const double e = 1e-7;
  for (int j = 0; j < 4; ++j)
    for (int i = 0; i < 5; ++i) {
      const Eigen::Vector2d c = board.chessboard->corner_mm(i, j);
      const float ll = scene.board_reflectance(c.x() - e, c.y() - e), ur = scene.board_reflectance(c.x() + e, c.y() + e);
      const float lr = scene.board_reflectance(c.x() + e, c.y() - e), ul = scene.board_reflectance(c.x() - e, c.y() + e);
      CHECK(ll == ur);
      CHECK(lr == ul);
      CHECK(ll != lr);
      CHECK(std::set<float>{ll, lr} == std::set<float>{look.ink, look.paper});
    }
  // The documented colouring: the corner square at (-s, -s) is black, so (columns + 1 = 6
  // squares along x) the one at the far end of that row is white.
  CHECK(scene.board_reflectance(-0.5 * s, -0.5 * s) == look.ink);
  CHECK(scene.board_reflectance(4.5 * s, -0.5 * s) == look.paper);
  CHECK(scene.board_reflectance(-0.5 * s, 3.5 * s) == look.ink);
  // Paper around the squares, the table beyond the sheet, and no window anywhere.
  CHECK(scene.board_reflectance(-1.5 * s, 2 * s) == look.paper);
  CHECK(scene.board_reflectance(sheet.x1 + 1, 0) == look.table);
  CHECK_FALSE(scene.in_window(0, 0));
  const auto hit = scene.trace({20, 20, 400}, {0.01, 0.02, -1});
  REQUIRE(hit);
  CHECK_FALSE(hit->on_material);
}

TEST_CASE("chessboard target: a rendered photo has a saddle at every projected inner corner", "[sim][calibration][chessboard]") {
  const double s = 20;
  const Board board = chessboard_target(5, 4, s);
  const Scene scene(board);
  CameraModel cam;
  cam.width = 640;
  cam.height = 480;
  cam.fx = cam.fy = 900;
  cam.cx = 321.3;
  cam.cy = 238.6;
  cam.distortion.k1 = -0.1;
  const Eigen::Vector3d centre(2 * s, 1.5 * s, 0);
  // Seen from the side and above: the board is tilted by about 25 degrees and turned.
  const CameraPose pose = CameraPose::look_at(centre + Eigen::Vector3d(90, -120, 420), centre, {0.3, 1, 0});
  SensorConfig sensor;
  sensor.noise = false;
  SimCamera renderer(cam, sensor, 6, 1.0, 0);
  renderer.set_pose(scene, pose);
  const Image photo = renderer.capture(PointLight{pose.centre() + Eigen::Vector3d(0, 0, 1e4), 2e8, nullptr}, 1);
  int corners = 0;
  for (int j = 0; j < 4; ++j)
    for (int i = 0; i < 5; ++i) {
      const Eigen::Vector2d mm = board.chessboard->corner_mm(i, j);
      const Eigen::Vector2d projected = cam.project(pose.R * Eigen::Vector3d(mm.x(), mm.y(), 0) + pose.t);
      const Stationary st = measured_saddle(photo, projected, 3);
      INFO("corner (" << i << ", " << j << ") projects to " << projected.transpose() << ", saddle at " << st.point.transpose());
      CHECK(st.saddle);
      CHECK((st.point - projected).norm() < 0.05);  // measured: under 0.03 px; a pixel-convention slip is 0.5
      ++corners;
    }
  CHECK(corners == 20);
}

TEST_CASE("tag grid target: tags row by row from the lower left, a sample gap that no tag covers", "[sim][calibration][grid]") {
  TagGridOptions o;
  o.columns = 4;
  o.rows = 3;
  o.tag_size_mm = 20;
  o.gap_mm = 6;
  o.first_id = 10;
  const Board b = make_tag_grid_board(o);
  REQUIRE(b.tags.size() == 12);
  const double pitch = 26;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) {
      const BoardTag* t = b.find_tag(10 + r * 4 + c);
      REQUIRE(t != nullptr);
      // Centred grid: column centres at -1.5, -0.5, 0.5, 1.5 pitches, rows at -1, 0, 1.
      const Eigen::Vector2d centre((c - 1.5) * pitch, (r - 1.0) * pitch);
      CHECK((t->corners_mm[0] - (centre + Eigen::Vector2d(-10, -10))).norm() < 1e-12);
      CHECK((t->corners_mm[2] - (centre + Eigen::Vector2d(10, 10))).norm() < 1e-12);
    }
  // The sample rectangle is the gap square between tags (1,0), (2,0), (1,1), (2,1).
  CHECK(b.sample.width() == Approx(6));
  CHECK(b.sample.height() == Approx(6));
  CHECK(b.sample.x0 == Approx(-0.5 * pitch + 10));
  CHECK(b.sample.y0 == Approx(-1.0 * pitch + 10));
  CHECK_NOTHROW(b.validate());
  // Printed without a window: paper where the sample rectangle is.
  const Scene scene(b);
  CHECK_FALSE(scene.has_window());
  const Eigen::Vector2d gap((b.sample.x0 + b.sample.x1) / 2, (b.sample.y0 + b.sample.y1) / 2);
  CHECK(scene.board_reflectance(gap.x(), gap.y()) == BoardAppearance{}.paper);
  o.gap_mm = 4;  // tag36h11's white border is 20/8 = 2.5 mm: two of them do not fit in 4 mm
  CHECK_THROWS_WITH(make_tag_grid_board(o), Contains("gap_mm"));
  o.gap_mm = 6;
  o.first_id = 580;  // tag36h11 has 587 ids
  CHECK_THROWS(make_tag_grid_board(o));
}
