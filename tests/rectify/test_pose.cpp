// The board's pose from a homography and its refinement, against closed forms: exact recovery
// from a noise-free homography (whatever its scale and sign, from above or below the board), and
// from noisy corners an error as small as the Cramer-Rao bound of the measurement allows.
#include <cmath>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <catch2/catch.hpp>

#include "core/direction.hpp"
#include "core/error.hpp"
#include "rectify/edge_refine.hpp"
#include "rectify/pose.hpp"
#include "sim/random.hpp"

using namespace btfkit;
using namespace btfkit::rectify;
using Eigen::Matrix3d;
using Eigen::Vector2d;
using Eigen::Vector3d;

namespace {

CameraModel lens() {
  CameraModel c;
  c.width = 1280;
  c.height = 960;
  c.fx = 2200;
  c.fy = 2180;
  c.cx = 645;
  c.cy = 476;
  c.distortion = {-0.12, 0.05, 0, 3e-4, -2e-4};
  return c;
}

// The exact homography (board mm -> undistorted pixels) of a pose: K [r1 r2 t], H(2,2) = 1.
Matrix3d homography_of(const CameraPose& p, const CameraModel& cam) {
  Matrix3d M;
  M << p.R.col(0), p.R.col(1), p.t;
  const Matrix3d H = cam.K() * M;
  return H / H(2, 2);
}

// A camera `distance` mm from the sample centre towards (theta, phi), looking at it, image up
// roughly towards +z, then turned by `roll_deg` about its axis.
CameraPose camera_at(double theta_deg, double phi_deg, double distance, double roll_deg = 0) {
  const Vector3d dir = direction_from_spherical({deg_to_rad(theta_deg), deg_to_rad(phi_deg)});
  const Vector3d up = std::abs(dir.z()) > 0.99 ? Vector3d(0, 1, 0) : Vector3d(0, 0, 1);
  CameraPose p = CameraPose::look_at(distance * dir, Vector3d(0, 0, 0), up);
  p.R = Eigen::AngleAxisd(deg_to_rad(roll_deg), Vector3d::UnitZ()).toRotationMatrix() * p.R;
  p.t = -p.R * (distance * dir);
  return p;
}

// Tag corners of a ring board (16 tags of 10 mm around a 40 mm sample), through the pose and the
// lens, with Gaussian noise of sigma px in the distorted image.
std::vector<Correspondence> corners(const CameraPose& pose, const CameraModel& cam, double sigma, std::uint64_t seed) {
  std::vector<Correspondence> c;
  int id = 0;
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 5; ++j) {
      if (i > 0 && i < 4 && j > 0 && j < 4) continue;  // the sample's place
      const Vector2d centre(-40 + 20 * i, -40 + 20 * j);
      for (int k = 0; k < 4; ++k) {
        Correspondence x;
        x.board_mm = centre + Vector2d(k == 1 || k == 2 ? 5 : -5, k < 2 ? -5 : 5);
        x.tag_id = id;
        const std::uint64_t key = sim::hash_combine(seed, std::uint64_t(c.size()));
        x.pixel = cam.project(pose.R * Vector3d(x.board_mm.x(), x.board_mm.y(), 0) + pose.t) +
                  sigma * Vector2d(sim::standard_normal(key), sim::standard_normal(key + 77));
        x.pixel_undistorted = cam.pixel_from_normalized(cam.undistort(cam.normalized_from_pixel(x.pixel)));
        x.sigma_px = sigma > 0 ? sigma : 0.02;
        c.push_back(x);
      }
      ++id;
    }
  return c;
}

double rotation_error_deg(const Matrix3d& a, const Matrix3d& b) {
  return rad_to_deg(Eigen::AngleAxisd(a * b.transpose()).angle());
}

