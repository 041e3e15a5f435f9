// The plane, the cylinder and the sphere of render/geometry.hpp, intersected in closed form.
#include <algorithm>
#include <cmath>
#include <utility>

#include "core/direction.hpp"
#include "render/geometry.hpp"

namespace btfkit::render {
namespace {

constexpr double kRadius = 0.5;

double azimuth_u(double x, double y) {
  double phi = std::atan2(y, x);
  if (phi < 0) phi += 2 * kPi;
  return phi / (2 * kPi);
}

class Plane final : public Geometry {
 public:
  std::optional<SurfacePoint> intersect(const Ray& r, double t_min, double t_max) const override {
    if (r.dir.z() == 0) return std::nullopt;
    const double t = -r.origin.z() / r.dir.z();
    if (!(t > t_min && t < t_max)) return std::nullopt;
    const Eigen::Vector3d p = r.origin + t * r.dir;
    if (std::abs(p.x()) > 0.5 || std::abs(p.y()) > 0.5) return std::nullopt;
    SurfacePoint s;
    s.t = t, s.position = {p.x(), p.y(), 0};
    s.uv = {p.x() + 0.5, p.y() + 0.5};
    return s;
  }
  double radius() const override { return std::sqrt(0.5); }
};

// The two roots of |o + t d|^2 = r^2 over the components `mask` selects (the sphere: all three;
// the cylinder: x and y), nearest first.
bool quadratic_roots(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& mask, double& t0,
                     double& t1) {
  const Eigen::Vector3d om = o.cwiseProduct(mask), dm = d.cwiseProduct(mask);
  const double a = dm.squaredNorm(), b = om.dot(dm), c = om.squaredNorm() - kRadius * kRadius;
  if (a == 0) return false;
  const double disc = b * b - a * c;
  if (disc < 0) return false;
  // The stable form: q = -(b + sign(b) sqrt(disc)), roots q/a and c/q.
  const double q = -(b + std::copysign(std::sqrt(disc), b));
  t0 = q / a;
  t1 = q != 0 ? c / q : t0;
  if (t0 > t1) std::swap(t0, t1);
  return true;
}

class Cylinder final : public Geometry {
 public:
  std::optional<SurfacePoint> intersect(const Ray& r, double t_min, double t_max) const override {
    double t0, t1;
    if (!quadratic_roots(r.origin, r.dir, {1, 1, 0}, t0, t1)) return std::nullopt;
    for (const double t : {t0, t1}) {
      if (!(t > t_min && t < t_max)) continue;
      const Eigen::Vector3d p = r.origin + t * r.dir;
      if (std::abs(p.z()) > 0.5) continue;
      SurfacePoint s;
      s.t = t, s.position = p;
      s.normal = Eigen::Vector3d(p.x(), p.y(), 0).normalized();
      s.tangent = {-s.normal.y(), s.normal.x(), 0};
      s.bitangent = Eigen::Vector3d::UnitZ();
      s.uv = {azimuth_u(p.x(), p.y()), p.z() + 0.5};
      return s;  // the outside, or (through an open end) the inside: the renderer sees n.v < 0
    }
    return std::nullopt;
  }
  double radius() const override { return std::sqrt(0.5); }
};

class Sphere final : public Geometry {
 public:
  std::optional<SurfacePoint> intersect(const Ray& r, double t_min, double t_max) const override {
    double t0, t1;
    if (!quadratic_roots(r.origin, r.dir, {1, 1, 1}, t0, t1)) return std::nullopt;
    const double t = t0 > t_min ? t0 : t1;
    if (!(t > t_min && t < t_max)) return std::nullopt;
    SurfacePoint s;
    s.t = t;
    s.normal = (r.origin + t * r.dir).normalized();
    s.position = kRadius * s.normal;
    const Eigen::Vector3d& n = s.normal;
    const double rho = std::hypot(n.x(), n.y());
    // At the poles the azimuth is undefined: any tangent in the plane, +x's.
    const double c = rho > 0 ? n.x() / rho : 1, sn = rho > 0 ? n.y() / rho : 0;
    s.tangent = {-sn, c, 0};
    s.bitangent = n.cross(s.tangent);
    s.uv = {azimuth_u(n.x(), n.y()), (std::asin(std::clamp(n.z(), -1.0, 1.0)) + kPi / 2) / kPi};
    return s;
  }
  double radius() const override { return kRadius; }
};

}  // namespace

std::unique_ptr<Geometry> make_plane() { return std::make_unique<Plane>(); }
std::unique_ptr<Geometry> make_cylinder() { return std::make_unique<Cylinder>(); }
std::unique_ptr<Geometry> make_sphere() { return std::make_unique<Sphere>(); }

}  // namespace btfkit::render
