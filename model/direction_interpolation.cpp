#include "model/direction_interpolation.hpp"

#include <algorithm>
#include <cmath>
#include <map>

#include <Eigen/LU>

#include "core/direction.hpp"
#include "core/error.hpp"

namespace btfkit::model {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

double orient(const Vector2d& a, const Vector2d& b, const Vector2d& c) {
  return (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
}

bool in_circumcircle(const Vector2d& a, const Vector2d& b, const Vector2d& c, const Vector2d& p) {
  // a, b, c counter-clockwise.
  const double ax = a.x() - p.x(), ay = a.y() - p.y(), bx = b.x() - p.x(), by = b.y() - p.y(),
               cx = c.x() - p.x(), cy = c.y() - p.y();
  const double a2 = ax * ax + ay * ay, b2 = bx * bx + by * by, c2 = cx * cx + cy * cy;
  const double det = a2 * (bx * cy - cx * by) - b2 * (ax * cy - cx * ay) + c2 * (ax * by - bx * ay);
  // Relative to the size of its terms: four cocircular LEDs (a ring of equal theta) give a
  // determinant of rounding size, which must read as "on the circle" (not inside) at any scale.
  const double scale = a2 * (std::abs(bx * cy) + std::abs(cx * by)) + b2 * (std::abs(ax * cy) + std::abs(cx * ay)) +
                       c2 * (std::abs(ax * by) + std::abs(bx * ay));
  return det > 1e-12 * scale;
}

// Bowyer-Watson Delaunay triangulation; O(n^2), fine for the few hundred directions of a rig.
std::vector<std::array<int, 3>> delaunay(const std::vector<Vector2d>& pts) {
  const int n = int(pts.size());
  std::vector<Vector2d> p = pts;
  const double big = 100;  // the projection lies within radius pi/2
  p.push_back({-big, -big});
  p.push_back({big, -big});
  p.push_back({0, big});
  std::vector<std::array<int, 3>> tris = {{n, n + 1, n + 2}};
  for (int i = 0; i < n; ++i) {
    std::vector<std::array<int, 3>> keep;
    std::map<std::pair<int, int>, int> edges;  // edges of the cavity, counted
    for (const auto& t : tris) {
      if (in_circumcircle(p[size_t(t[0])], p[size_t(t[1])], p[size_t(t[2])], p[size_t(i)])) {
        for (int e = 0; e < 3; ++e) {
          int a = t[size_t(e)], b = t[size_t((e + 1) % 3)];
          ++edges[{std::min(a, b), std::max(a, b)}];
        }
      } else {
        keep.push_back(t);
      }
    }
    for (const auto& t : tris) {
      if (!in_circumcircle(p[size_t(t[0])], p[size_t(t[1])], p[size_t(t[2])], p[size_t(i)])) continue;
      for (int e = 0; e < 3; ++e) {
        const int a = t[size_t(e)], b = t[size_t((e + 1) % 3)];
        if (edges[{std::min(a, b), std::max(a, b)}] == 1) keep.push_back({a, b, i});  // keeps orientation
      }
    }
    tris.swap(keep);
  }
  std::vector<std::array<int, 3>> out;
  for (const auto& t : tris)
    if (t[0] < n && t[1] < n && t[2] < n && std::abs(orient(pts[size_t(t[0])], pts[size_t(t[1])], pts[size_t(t[2])])) > 1e-12)
      out.push_back(t);
  return out;
}

// Convex hull of the projected points (Andrew's monotone chain), counter-clockwise, without
// collinear points: the boundary when no triangle is left.
std::vector<int> hull_2d(const std::vector<Vector2d>& p) {
  std::vector<int> order(p.size());
  for (size_t i = 0; i < p.size(); ++i) order[i] = int(i);
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    return p[size_t(a)].x() < p[size_t(b)].x() || (p[size_t(a)].x() == p[size_t(b)].x() && p[size_t(a)].y() < p[size_t(b)].y());
  });
  std::vector<int> h;
  auto turn_left = [&](int i) {
    return orient(p[size_t(h[h.size() - 2])], p[size_t(h[h.size() - 1])], p[size_t(i)]) > 0;
  };
  for (int i : order) {  // lower hull
    while (h.size() >= 2 && !turn_left(i)) h.pop_back();
    h.push_back(i);
  }
  const size_t lower = h.size() + 1;
  for (auto it = order.rbegin() + 1; it != order.rend(); ++it) {  // upper hull
    while (h.size() >= lower && !turn_left(*it)) h.pop_back();
    h.push_back(*it);
  }
  h.pop_back();  // the first point again
  return h;
}

}  // namespace

