#include "core/camera_model.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include <Eigen/LU>
#include <nlohmann/json.hpp>

#include "core/direction.hpp"
#include "core/error.hpp"

using Catch::Contains;
using Eigen::Vector2d;
using Eigen::Vector3d;

namespace {

// A 1280x960 camera with realistic barrel distortion; principal point at the image centre in the
// pixel-centre convention ((width - 1) / 2).
btfkit::CameraModel realistic_camera() {
  btfkit::CameraModel c;
  c.width = 1280;
  c.height = 960;
  c.fx = c.fy = 1000;
  c.cx = 639.5;
  c.cy = 479.5;
  c.distortion = {-0.2, 0.05, 0, 1e-3, -5e-4};  // k1, k2, k3, p1, p2
  return c;
}

btfkit::CameraModel ideal_camera() {
  btfkit::CameraModel c = realistic_camera();
  c.fy = 1010;  // unequal focal lengths catch swapped fx/fy
  c.distortion = {};
  return c;
}

// Pixel grid over the whole image, edges included (pixel centres span [0, w-1]; the image
// itself extends half a pixel further).
template <typename F>
void for_each_grid_pixel(const btfkit::CameraModel& c, F&& f) {
  for (double v = -0.5; v <= c.height - 0.5; v += (c.height) / 24.0) {
    for (double u = -0.5; u <= c.width - 0.5; u += (c.width) / 32.0) f(Vector2d(u, v));
  }
}

}  // namespace

TEST_CASE("K matrix", "[camera]") {
  const auto c = ideal_camera();
  Eigen::Matrix3d expected;
  expected << 1000, 0, 639.5, 0, 1010, 479.5, 0, 0, 1;
  CHECK(c.K() == expected);
  // K maps a camera-frame point to homogeneous pixels.
  const Vector3d p(120, -40, 800);
  const Vector3d h = c.K() * p;
  CHECK((h.head<2>() / h.z() - c.project(p)).norm() < 1e-12);
}

TEST_CASE("distort matches the Brown-Conrady closed form", "[camera]") {
  btfkit::CameraModel c = realistic_camera();

  SECTION("zero distortion is the identity") {
    c.distortion = {};
    CHECK(c.distort({0.3, -0.4}) == Vector2d(0.3, -0.4));
    CHECK(c.undistort({0.3, -0.4}) == Vector2d(0.3, -0.4));
  }
  SECTION("radial only") {
    c.distortion = {0.1, 0, 0, 0, 0};
    // r^2 = 0.25: factor 1 + 0.1 * 0.25 = 1.025.
    CHECK((c.distort({0.5, 0}) - Vector2d(0.5125, 0)).norm() < 1e-15);
    c.distortion = {0, 0, 2.0, 0, 0};
    // r^6 = 0.125 (r^2 = 0.5): factor 1.25.
    CHECK((c.distort({0.5, 0.5}) - Vector2d(0.625, 0.625)).norm() < 1e-15);
  }
  SECTION("tangential p1 only") {
    c.distortion = {0, 0, 0, 0.01, 0};
    // (0.2, 0.1), r^2 = 0.05: dx = 2 p1 x y = 4e-4, dy = p1 (r^2 + 2 y^2) = 7e-4.
    CHECK((c.distort({0.2, 0.1}) - Vector2d(0.2004, 0.1007)).norm() < 1e-15);
  }
  SECTION("tangential p2 only") {
    c.distortion = {0, 0, 0, 0, 0.01};
    // dx = p2 (r^2 + 2 x^2) = 1.3e-3, dy = 2 p2 x y = 4e-4.
    CHECK((c.distort({0.2, 0.1}) - Vector2d(0.2013, 0.1004)).norm() < 1e-15);
  }
  SECTION("all terms") {
    c.distortion = {-0.2, 0.05, 0.01, 1e-3, -5e-4};
    // (0.3, -0.4): r^2 = 0.25, radial = 1 - 0.05 + 0.003125 + 0.00015625 = 0.95328125.
    // x: 0.285984375 - 2.4e-4 (2 p1 x y) - 2.15e-4 (p2 (r^2 + 2x^2)) = 0.285529375
    // y: -0.3813125 + 5.7e-4 (p1 (r^2 + 2y^2)) + 1.2e-4 (2 p2 x y) = -0.3806225
    CHECK((c.distort({0.3, -0.4}) - Vector2d(0.285529375, -0.3806225)).norm() < 1e-15);
    // The principal point is a fixed point.
    CHECK(c.distort({0, 0}) == Vector2d(0, 0));
  }
}

