#include "core/direction.hpp"

#include <cmath>
#include <string>

#include <Eigen/Geometry>

#include "core/error.hpp"

namespace btfkit {

Eigen::Vector3d direction_from_spherical(const Spherical& s) {
  const double sin_theta = std::sin(s.theta);
  return {sin_theta * std::cos(s.phi), sin_theta * std::sin(s.phi), std::cos(s.theta)};
}

Spherical spherical_from_direction(const Eigen::Vector3d& d) {
  const Eigen::Vector3d u = checked_direction(d, "direction");
  const double rho = std::hypot(u.x(), u.y());
  Spherical s;
  // atan2 rather than acos(z): acos loses half the digits near the poles.
  s.theta = std::atan2(rho, u.z());
  if (rho <= 1e-12) return s;  // phi is undefined on the axis
  s.phi = std::atan2(u.y(), u.x());
  if (s.phi < 0) s.phi += 2 * kPi;
  // A tiny negative phi plus 2 pi rounds to exactly 2 pi, which is outside [0, 2 pi).
  if (s.phi >= 2 * kPi) s.phi = 0;
  return s;
}

Eigen::Vector3d checked_direction(const Eigen::Vector3d& d, const char* what,
                                  bool upper_hemisphere) {
  if (!d.allFinite()) {
    throw Error(std::string(what) + ": direction is not finite");
  }
  // stableNorm: norm() under/overflows for vectors near the ends of the double range.
  const double n = d.stableNorm();
  if (n == 0) {
    throw Error(std::string(what) + ": direction is the zero vector");
  }
  const Eigen::Vector3d u = d / n;
  if (upper_hemisphere && u.z() < 0) {
    std::string message = what;  // appended, not concatenated: see camera_model.cpp
    message += ": direction points below the surface (z = ";
    message += std::to_string(u.z());
    message += " < 0)";
    throw Error(message);
  }
  return u;
}

double angle_between(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d ua = checked_direction(a, "angle_between: first");
  const Eigen::Vector3d ub = checked_direction(b, "angle_between: second");
  return std::atan2(ua.cross(ub).norm(), ua.dot(ub));
}

}  // namespace btfkit
