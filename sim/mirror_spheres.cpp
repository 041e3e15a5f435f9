#include "sim/mirror_spheres.hpp"

#include <cmath>

#include <Eigen/Geometry>

namespace btfkit::sim {
using Eigen::Vector2d;
using Eigen::Vector3d;

std::optional<double> ray_sphere(const MirrorSphere& s, const Vector3d& origin, const Vector3d& dir) {
  // |o + t d - c|^2 = r^2, in the numerically stable form (b' = d.(o - c)).
  const Vector3d oc = origin - s.centre_mm;
  const double a = dir.squaredNorm(), b = dir.dot(oc), c = oc.squaredNorm() - s.radius_mm * s.radius_mm;
  const double disc = b * b - a * c;
  if (disc < 0 || a <= 0) return std::nullopt;
  const double q = -(b + std::copysign(std::sqrt(disc), b));
  double t0 = q / a, t1 = q != 0 ? c / q : t0;
  if (t0 > t1) std::swap(t0, t1);
  if (t0 > 0) return t0;
  if (t1 > 0) return t1;  // origin inside: only for points on the surface itself (rounding)
  return std::nullopt;
}

std::optional<SphereHit> nearest_sphere(const std::vector<MirrorSphere>& spheres, const Vector3d& origin,
                                        const Vector3d& dir) {
  std::optional<SphereHit> best;
  for (size_t i = 0; i < spheres.size(); ++i) {
    const auto t = ray_sphere(spheres[i], origin, dir);
    if (!t || (best && *t >= best->t)) continue;
    SphereHit h;
    h.sphere = int(i);
    h.t = *t;
    h.point = origin + *t * dir;
    h.normal = (h.point - spheres[i].centre_mm) / spheres[i].radius_mm;
    best = h;
  }
  return best;
}

std::optional<Vector3d> reflection_point(const MirrorSphere& s, const Vector3d& eye, const Vector3d& target) {
  const Vector3d c = eye - s.centre_mm, l = target - s.centre_mm;
  const double R = s.radius_mm;
  if (c.norm() <= R || l.norm() <= R) return std::nullopt;
  const Vector3d e1 = c.normalized();
  Vector3d e2 = l - l.dot(e1) * e1;
  const double side = e2.norm();
  // The target on the eye's line: in front, the point facing the eye; behind, no reflection.
  if (side < 1e-12 * l.norm()) return l.dot(e1) > 0 ? std::optional<Vector3d>(s.centre_mm + R * e1) : std::nullopt;
  e2 /= side;
  const double phi_l = std::atan2(l.dot(e2), l.dot(e1));  // in (0, pi)
  auto normal = [&](double phi) { return Vector3d(std::cos(phi) * e1 + std::sin(phi) * e2); };
  // f = n.u - n.v: 1 - n.v > 0 at phi = 0 (n faces the eye), n.u - 1 < 0 at phi_l.
  auto f = [&](double phi) {
    const Vector3d n = normal(phi), p = s.centre_mm + R * n;
    return n.dot((eye - p).normalized()) - n.dot((target - p).normalized());
  };
  double lo = 0, hi = phi_l;
  for (int it = 0; it < 200 && hi - lo > 1e-15; ++it) {
    const double mid = 0.5 * (lo + hi);
    (f(mid) > 0 ? lo : hi) = mid;
  }
  const Vector3d n = normal(0.5 * (lo + hi)), p = s.centre_mm + R * n;
  if (n.dot(eye - p) <= 0 || n.dot(target - p) <= 0) return std::nullopt;  // grazing or behind
  return p;
}

namespace {

std::optional<Vector2d> image_of(const CameraModel& camera, const CameraPose& pose, const Vector3d& p) {
  const Vector3d pc = pose.R * p + pose.t;
  if (pc.z() <= 0) return std::nullopt;
  const Vector2d px = camera.project(pc);
  if (!(px.x() >= -0.5 && px.y() >= -0.5 && px.x() <= camera.width - 0.5 && px.y() <= camera.height - 0.5))
    return std::nullopt;
  return px;
}

// Nothing (another sphere) between a and b.
bool clear_path(const std::vector<MirrorSphere>& spheres, int own, const Vector3d& from, const Vector3d& to) {
  for (size_t i = 0; i < spheres.size(); ++i) {
    if (int(i) == own) continue;
    const auto t = ray_sphere(spheres[i], from, to - from);
    if (t && *t < 1) return false;
  }
  return true;
}

}  // namespace

SphereImagePoints sphere_image_points(const std::vector<MirrorSphere>& spheres, const CameraModel& camera,
                                      const CameraPose& pose, const std::optional<Vector3d>& led) {
  SphereImagePoints out;
  const Vector3d eye = pose.centre();
  for (int i = 0; i < int(spheres.size()); ++i) {
    out.centres.push_back(image_of(camera, pose, spheres[size_t(i)].centre_mm));
    std::optional<Vector2d> h;
    if (led)
      if (const auto p = reflection_point(spheres[size_t(i)], eye, *led))
        if (clear_path(spheres, i, *p, eye) && clear_path(spheres, i, *p, *led)) h = image_of(camera, pose, *p);
    out.highlights.push_back(h);
  }
  return out;
}

}  // namespace btfkit::sim