TEST_CASE("undistort inverts distort over the whole image", "[camera]") {
  const auto c = realistic_camera();
  int points = 0;
  double worst = 0;
  for_each_grid_pixel(c, [&](const Vector2d& px) {
    // Undistorted grid -> distort -> undistort.
    const Vector2d n = c.normalized_from_pixel(px);
    const Vector2d back = c.undistort(c.distort(n));
    worst = std::max(worst, (back - n).norm());
    // Distorted grid -> undistort -> distort.
    const Vector2d again = c.distort(c.undistort(n));
    worst = std::max(worst, (again - n).norm());
    ++points;
  });
  CHECK(points == 33 * 25);
  CHECK(worst < 1e-12);
  // The distortion really is substantial at the corner (tens of pixels), so the test has teeth.
  const Vector2d corner = c.normalized_from_pixel({-0.5, -0.5});
  CHECK((c.distort(corner) - corner).norm() * c.fx > 50);
}

TEST_CASE("undistort rejects points it cannot invert", "[camera]") {
  btfkit::CameraModel c = realistic_camera();
  REQUIRE_THROWS_WITH(c.undistort({std::numeric_limits<double>::quiet_NaN(), 0}),
                      Contains("undistort") && Contains("not finite"));
  // r (1 - r^2) peaks at 0.385 (r = 1/sqrt 3): a distorted radius of 0.5 has no physical preimage.
  c.distortion = {-1, 0, 0, 0, 0};
  REQUIRE_THROWS_AS(c.undistort({0.5, 0}), btfkit::Error);
  REQUIRE_THROWS_WITH(c.undistort({0.5, 0}), Contains("undistort") && Contains("0.5"));
  // Here Newton does converge, but to the mirrored root near -1.18 (radial factor < 0), which
  // would put the ray on the other side of the image.
  REQUIRE_THROWS_WITH(c.undistort({0.45, 0}), Contains("fold"));
  // Inside the monotone region the same model inverts fine.
  CHECK((c.distort(c.undistort({0.3, 0.1})) - Vector2d(0.3, 0.1)).norm() < 1e-14);
}

TEST_CASE("distort is distort_normalized, and Newton's Jacobian is its derivative (rational model)", "[camera]") {
  btfkit::CameraModel c = realistic_camera();
  // Every coefficient non-zero, the denominator too (OpenCV's rational model); the points reach
  // past the image's corners (normalised radius 0.8) in every quadrant.
  c.distortion = {0.4, -0.3, 0.05, 1e-3, -5e-4, 0.7, -0.2, 0.03};  // k1 k2 k3 p1 p2 k4 k5 k6
  REQUIRE(c.distortion.is_rational());
  const std::array<double, 8> d = c.distortion.opencv_order();
  for (const Vector2d& p : {Vector2d(0, 0), Vector2d(0.3, -0.4), Vector2d(-0.55, 0.2), Vector2d(0.05, 0.6),
                            Vector2d(-0.7, -0.45), Vector2d(0.9, 0.1)}) {
    INFO("p = (" << p.x() << ", " << p.y() << ")");
    Vector2d direct;
    btfkit::distort_normalized<double>(d.data(), p.x(), p.y(), direct.x(), direct.y());
    CHECK(c.distort(p) == direct);  // the one formula, to the last bit
    Eigen::Matrix2d jacobian;
    CHECK(c.distort(p, jacobian) == direct);  // Newton's residual is distort's too
    // Central differences: truncation h^2 |f'''| / 6 ~ 1e-10 |f'''| and rounding eps / h ~ 2e-11
    // for h = 1e-5 (measured: 3e-11), both far under the 1e-7 allowed (relative to the largest
    // entry, about 1); the smallest terms, the tangential ones, move entries by 3e-4 and more.
    constexpr double h = 1e-5;
    Eigen::Matrix2d numeric;
    numeric.col(0) = (c.distort(p + Vector2d(h, 0)) - c.distort(p - Vector2d(h, 0))) / (2 * h);
    numeric.col(1) = (c.distort(p + Vector2d(0, h)) - c.distort(p - Vector2d(0, h))) / (2 * h);
    INFO("jacobian\n" << jacobian << "\nnumeric\n" << numeric);
    CHECK((jacobian - numeric).cwiseAbs().maxCoeff() <= 1e-7 * jacobian.cwiseAbs().maxCoeff());
    // And Newton with it inverts the rational model.
    CHECK((c.undistort(c.distort(p)) - p).norm() < 1e-12);
  }
}

