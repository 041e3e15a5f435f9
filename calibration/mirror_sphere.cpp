#include "calibration/mirror_sphere.hpp"

#include <cmath>

#include <Eigen/Dense>
#include <Eigen/Geometry>

#include "core/error.hpp"

namespace btfkit::calibration {
using Eigen::Vector2d;
using Eigen::Vector3d;

std::optional<Vector3d> first_hit(const Ray& ray, const Sphere& s) {
  const Vector3d oc = ray.origin - s.centre;
  const double b = oc.dot(ray.dir), c = oc.squaredNorm() - s.radius * s.radius;
  const double disc = b * b - c;
  if (disc < 0) return std::nullopt;
  const double root = std::sqrt(disc);
  double t = -b - root;
  if (t <= 0) t = -b + root;
  if (t <= 0) return std::nullopt;
  return ray.origin + t * ray.dir;
}

Vector3d reflect(const Vector3d& d, const Vector3d& n) { return d - 2 * d.dot(n) * n; }

std::optional<Vector3d> specular_point(const Sphere& s, const Vector3d& eye, const Vector3d& light) {
  const Vector3d e = eye - s.centre, l = light - s.centre;
  if (e.norm() <= s.radius || l.norm() <= s.radius) return std::nullopt;
  const Vector3d u = e.normalized();
  Vector3d v = l - l.dot(u) * u;  // in the plane, perpendicular to u, towards the light
  const double full = std::atan2(v.norm(), l.dot(u));  // angle from u to the light's direction
  if (v.norm() < 1e-12 * l.norm()) {
    if (l.dot(u) > 0) return s.centre + s.radius * u;  // light behind the eye, on the same side
    return std::nullopt;
  }
  v.normalize();
  // At angle a from u the normal n(a); f(a) = angle(n, eye - P) - angle(n, light - P) changes sign
  // between a = 0 (the normal points at the eye) and a = full (at the light).
  auto f = [&](double a) {
    const Vector3d n = std::cos(a) * u + std::sin(a) * v, p = s.centre + s.radius * n;
    const Vector3d to_e = (eye - p).normalized(), to_l = (light - p).normalized();
    return std::atan2(n.cross(to_e).norm(), n.dot(to_e)) - std::atan2(n.cross(to_l).norm(), n.dot(to_l));
  };
  double lo = 0, hi = full;
  for (int it = 0; it < 200 && hi - lo > 1e-12; ++it) {
    const double mid = 0.5 * (lo + hi);
    (f(mid) < 0 ? lo : hi) = mid;
  }
  const double a = 0.5 * (lo + hi);
  return s.centre + s.radius * (std::cos(a) * u + std::sin(a) * v);
}

std::optional<Ray> highlight_ray(const CameraModel& camera, const CameraPose& pose, const Sphere& s, const Vector2d& pixel) {
  const Vector3d d_cam = camera.unproject(pixel);
  const Ray view{pose.centre(), (pose.R.transpose() * d_cam).normalized()};
  const auto p = first_hit(view, s);
  if (!p) return std::nullopt;
  const Vector3d n = (*p - s.centre).normalized();
  return Ray{*p, reflect(view.dir, n).normalized()};
}

RayIntersection closest_point(const std::vector<Ray>& rays) {
  if (rays.size() < 2) throw Error("light calibration: an LED's position needs rays from two spheres at least");
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Vector3d b = Vector3d::Zero();
  for (const Ray& r : rays) {
    const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - r.dir * r.dir.transpose();
    A += P;
    b += P * r.origin;
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(A);  // A is symmetric: eigenvalues ascending
  if (!(eigen.eigenvalues()(0) > 1e-9 * eigen.eigenvalues()(2)))
    throw Error("light calibration: the highlight rays are parallel: no position (an LED far away: use its direction)");
  RayIntersection out;
  out.point = A.ldlt().solve(b);
  double sq = 0;
  for (const Ray& r : rays) {
    const Vector3d w = out.point - r.origin;
    sq += (w - w.dot(r.dir) * r.dir).squaredNorm();
  }
  out.rms_distance_mm = std::sqrt(sq / double(rays.size()));
  return out;
}

namespace {

// Predicted minus measured highlight pixels (2 per observation); false if some prediction fails.
bool residuals(const std::vector<HighlightObservation>& obs, const Vector3d& led, Eigen::VectorXd& r) {
  r.resize(Eigen::Index(2 * obs.size()));
  for (size_t k = 0; k < obs.size(); ++k) {
    const auto p = specular_point(obs[k].sphere, obs[k].pose.centre(), led);
    if (!p) return false;
    const Vector3d pc = obs[k].pose.R * *p + obs[k].pose.t;
    if (!(pc.z() > 0)) return false;
    const Vector2d px = obs[k].camera->project(pc);
    r.segment<2>(Eigen::Index(2 * k)) = px - obs[k].pixel;
  }
  return true;
}

}  // namespace

LedFit refine_led_position(const std::vector<HighlightObservation>& obs, const Vector3d& start, int max_iterations) {
  if (obs.size() < 2) throw Error("light calibration: an LED's position needs highlights on two spheres at least");
  LedFit fit;
  fit.position = start;
  Eigen::VectorXd r;
  if (!residuals(obs, fit.position, r)) throw Error("light calibration: the starting LED position reflects in no sphere");
  // Central differences; false at the edge of a sphere's reflections.
  auto jacobian = [&](const Vector3d& at, Eigen::MatrixXd& J) {
    J.resize(r.size(), 3);
    const double h = 1e-3 * std::max(1.0, at.norm()) * 1e-3;  // 1 um per metre of distance
    for (int j = 0; j < 3; ++j) {
      Vector3d a = at, b = at;
      a[j] += h, b[j] -= h;
      Eigen::VectorXd ra, rb;
      if (!residuals(obs, a, ra) || !residuals(obs, b, rb)) return false;
      J.col(j) = (ra - rb) / (2 * h);
    }
    return true;
  };
  auto finish = [&](double cost) {
    fit.rms_px = std::sqrt(cost / double(obs.size()));
    Eigen::MatrixXd J;
    if (jacobian(fit.position, J)) {
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(J.transpose() * J);  // ascending
      const double smallest = eigen.eigenvalues()(0);
      fit.mm_per_px = smallest > 0 ? 1 / std::sqrt(smallest) : INFINITY;
      fit.weakest = eigen.eigenvectors().col(0);
    } else {
      fit.mm_per_px = INFINITY;
    }
    return fit;
  };
  double cost = r.squaredNorm(), lambda = 1e-3;
  for (int it = 0; it < max_iterations; ++it) {
    fit.iterations = it + 1;
    Eigen::MatrixXd J;
    if (!jacobian(fit.position, J)) return finish(cost);
    const Eigen::Matrix3d JtJ = J.transpose() * J;
    const Vector3d g = J.transpose() * r;
    bool improved = false;
    for (int tries = 0; tries < 10 && !improved; ++tries) {
      Eigen::Matrix3d A = JtJ;
      A.diagonal() *= 1 + lambda;
      const Vector3d step = A.ldlt().solve(-g);
      Eigen::VectorXd rn;
      if (step.allFinite() && residuals(obs, fit.position + step, rn) && rn.squaredNorm() < cost) {
        fit.position += step;
        const double previous = cost;
        r = rn, cost = rn.squaredNorm(), lambda = std::max(lambda / 10, 1e-9), improved = true;
        if (step.norm() < 1e-7 || previous - cost < 1e-14 * previous) fit.converged = true;
      } else {
        lambda *= 10;
      }
    }
    if (!improved || fit.converged) {
      fit.converged = true;  // no step lowers the cost: a minimum (to the differences' precision)
      break;
    }
  }
  return finish(cost);
}

}  // namespace btfkit::calibration
