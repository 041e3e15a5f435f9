#pragma once
// Directions in the sample frame (docs/architecture.md): right-handed, origin at the sample centre, z along the
// surface normal, x along the texture's columns. A direction points from the surface towards the
// camera or the light. theta is measured from +z, phi from +x towards +y. Angles are radians in
// code; degrees only at the edges (files people read, the command line).
#include <Eigen/Core>

namespace btfkit {

constexpr double kPi = 3.14159265358979323846;
constexpr double deg_to_rad(double deg) { return deg * kPi / 180.0; }
constexpr double rad_to_deg(double rad) { return rad * 180.0 / kPi; }

struct Spherical {
  double theta = 0;  // [0, pi], from the normal
  double phi = 0;    // [0, 2 pi), from +x towards +y; 0 at the pole
};

// Unit vector for (theta, phi).
Eigen::Vector3d direction_from_spherical(const Spherical& s);
// (theta, phi) of a direction. The input must be finite and non-zero (it is normalised first);
// otherwise throws btfkit::Error. phi is wrapped into [0, 2 pi) and set to 0 at the poles
// (within 1e-12 of the axis), where it is undefined.
Spherical spherical_from_direction(const Eigen::Vector3d& d);
// Normalises d; throws btfkit::Error naming `what` if d is zero, not finite, or (when
// upper_hemisphere is true) has z < 0.
Eigen::Vector3d checked_direction(const Eigen::Vector3d& d, const char* what,
                                  bool upper_hemisphere = false);
// Angle between two directions in radians, accurate near 0 and pi (atan2 form, not acos).
double angle_between(const Eigen::Vector3d& a, const Eigen::Vector3d& b);

}  // namespace btfkit