TEST_CASE("project with zero distortion is the pinhole closed form", "[camera]") {
  const auto c = ideal_camera();
  const Vector3d p(100, -50, 2000);
  // u = fx X / Z + cx = 1000 * 0.05 + 639.5; v = fy Y / Z + cy = 1010 * -0.025 + 479.5.
  CHECK((c.project(p) - Vector2d(689.5, 454.25)).norm() < 1e-12);
  CHECK(c.project({0, 0, 5}) == Vector2d(639.5, 479.5));
  // Scaling the point along its ray does not move the pixel.
  CHECK((c.project(3.7 * p) - c.project(p)).norm() < 1e-12);
  // unproject is exact too: ray (x/z, y/z, 1).
  CHECK((c.unproject({689.5, 454.25}) - Vector3d(0.05, -0.025, 1)).norm() < 1e-15);
}

TEST_CASE("project rejects points not in front of the camera", "[camera]") {
  const auto c = realistic_camera();
  REQUIRE_THROWS_AS(c.project({0, 0, 0}), btfkit::Error);
  REQUIRE_THROWS_WITH(c.project({1, 2, -3}), Contains("in front of the camera"));
  REQUIRE_THROWS_AS(c.project({0, 0, std::numeric_limits<double>::quiet_NaN()}), btfkit::Error);
}

TEST_CASE("project and unproject are inverse", "[camera]") {
  const auto c = realistic_camera();
  double worst_pixel = 0, worst_ray = 0;
  for_each_grid_pixel(c, [&](const Vector2d& px) {
    const Vector3d ray = c.unproject(px);
    CHECK(ray.z() == 1);
    worst_pixel = std::max(worst_pixel, (c.project(2.5 * ray) - px).norm());
    // And the other way: a 3D point back to its ray.
    const Vector3d p = 700.0 * c.unproject(px + Vector2d(0.3, -0.2));
    worst_ray = std::max(worst_ray, (c.unproject(c.project(p)) * p.z() - p).norm());
  });
  CHECK(worst_pixel < 1e-10);
  CHECK(worst_ray < 1e-9);  // mm at 700 mm
}

TEST_CASE("pixel <-> normalised", "[camera]") {
  const auto c = ideal_camera();
  CHECK((c.pixel_from_normalized({0.1, -0.2}) - Vector2d(739.5, 277.5)).norm() < 1e-12);
  CHECK((c.normalized_from_pixel({739.5, 277.5}) - Vector2d(0.1, -0.2)).norm() < 1e-15);
}

TEST_CASE("validate", "[camera]") {
  auto c = realistic_camera();
  CHECK_NOTHROW(c.validate());
  c.width = 0;
  REQUIRE_THROWS_WITH(c.validate(), Contains("size"));
  c = realistic_camera();
  c.fy = -1;
  REQUIRE_THROWS_WITH(c.validate(), Contains("focal"));
  c = realistic_camera();
  c.cx = std::numeric_limits<double>::infinity();
  REQUIRE_THROWS_WITH(c.validate(), Contains("cx"));
  c = realistic_camera();
  c.distortion.k2 = std::numeric_limits<double>::quiet_NaN();
  REQUIRE_THROWS_WITH(c.validate(), Contains("k2"));
  REQUIRE_THROWS_AS(btfkit::CameraModel{}.validate(), btfkit::Error);
}

