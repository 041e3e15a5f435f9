#pragma once
// The geometry of light calibration with mirror (chrome) spheres: where an LED's highlight sits on
// a sphere seen from a camera, the reflected ray a measured highlight gives, the point closest to
// several such rays (an LED's near-field position), and its refinement by the highlights'
// image-space error (Ackermann et al. 2013: distances between rays weight far spheres wrongly).
// All in one frame (the sample frame), lengths in mm.
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "core/camera_model.hpp"

namespace btfkit::calibration {

struct Sphere {
  Eigen::Vector3d centre{0, 0, 0};
  double radius = 0;
};

struct Ray {
  Eigen::Vector3d origin{0, 0, 0}, dir{0, 0, 1};  // dir unit
};

// The nearest intersection of a ray with the sphere, in front of its origin.
std::optional<Eigen::Vector3d> first_hit(const Ray& ray, const Sphere& s);
// Mirror reflection of direction d at unit normal n.
Eigen::Vector3d reflect(const Eigen::Vector3d& d, const Eigen::Vector3d& n);

// The point of the sphere where light from `light` reflects towards `eye` (the normal bisects the
// directions to both): in the plane of the centre, eye and light, found by bisection on the great
// circle to 1e-12 rad. Empty when eye or light is inside the sphere, or they are aligned with the
// centre on opposite sides (no reflection).
std::optional<Eigen::Vector3d> specular_point(const Sphere& s, const Eigen::Vector3d& eye, const Eigen::Vector3d& light);

// The reflected ray of a highlight seen at `pixel` (distorted, pixel-centre convention) by a camera
// at `pose` (sample frame -> camera): from the point the pixel's ray meets the sphere. Empty if the
// pixel's ray misses the sphere.
std::optional<Ray> highlight_ray(const CameraModel& camera, const CameraPose& pose, const Sphere& s,
                                 const Eigen::Vector2d& pixel);

// The point with the least sum of squared distances to the rays (lines), and its RMS distance to
// them. Throws Error for fewer than two rays, or parallel ones.
struct RayIntersection {
  Eigen::Vector3d point{0, 0, 0};
  double rms_distance_mm = 0;
};
RayIntersection closest_point(const std::vector<Ray>& rays);

// One highlight measurement of an LED: the camera that saw it, where, and on which sphere.
struct HighlightObservation {
  const CameraModel* camera = nullptr;
  CameraPose pose;
  Sphere sphere;
  Eigen::Vector2d pixel{0, 0};
};

struct LedFit {
  Eigen::Vector3d position{0, 0, 0};
  double rms_px = 0;  // of the highlights, predicted against measured
  // How far the position moves per pixel of highlight error, along its worst-determined direction
  // (`weakest`, unit): sqrt of the largest eigenvalue of (J^T J)^-1. Large for an LED in line with
  // two spheres, whose rays then nearly coincide.
  double mm_per_px = 0;
  Eigen::Vector3d weakest{0, 0, 1};
  int iterations = 0;
  bool converged = false;
};

// Gauss-Newton on the LED position from `start`, minimising the highlights' image-space error
// (the prediction: specular_point projected through each camera). Three parameters and a 1-D root
// solve inside the cost: central differences, Levenberg damping. Throws Error with fewer than two
// observations.
LedFit refine_led_position(const std::vector<HighlightObservation>& observations, const Eigen::Vector3d& start,
                           int max_iterations = 30);

}  // namespace btfkit::calibration
