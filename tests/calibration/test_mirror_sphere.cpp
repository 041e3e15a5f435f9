// The mirror-sphere geometry of light calibration against the law of reflection and exact
// constructions: the specular point, the ray a highlight gives back, two spheres' rays meeting at
// the LED, and the image-space refinement under pixel noise.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include <Eigen/Geometry>

#include "calibration/mirror_sphere.hpp"
#include "core/error.hpp"

using namespace btfkit;
using namespace btfkit::calibration;
using Eigen::Vector3d;

namespace {

CameraModel camera() {
  CameraModel c;
  c.width = 1280, c.height = 960, c.fx = c.fy = 2400, c.cx = 640, c.cy = 480;
  c.distortion.k1 = -0.05;
  return c;
}

const Sphere kA{{-55, 10, 12.7}, 12.7}, kB{{60, -5, 12.7}, 12.7};
const Vector3d kLed(120, -90, 260);

}  // namespace

TEST_CASE("mirror sphere: the specular point obeys the law of reflection", "[lights]") {
  const Vector3d eye(20, 30, 450);
  const auto p = specular_point(kA, eye, kLed);
  REQUIRE(p);
  const Vector3d n = (*p - kA.centre).normalized();
  CHECK((*p - kA.centre).norm() == Approx(kA.radius).epsilon(1e-12));
  const Vector3d to_eye = (eye - *p).normalized(), to_led = (kLed - *p).normalized();
  // The normal bisects the two directions, and all three lie in one plane.
  CHECK((to_eye + to_led).normalized().dot(n) == Approx(1).margin(1e-12));
  CHECK(std::abs(n.dot(to_eye.cross(to_led).normalized())) < 1e-12);
  // Reflecting the ray from the eye gives the direction to the LED.
  CHECK(reflect(-to_eye, n).dot(to_led) == Approx(1).margin(1e-12));
  CHECK_FALSE(specular_point(kA, kA.centre + Vector3d(0, 0, 5), kLed));  // an eye inside the sphere
}

TEST_CASE("mirror sphere: a highlight's pixel gives a ray through the LED, two spheres locate it", "[lights]") {
  const CameraModel cam = camera();
  const CameraPose pose = CameraPose::look_at({10, -20, 450}, {0, 0, 0}, {0, 1, 0});
  std::vector<Ray> rays;
  std::vector<HighlightObservation> obs;
  for (const Sphere& s : {kA, kB}) {
    const Vector3d p = *specular_point(s, pose.centre(), kLed);
    const Eigen::Vector2d px = cam.project(pose.R * p + pose.t);
    const auto ray = highlight_ray(cam, pose, s, px);
    REQUIRE(ray);
    CHECK((ray->origin - p).norm() < 1e-6);
    const Vector3d w = kLed - ray->origin;
    CHECK((w - w.dot(ray->dir) * ray->dir).norm() < 1e-6);  // the LED is on the ray
    rays.push_back(*ray);
    obs.push_back({&cam, pose, s, px});
  }
  const RayIntersection x = closest_point(rays);
  CHECK((x.point - kLed).norm() < 1e-5);
  CHECK(x.rms_distance_mm < 1e-6);
  CHECK_THROWS_WITH(closest_point({rays[0]}), Catch::Matchers::Contains("two spheres"));

  // With 0.1 px of noise on the highlights, over 200 trials: the image-space fit is at least as
  // close to the LED as the rays' closest point, and every fit's residual is at the noise level.
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 0.1);
  double sq_rays = 0, sq_fit = 0;
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<Ray> noisy_rays;
    std::vector<HighlightObservation> noisy = obs;
    for (auto& o : noisy) {
      o.pixel += Eigen::Vector2d(noise(rng), noise(rng));
      noisy_rays.push_back(*highlight_ray(cam, pose, o.sphere, o.pixel));
    }
    const Vector3d start = closest_point(noisy_rays).point;
    const LedFit fit = refine_led_position(noisy, start);
    CHECK(fit.converged);
    CHECK(fit.rms_px < 0.5);
    sq_rays += (start - kLed).squaredNorm();
    sq_fit += (fit.position - kLed).squaredNorm();
  }
  const double rms_rays = std::sqrt(sq_rays / 200), rms_fit = std::sqrt(sq_fit / 200);
  std::printf("lights: LED position error at 0.1 px noise, 2 spheres: rays' closest point %.3f mm, image-space fit %.3f mm\n",
              rms_rays, rms_fit);
  CHECK(rms_fit <= rms_rays * 1.001);
  CHECK(rms_fit < 10);

  // The reported uncertainty against Monte Carlo: with sigma px of noise, the fits' RMS spread along
  // the weakest direction is mm_per_px x sigma (linearised covariance sigma^2 (J^T J)^-1).
  const LedFit exact = refine_led_position(obs, kLed);
  REQUIRE(exact.mm_per_px > 0);
  const double sigma = 0.02;
  std::normal_distribution<double> small(0, sigma);
  double sq_weak = 0;
  for (int trial = 0; trial < 400; ++trial) {
    std::vector<HighlightObservation> noisy = obs;
    for (auto& o : noisy) o.pixel += Eigen::Vector2d(small(rng), small(rng));
    const LedFit fit = refine_led_position(noisy, kLed);
    sq_weak += std::pow((fit.position - kLed).dot(exact.weakest), 2);
  }
  const double rms_weak = std::sqrt(sq_weak / 400);
  std::printf("lights: spread along the weakest direction %.3f mm, predicted %.3f mm\n", rms_weak, exact.mm_per_px * sigma);
  CHECK(rms_weak == Approx(exact.mm_per_px * sigma).epsilon(0.15));
}