TEST_CASE("look_at", "[camera]") {
  const auto c = realistic_camera();

  SECTION("straight down onto the sample") {
    // From above, with the sample's +y up in the image: x stays +x, y and z flip.
    const auto pose = btfkit::CameraPose::look_at({0, 0, 500}, {0, 0, 0}, {0, 1, 0});
    CHECK((pose.R - Eigen::Vector3d(1, -1, -1).asDiagonal().toDenseMatrix()).norm() < 1e-15);
    CHECK((pose.t - Vector3d(0, 0, 500)).norm() < 1e-12);
  }

  SECTION("oblique view") {
    const Vector3d centre(180, -320, 410), target(5, 12, 0), up(0, 0, 1);
    const auto pose = btfkit::CameraPose::look_at(centre, target, up);
    const Eigen::Matrix3d& R = pose.R;
    CHECK((R * R.transpose() - Eigen::Matrix3d::Identity()).norm() < 1e-14);
    CHECK(R.determinant() == Approx(1.0).epsilon(1e-14));
    CHECK((pose.centre() - centre).norm() < 1e-12);

    // The target is on the optical axis, in front of the camera.
    const Vector3d target_cam = R * target + pose.t;
    CHECK(target_cam.z() == Approx((target - centre).norm()));
    CHECK((c.project(target_cam) - Vector2d(c.cx, c.cy)).norm() < 1e-9);

    // Up has no image-x component and points up the image (negative y).
    const Vector3d up_cam = R * up;
    CHECK(up_cam.x() == Approx(0).margin(1e-15));
    CHECK(up_cam.y() < 0);
    // -y is exactly up made orthogonal to the view direction: the closest image direction.
    const Vector3d z = (target - centre).normalized();
    const Vector3d up_perp = (up - up.dot(z) * z).normalized();
    CHECK((-R.row(1).transpose() - up_perp).norm() < 1e-15);
    // A point above the target lands above the principal point.
    CHECK(c.project(R * (target + Vector3d(0, 0, 10)) + pose.t).y() < c.cy);
  }

  SECTION("invalid input") {
    REQUIRE_THROWS_WITH(btfkit::CameraPose::look_at({0, 0, 5}, {0, 0, 0}, {0, 0, 1}),
                        Contains("parallel"));
    REQUIRE_THROWS_WITH(btfkit::CameraPose::look_at({0, 0, 5}, {0, 0, 0}, {0, 0, -2}),
                        Contains("parallel"));
    REQUIRE_THROWS_AS(btfkit::CameraPose::look_at({1, 2, 3}, {1, 2, 3}, {0, 0, 1}),
                      btfkit::Error);
    REQUIRE_THROWS_AS(btfkit::CameraPose::look_at({1, 2, 3}, {0, 0, 0}, {0, 0, 0}),
                      btfkit::Error);
  }
}

TEST_CASE("camera JSON", "[camera][json]") {
  auto c = realistic_camera();
  c.distortion.k3 = 1.0 / 3.0;  // not exactly representable in decimal: round trip must be exact

  const nlohmann::json j = c;
  CHECK(j.at("width") == 1280);
  CHECK(j.at("cy") == 479.5);
  CHECK(j.at("distortion").at("k1") == -0.2);
  CHECK(j.at("distortion").at("p2") == -5e-4);

  const auto back = nlohmann::json::parse(j.dump()).get<btfkit::CameraModel>();
  CHECK(back.width == c.width);
  CHECK(back.height == c.height);
  CHECK(back.fx == c.fx);
  CHECK(back.fy == c.fy);
  CHECK(back.cx == c.cx);
  CHECK(back.cy == c.cy);
  CHECK(back.distortion.k1 == c.distortion.k1);
  CHECK(back.distortion.k2 == c.distortion.k2);
  CHECK(back.distortion.k3 == c.distortion.k3);
  CHECK(back.distortion.p1 == c.distortion.p1);
  CHECK(back.distortion.p2 == c.distortion.p2);

  SECTION("missing fields are named") {
    nlohmann::json bad = j;
    bad.erase("fx");
    REQUIRE_THROWS_AS(bad.get<btfkit::CameraModel>(), btfkit::Error);
    REQUIRE_THROWS_WITH(bad.get<btfkit::CameraModel>(), "camera: missing field 'fx'");
    bad = j;
    bad["distortion"].erase("k2");
    REQUIRE_THROWS_WITH(bad.get<btfkit::CameraModel>(), "camera: missing field 'distortion.k2'");
    bad = j;
    bad.erase("distortion");
    REQUIRE_THROWS_WITH(bad.get<btfkit::CameraModel>(), Contains("'distortion'"));
  }
  SECTION("invalid fields are named") {
    nlohmann::json bad = j;
    bad["fy"] = "1000";
    REQUIRE_THROWS_WITH(bad.get<btfkit::CameraModel>(), Contains("'fy'") && Contains("number"));
    bad = j;
    bad["width"] = 1280.5;
    REQUIRE_THROWS_WITH(bad.get<btfkit::CameraModel>(),
                        Contains("'width'") && Contains("integer"));
    bad = j;
    bad["height"] = 1e12;
    REQUIRE_THROWS_WITH(bad.get<btfkit::CameraModel>(), Contains("'height'"));
    bad = j;
    bad["height"] = 5000000000LL;
    REQUIRE_THROWS_WITH(bad.get<btfkit::CameraModel>(), Contains("'height'"));
    bad = j;
    bad["distortion"] = 0.1;
    REQUIRE_THROWS_WITH(bad.get<btfkit::CameraModel>(), Contains("'distortion'"));
    REQUIRE_THROWS_WITH(nlohmann::json::array().get<btfkit::CameraModel>(),
                        Contains("JSON object"));
  }
  SECTION("from_json validates") {
    nlohmann::json bad = j;
    bad["fx"] = 0;
    REQUIRE_THROWS_WITH(bad.get<btfkit::CameraModel>(), Contains("focal"));
    bad = j;
    bad["width"] = -4;
    REQUIRE_THROWS_WITH(bad.get<btfkit::CameraModel>(), Contains("size"));
  }
  SECTION("a rejected input leaves the target untouched") {
    nlohmann::json bad = j;
    bad["cy"] = nullptr;
    btfkit::CameraModel target = ideal_camera();
    REQUIRE_THROWS_AS(btfkit::from_json(bad, target), btfkit::Error);
    CHECK(target.fy == 1010);
  }
}

