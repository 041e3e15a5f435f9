#pragma once
// Chrome (mirror) spheres lying on the board, the targets of light calibration: geometry only
// (ray intersection, the mirror reflection) and the exact image positions a light calibration
// measures (each sphere's highlight of an LED, its centre). Shading is in sim/render.cpp.
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "core/camera_model.hpp"

namespace btfkit::sim {

struct MirrorSphere {
  Eigen::Vector3d centre_mm{0, 0, 0};  // sample frame
  double radius_mm = 1;
};

// How the spheres look (docs/sim.md, "Mirror spheres").
struct MirrorSpheres {
  std::vector<MirrorSphere> spheres;
  double reflectance = 0.6;      // of the mirror, grey
  double led_radius_mm = 2.5;    // an LED is an emitting sphere of this radius in reflections
  double environment = 0.01;     // radiance of the room a reflected ray sees when it misses the LED
  bool empty() const { return spheres.empty(); }
};

// Nearest t > 0 at which origin + t dir (dir of any non-zero length) meets the sphere.
std::optional<double> ray_sphere(const MirrorSphere& s, const Eigen::Vector3d& origin, const Eigen::Vector3d& dir);

struct SphereHit {
  int sphere = -1;
  double t = 0;
  Eigen::Vector3d point, normal;
};
// The nearest sphere along the ray.
std::optional<SphereHit> nearest_sphere(const std::vector<MirrorSphere>& spheres, const Eigen::Vector3d& origin,
                                        const Eigen::Vector3d& dir);

// Mirror reflection of direction d at unit normal n.
inline Eigen::Vector3d reflect(const Eigen::Vector3d& d, const Eigen::Vector3d& n) { return d - 2 * d.dot(n) * n; }

// The point of `s` at which light from `target` reflects towards `eye` (both outside the sphere):
// its normal bisects the unit directions to eye and target. Solved by bisection on the great circle
// in the plane of eye, target and centre, between the points facing each (where the residual
// n.u - n.v changes sign). Empty when the point faces away from the eye or the target.
std::optional<Eigen::Vector3d> reflection_point(const MirrorSphere& s, const Eigen::Vector3d& eye,
                                                const Eigen::Vector3d& target);

// The truth a light calibration measures in one frame, one entry per sphere: the image position
// (through `camera` with its distortion, pixel-centre convention) of the sphere's highlight of
// the LED centred at `led` (none: all empty), and of each sphere's centre. Empty where not
// visible: the highlight point hidden by another sphere from the camera, or its path from the
// LED blocked by another sphere, a point behind the camera or outside the image.
struct SphereImagePoints {
  std::vector<std::optional<Eigen::Vector2d>> highlights, centres;
};
SphereImagePoints sphere_image_points(const std::vector<MirrorSphere>& spheres, const CameraModel& camera,
                                      const CameraPose& pose, const std::optional<Eigen::Vector3d>& led);

}  // namespace btfkit::sim