// The Cramer-Rao bound of the view direction's error (RMS angle, degrees) for corners with
// independent Gaussian noise of sigma px: sigma^2 (J^T J)^-1 mapped through the view direction's
// derivative, both by central differences of CameraModel::project (not of the code under test).
double view_dir_bound_deg(const CameraPose& pose, const CameraModel& cam, const std::vector<Correspondence>& c,
                          double sigma) {
  auto perturbed = [&](int k, double h) {
    CameraPose p = pose;
    Vector3d w = Vector3d::Zero(), dt = Vector3d::Zero();
    (k < 3 ? w : dt)[k % 3] = h;
    if (k < 3) p.R = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix() * pose.R;
    p.t = pose.t + dt;
    return p;
  };
  Eigen::MatrixXd J(2 * c.size(), 6);
  Eigen::Matrix<double, 3, 6> G;
  for (int k = 0; k < 6; ++k) {
    const double h = k < 3 ? 1e-6 : 1e-4;
    const CameraPose a = perturbed(k, h), b = perturbed(k, -h);
    for (size_t i = 0; i < c.size(); ++i)
      J.block<2, 1>(long(2 * i), k) = (project_board_point(a, cam, c[i].board_mm) - project_board_point(b, cam, c[i].board_mm)) / (2 * h);
    G.col(k) = (a.centre().normalized() - b.centre().normalized()) / (2 * h);
  }
  const Eigen::Matrix<double, 6, 6> cov = sigma * sigma * (J.transpose() * J).inverse();
  return rad_to_deg(std::sqrt((G * cov * G.transpose()).trace()));
}

}  // namespace

TEST_CASE("pose from a noise-free homography is exact, whatever its scale and sign", "[rectify][pose]") {
  const CameraModel cam = lens();
  for (const auto& [theta, phi, dist, roll] : {std::tuple{0.0, 0.0, 450.0, 0.0}, {35.0, 20.0, 450.0, 10.0},
                                              {65.0, 110.0, 600.0, -30.0}, {80.0, 250.0, 300.0, 175.0}}) {
    const CameraPose truth = camera_at(theta, phi, dist, roll);
    const Matrix3d H = homography_of(truth, cam);
    for (double scale : {1.0, -1.0, 3.7e-3, -250.0}) {
      INFO("theta " << theta << ", phi " << phi << ", scale " << scale);
      const CameraPose p = pose_from_homography(scale * H, cam.K());
      CHECK((p.R - truth.R).cwiseAbs().maxCoeff() < 1e-9);
      CHECK((p.t - truth.t).cwiseAbs().maxCoeff() < 1e-9 * dist);
      CHECK(p.t.z() > 0);
      CHECK(p.R.determinant() == Approx(1).margin(1e-12));
      CHECK(angle_deg(view_direction(p), truth.centre().normalized()) < 1e-9);
    }
  }
}

TEST_CASE("pose from a homography: the board seen from below, and a mirrored board", "[rectify][pose]") {
  const CameraModel cam = lens();
  SECTION("a camera under the board (z < 0): still a proper rotation, the board in front") {
    const CameraPose truth = camera_at(150, 40, 450, 20);  // theta 150: below the plane
    REQUIRE(truth.centre().z() < 0);
    const CameraPose p = pose_from_homography(-2 * homography_of(truth, cam), cam.K());
    CHECK((p.R - truth.R).cwiseAbs().maxCoeff() < 1e-9);
    CHECK((p.t - truth.t).cwiseAbs().maxCoeff() < 1e-6);
    CHECK(view_direction(p).z() < 0);
  }
  SECTION("a mirrored board (x -> -x, e.g. a board file with its corners in the wrong order)") {
    // On the plane z = 0 the mirror is the rotation by 180 degrees about y: the pose found is
    // R diag(-1, 1, -1) with the same t, which puts the camera under the board.
    const CameraPose truth = camera_at(30, 60, 450);
    const Matrix3d mirror = Eigen::Vector3d(-1, 1, 1).asDiagonal();
    const CameraPose p = pose_from_homography(homography_of(truth, cam) * mirror, cam.K());
    const Matrix3d flipped = truth.R * Eigen::Vector3d(-1, 1, -1).asDiagonal();
    CHECK((p.R - flipped).cwiseAbs().maxCoeff() < 1e-9);
    CHECK((p.t - truth.t).cwiseAbs().maxCoeff() < 1e-6);
    CHECK(p.R.determinant() == Approx(1).margin(1e-12));
    CHECK(view_direction(p).z() == Approx(-truth.centre().normalized().z()).margin(1e-9));
  }
  SECTION("a degenerate homography is an error") {
    CHECK_THROWS_AS(pose_from_homography(Matrix3d::Zero(), cam.K()), Error);
    Matrix3d nan = Matrix3d::Identity();
    nan(0, 1) = NAN;
    CHECK_THROWS_AS(pose_from_homography(nan, cam.K()), Error);
  }
}