TEST_CASE("pose JSON", "[camera][json]") {
  const auto pose = btfkit::CameraPose::look_at({180, -320, 410}, {5, 12, 0}, {0, 0, 1});
  const nlohmann::json j = pose;
  REQUIRE(j.at("R").size() == 3);
  CHECK(j.at("R").at(1).at(2) == pose.R(1, 2));
  CHECK(j.at("t").at(2) == pose.t.z());

  const auto back = nlohmann::json::parse(j.dump()).get<btfkit::CameraPose>();
  CHECK(back.R == pose.R);
  CHECK(back.t == pose.t);

  nlohmann::json bad = j;
  bad.erase("t");
  REQUIRE_THROWS_WITH(bad.get<btfkit::CameraPose>(), "pose: missing field 't'");
  bad = j;
  bad.erase("R");
  REQUIRE_THROWS_WITH(bad.get<btfkit::CameraPose>(), "pose: missing field 'R'");
  bad = j;
  bad["t"] = {1, 2};
  REQUIRE_THROWS_WITH(bad.get<btfkit::CameraPose>(), Contains("'t'"));
  bad = j;
  bad["R"][2] = {1, "x", 0};
  REQUIRE_THROWS_WITH(bad.get<btfkit::CameraPose>(), Contains("'R'"));
  bad = j;
  bad["R"] = {{1, 0, 0}, {0, 1, 0}, {0, 0, -1}};  // a reflection
  REQUIRE_THROWS_WITH(bad.get<btfkit::CameraPose>(), Contains("rotation"));
  bad["R"] = {{2, 0, 0}, {0, 1, 0}, {0, 0, 1}};  // not orthonormal
  REQUIRE_THROWS_WITH(bad.get<btfkit::CameraPose>(), Contains("rotation"));
}

TEST_CASE("rig geometry: the turntable turns the sample, the nominal pose looks at its centre", "[core][camera]") {
  using namespace btfkit;
  // The sample turned by +90 degrees: the rig's +x is the sample's -y.
  const Eigen::Vector3d x = turntable_rig_to_sample(90) * Eigen::Vector3d::UnitX();
  CHECK((x - Eigen::Vector3d(0, -1, 0)).norm() < 1e-12);
  const Eigen::Vector3d dir = direction_from_spherical({deg_to_rad(30), 0});
  const CameraPose p = nominal_view_pose(dir, 450, 90);
  const Spherical s = spherical_from_direction(p.centre().normalized());
  CHECK(p.centre().norm() == Approx(450));
  CHECK(rad_to_deg(s.theta) == Approx(30));
  CHECK(std::remainder(rad_to_deg(s.phi) + 90, 360) == Approx(0).margin(1e-9));
  // The optical axis (camera +z) points from the centre to the sample centre.
  const Eigen::Vector3d axis = p.R.transpose() * Eigen::Vector3d::UnitZ();
  CHECK((axis + p.centre().normalized()).norm() < 1e-9);
  // Straight down works too (the "up" hint switches to the rig's +y).
  CHECK(nominal_view_pose(Eigen::Vector3d::UnitZ(), 300, 0).centre().z() == Approx(300));
}