Vector2d project_hemisphere(const Vector3d& d) {
  const Spherical s = spherical_from_direction(d);
  return s.theta * Vector2d(std::cos(s.phi), std::sin(s.phi));
}

DirectionInterpolator::DirectionInterpolator(std::vector<Vector3d> directions) : directions_(std::move(directions)) {
  if (directions_.empty()) throw Error("direction interpolation: no sampled directions");
  for (auto& d : directions_) d = checked_direction(d, "sampled direction", true);
  for (const auto& d : directions_) projected_.push_back(project_hemisphere(d));
  // Triangles whose three directions are (nearly) coplanar with the origin span no cone: three
  // LEDs on the horizon, which the projection sees as a proper triangle. Their matrices are
  // singular (NaN weights), so they are left out.
  std::vector<std::array<int, 3>> flat = directions_.size() >= 3 ? delaunay(projected_) : std::vector<std::array<int, 3>>{};
  for (const auto& t : flat) {
    Eigen::Matrix3d M;
    M << directions_[size_t(t[0])], directions_[size_t(t[1])], directions_[size_t(t[2])];
    if (!(std::abs(M.determinant()) > 1e-9)) continue;
    triangles_.push_back(t);
    lu_.emplace_back(M);
  }
  // Boundary: edges that belong to exactly one triangle.
  std::map<std::pair<int, int>, int> count;
  for (const auto& t : triangles_)
    for (int e = 0; e < 3; ++e) {
      const int a = t[size_t(e)], b = t[size_t((e + 1) % 3)];
      ++count[{std::min(a, b), std::max(a, b)}];
    }
  for (const auto& [e, c] : count)
    if (c == 1) boundary_.push_back({e.first, e.second});
  if (triangles_.empty() && directions_.size() >= 2) {
    const std::vector<int> hull = hull_2d(projected_);
    if (hull.size() >= 3) {  // e.g. LEDs only on the horizon: the hull's edges
      for (size_t i = 0; i < hull.size(); ++i) boundary_.push_back({hull[i], hull[(i + 1) % hull.size()]});
    } else {  // collinear or two: segments between neighbours
      for (int i = 0; i + 1 < int(directions_.size()); ++i) boundary_.push_back({i, i + 1});
    }
  }
}

DirectionInterpolator::Weights DirectionInterpolator::weights(const Vector3d& direction) const {
  const Vector3d v = checked_direction(direction, "direction", false);
  Weights w;
  if (directions_.size() == 1) {
    w.clamped = angle_between(v, directions_[0]) > 1e-9;
    return w;
  }
  // The triangle whose three directions span a cone containing v: its homogeneous coordinates
  // are all non-negative. (The flat triangles of the projection tile the same region with
  // slightly different edges, so the 3-D test decides.)
  for (size_t k = 0; k < triangles_.size(); ++k) {
    const auto& t = triangles_[k];
    Vector3d h = lu_[k].solve(v);
    if (h.minCoeff() < -1e-12 || h.sum() <= 0) continue;
    h = h.cwiseMax(0.0) / h.cwiseMax(0.0).sum();
    w.index = t;
    w.weight = {h(0), h(1), h(2)};
    return w;
  }
  const Vector2d q = project_hemisphere(Vector3d(v.x(), v.y(), std::max(v.z(), 0.0)));
  // Outside: the nearest point on the boundary, blended along that edge.
  double best = INFINITY;
  for (const auto& e : boundary_) {
    const Vector2d &a = projected_[size_t(e[0])], &b = projected_[size_t(e[1])];
    const double s = std::clamp((q - a).dot(b - a) / std::max(1e-18, (b - a).squaredNorm()), 0.0, 1.0);
    const double dist = (a + s * (b - a) - q).norm();
    if (dist < best) {
      best = dist;
      w.index = {e[0], e[1], e[1]};
      w.weight = {1 - s, s, 0};
    }
  }
  w.clamped = true;
  return w;
}

}  // namespace btfkit::model