TEST_CASE("pose refinement: exact without noise, at the Cramer-Rao bound with it", "[rectify][pose]") {
  const CameraModel cam = lens();
  SECTION("noise-free corners, a start 3 degrees and 20 mm off: the true pose") {
    const CameraPose truth = camera_at(50, 70, 450, 5);
    CameraPose start = truth;
    start.R = Eigen::AngleAxisd(deg_to_rad(3), Vector3d(1, 2, 0.5).normalized()).toRotationMatrix() * truth.R;
    start.t += Vector3d(12, -9, 13);
    bool converged = false;
    const CameraPose p = refine_pose(start, corners(truth, cam, 0, 1), cam, {}, &converged);
    CHECK(converged);
    CHECK(rotation_error_deg(p.R, truth.R) < 1e-7);
    CHECK((p.centre() - truth.centre()).norm() < 1e-6);
  }
  SECTION("corners with 0.02 px noise: the view direction as accurate as the data allow") {
    const double sigma = 0.02;
    for (const auto& [theta, phi] : {std::pair{0.0, 0.0}, {40.0, 30.0}, {65.0, 200.0}}) {
      const CameraPose truth = camera_at(theta, phi, 450, 7);
      double sq_refined = 0, sq_closed = 0, bound = 0;
      const int draws = 30;
      for (int d = 0; d < draws; ++d) {
        const auto c = corners(truth, cam, sigma, 1000 + std::uint64_t(d));
        const CameraPose p0 = pose_from_homography(fit_homography_dlt(c), cam.K());
        const CameraPose p = refine_pose(p0, c, cam);
        sq_closed += std::pow(angle_deg(view_direction(p0), truth.centre()), 2);
        sq_refined += std::pow(angle_deg(view_direction(p), truth.centre()), 2);
        if (d == 0) bound = view_dir_bound_deg(truth, cam, c, sigma);
      }
      const double rms = std::sqrt(sq_refined / draws), rms_closed = std::sqrt(sq_closed / draws);
      INFO("theta " << theta << ": view direction RMS error " << rms << " deg (closed form " << rms_closed
                    << "), Cramer-Rao bound " << bound << " deg");
      // Efficient: within the sampling spread of 30 draws of the bound (chi-square, 2 dof).
      CHECK(rms < 1.35 * bound);
      CHECK(rms > 0.65 * bound);
      CHECK(rms < 0.05);  // the acceptance figure, with a wide margin at 0.02 px
      // Off the normal the closed form (the homography's 8 parameters forced onto a pose's 6)
      // is several times worse: the refinement is what reaches the bound.
      if (theta > 0) CHECK(rms < 0.5 * rms_closed);
    }
  }
  SECTION("fewer than four points is an error") {
    const CameraPose truth = camera_at(10, 0, 450);
    auto c = corners(truth, cam, 0, 1);
    c.resize(3);
    CHECK_THROWS_AS(refine_pose(truth, c, cam), Error);
  }
}
