// The mesh BVH (render/mesh_bvh.hpp): a binned-SAH build over an explicit work list, and a
// stack-based traversal, nearer child first.
#include "render/mesh_bvh.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>

#include <Eigen/Geometry>

#include "core/error.hpp"

namespace btfkit::render {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// Barycentric bounds are widened by this, so that rays through a shared edge hit a triangle.
constexpr double kEdge = 1e-9;
// A ray whose cosine with the triangle's plane is below this runs along it: no hit.
constexpr double kParallel = 1e-12;
// Below this depth nodes split at the median instead of by SAH, which bounds the depth.
constexpr int kSahDepth = 48;
// The traversal stack; the build checks the tree fits it.
constexpr int kStackSize = 128;
// Nodes of up to this many triangles become leaves when SAH finds no split cheaper.
constexpr int kMaxSahLeaf = 16;

double half_area(const Eigen::Vector3d& lower, const Eigen::Vector3d& upper) {
  const Eigen::Vector3d d = (upper - lower).cwiseMax(0.0);
  return d.x() * d.y() + d.y() * d.z() + d.z() * d.x();
}

struct Box {
  Eigen::Vector3d lower = Eigen::Vector3d::Constant(kInf), upper = Eigen::Vector3d::Constant(-kInf);
  void grow(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
    lower = lower.cwiseMin(lo);
    upper = upper.cwiseMax(hi);
  }
  void grow(const Box& b) { grow(b.lower, b.upper); }
  double area() const { return half_area(lower, upper); }
};

struct Prim {
  Box box;
  Eigen::Vector3d centroid;
};

struct Work {
  int node, begin, end, depth;
};

struct Ray {
  Eigen::Vector3d origin, dir, inv;  // inv: 1 / dir, zero components as 1e-300
  double dir_norm;
};

// The bin of a centroid coordinate: the same function when choosing a split and partitioning.
int bin_of(double c, double lo, double scale, int bins) {
  const int b = static_cast<int>((c - lo) * scale);
  return std::clamp(b, 0, bins - 1);
}

}  // namespace

void BvhOptions::validate() const {
  if (leaf_triangles < 1 || leaf_triangles > 64)
    throw Error("BVH leaf_triangles is " + std::to_string(leaf_triangles) + ": it takes 1 to 64");
  if (bins < 2 || bins > 256) throw Error("BVH bins is " + std::to_string(bins) + ": it takes 2 to 256");
}

MeshBvh::MeshBvh(const Mesh& mesh, const BvhOptions& options) {
  options.validate();
  const std::size_t n = mesh.triangles.size();
  if (n == 0) throw Error("a BVH needs a mesh with triangles");
  if (n > kMaxObjElements)
    throw Error("a BVH over " + std::to_string(n) + " triangles: at most " + std::to_string(kMaxObjElements));

  std::vector<Prim> prims(n);
  std::vector<Triangle> source(n);
  for (std::size_t i = 0; i < n; ++i) {
    Eigen::Vector3d p[3];
    for (int k = 0; k < 3; ++k) {
      const int index = mesh.triangles[i][std::size_t(k)].position;
      if (index < 0 || static_cast<std::size_t>(index) >= mesh.positions.size())
        throw Error("mesh triangle " + std::to_string(i) + " has a position index out of range");
      p[k] = mesh.positions[std::size_t(index)];
      if (!p[k].allFinite()) throw Error("mesh triangle " + std::to_string(i) + " has a position that is not finite");
    }
    Triangle& t = source[i];
    t.p0 = p[0], t.e1 = p[1] - p[0], t.e2 = p[2] - p[0];
    t.area2 = t.e1.cross(t.e2).norm();
    t.index = static_cast<int>(i);
    // Padded for the widened barycentrics and the box test's rounding.
    const Eigen::Vector3d lo = p[0].cwiseMin(p[1]).cwiseMin(p[2]), hi = p[0].cwiseMax(p[1]).cwiseMax(p[2]);
    const double pad = 1e-8 * (hi - lo).maxCoeff() + 1e-13 * std::max(lo.cwiseAbs().maxCoeff(), hi.cwiseAbs().maxCoeff());
    prims[i].box.lower = lo.array() - pad;
    prims[i].box.upper = hi.array() + pad;
    prims[i].centroid = 0.5 * (lo + hi);
  }

  std::vector<int> order(n);
  for (std::size_t i = 0; i < n; ++i) order[i] = static_cast<int>(i);
  nodes_.reserve(2 * n - 1);
  nodes_.emplace_back();
  std::vector<Work> work{{0, 0, static_cast<int>(n), 1}};
  const int bins = options.bins;
  std::vector<Box> bin_box(static_cast<std::size_t>(bins)), right_box(static_cast<std::size_t>(bins));
  std::vector<int> bin_count(static_cast<std::size_t>(bins));

  while (!work.empty()) {
    const Work w = work.back();
    work.pop_back();
    depth_ = std::max(depth_, w.depth);
    Box box, centroids;
    for (int i = w.begin; i < w.end; ++i) {
      const Prim& p = prims[std::size_t(order[std::size_t(i)])];
      box.grow(p.box);
      centroids.grow(p.centroid, p.centroid);
    }
    nodes_[std::size_t(w.node)].lower = box.lower;
    nodes_[std::size_t(w.node)].upper = box.upper;
    const int count = w.end - w.begin;
    const Eigen::Vector3d extent = centroids.upper - centroids.lower;
    int axis = 0;
    extent.maxCoeff(&axis);
    auto make_leaf = [&] {
      nodes_[std::size_t(w.node)].first = w.begin;
      nodes_[std::size_t(w.node)].count = count;
    };
    if (count <= options.leaf_triangles || !(extent.maxCoeff() > 0)) {
      make_leaf();  // few triangles, or all centroids at one point: no split separates them
      continue;
    }

    int mid = -1;
    if (w.depth < kSahDepth) {
      // Binned SAH: the cheapest boundary between bins over the three axes.
      double best_cost = kInf;
      int best_axis = -1, best_bin = -1;
      for (int a = 0; a < 3; ++a) {
        if (!(extent[a] > 0)) continue;
        const double lo = centroids.lower[a], scale = bins / extent[a] * (1 - 1e-12);
        std::fill(bin_box.begin(), bin_box.end(), Box{});
        std::fill(bin_count.begin(), bin_count.end(), 0);
        for (int i = w.begin; i < w.end; ++i) {
          const Prim& p = prims[std::size_t(order[std::size_t(i)])];
          const auto b = std::size_t(bin_of(p.centroid[a], lo, scale, bins));
          bin_box[b].grow(p.box);
          ++bin_count[b];
        }
        Box right;
        for (int b = bins - 1; b > 0; --b) {
          right.grow(bin_box[std::size_t(b)]);
          right_box[std::size_t(b)] = right;
        }
        Box left;
        int left_count = 0;
        for (int b = 0; b + 1 < bins; ++b) {
          left.grow(bin_box[std::size_t(b)]);
          left_count += bin_count[std::size_t(b)];
          const int right_count = count - left_count;
          if (left_count == 0 || right_count == 0) continue;
          const double cost = left_count * left.area() + right_count * right_box[std::size_t(b + 1)].area();
          if (cost < best_cost) best_cost = cost, best_axis = a, best_bin = b;
        }
      }
      const double parent = box.area();
      // Traversal costs about one triangle test: split when that and the children's cost beat
      // testing every triangle here.
      const bool split_pays = parent > 0 ? 1 + best_cost / parent < count : true;
      if (best_axis >= 0 && !split_pays && count <= kMaxSahLeaf) {
        make_leaf();
        continue;
      }
      if (best_axis >= 0) {
        const double lo = centroids.lower[best_axis], scale = bins / extent[best_axis] * (1 - 1e-12);
        const auto split = std::partition(order.begin() + w.begin, order.begin() + w.end, [&](int i) {
          return bin_of(prims[std::size_t(i)].centroid[best_axis], lo, scale, bins) <= best_bin;
        });
        mid = static_cast<int>(split - order.begin());
        if (mid == w.begin || mid == w.end) mid = -1;  // cannot happen (both sides were counted)
      }
    }
    if (mid < 0) {
      // The median along the widest centroid extent.
      mid = w.begin + count / 2;
      std::nth_element(order.begin() + w.begin, order.begin() + mid, order.begin() + w.end, [&](int i, int j) {
        return prims[std::size_t(i)].centroid[axis] < prims[std::size_t(j)].centroid[axis];
      });
    }
    const int left = static_cast<int>(nodes_.size());
    nodes_.emplace_back();
    nodes_.emplace_back();
    nodes_[std::size_t(w.node)].first = left;
    nodes_[std::size_t(w.node)].count = 0;
    work.push_back({left + 1, mid, w.end, w.depth + 1});
    work.push_back({left, w.begin, mid, w.depth + 1});
  }
  if (depth_ >= kStackSize) throw Error("BVH of depth " + std::to_string(depth_) + ": deeper than its traversal stack");

  triangles_.reserve(n);
  for (const int i : order) triangles_.push_back(source[std::size_t(i)]);
}

namespace {

// Where the ray enters the box within (t0, t1), or +inf where it misses. The slab distances are
// widened by a few ulps for rounding.
double enter_box(const Eigen::Vector3d& lower, const Eigen::Vector3d& upper, const Eigen::Vector3d& origin,
                 const Eigen::Vector3d& inv, double t0, double t1) {
  constexpr double kUlps = 4 * std::numeric_limits<double>::epsilon();
  for (int a = 0; a < 3; ++a) {
    double near = (lower[a] - origin[a]) * inv[a];
    double far = (upper[a] - origin[a]) * inv[a];
    if (near > far) std::swap(near, far);
    near *= near > 0 ? 1 - kUlps : 1 + kUlps;
    far *= far > 0 ? 1 + kUlps : 1 - kUlps;
    if (near > t0) t0 = near;
    if (far < t1) t1 = far;
    if (t0 > t1) return kInf;
  }
  return t0;
}

}  // namespace

template <bool any_hit>
std::optional<MeshHit> MeshBvh::traverse(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double tmin,
                                         double tmax) const {
  if (!origin.allFinite() || !dir.allFinite() || dir.isZero(0) || !(tmin < tmax)) return std::nullopt;
  Ray r;
  r.origin = origin;
  r.dir = dir;
  r.dir_norm = dir.norm();
  for (int a = 0; a < 3; ++a) {
    // A zero (or denormal) component as a tiny one: the slab distances stay finite or infinite,
    // never 0 x inf.
    const double d = std::abs(dir[a]) < 1e-300 ? std::copysign(1e-300, dir[a]) : dir[a];
    r.inv[a] = 1 / d;
  }

  double best_t = tmax;
  MeshHit best{kInf, std::numeric_limits<int>::max(), 0, 0};
  struct Entry {
    int node;
    double t;
  };
  std::array<Entry, kStackSize> stack;
  int sp = 0;
  if (enter_box(nodes_[0].lower, nodes_[0].upper, r.origin, r.inv, tmin, tmax) == kInf) return std::nullopt;

  int node = 0;
  for (;;) {
    const Node& n = nodes_[std::size_t(node)];
    int next = -1;
    if (n.count > 0) {
      for (int i = n.first; i < n.first + n.count; ++i) {
        const Triangle& tr = triangles_[std::size_t(i)];
        // Moller-Trumbore.
        const Eigen::Vector3d p = r.dir.cross(tr.e2);
        const double det = tr.e1.dot(p);
        if (!(std::abs(det) > kParallel * r.dir_norm * tr.area2)) continue;
        const double inv_det = 1 / det;
        const Eigen::Vector3d s = r.origin - tr.p0;
        const double u = s.dot(p) * inv_det;
        if (u < -kEdge || u > 1 + kEdge) continue;
        const Eigen::Vector3d q = s.cross(tr.e1);
        const double v = r.dir.dot(q) * inv_det;
        if (v < -kEdge || u + v > 1 + kEdge) continue;
        const double t = tr.e2.dot(q) * inv_det;
        if (!(t > tmin && t < tmax)) continue;
        if (t < best.t || (t == best.t && tr.index < best.triangle)) {
          best = {t, tr.index, u, v};
          best_t = t;
          if constexpr (any_hit) return best;
        }
      }
    } else {
      const Node& a = nodes_[std::size_t(n.first)];
      const Node& b = nodes_[std::size_t(n.first + 1)];
      const double ta = enter_box(a.lower, a.upper, r.origin, r.inv, tmin, best_t);
      const double tb = enter_box(b.lower, b.upper, r.origin, r.inv, tmin, best_t);
      if (ta != kInf && tb != kInf) {
        const bool a_first = ta <= tb;
        stack[std::size_t(sp++)] = a_first ? Entry{n.first + 1, tb} : Entry{n.first, ta};
        next = a_first ? n.first : n.first + 1;
      } else if (ta != kInf) {
        next = n.first;
      } else if (tb != kInf) {
        next = n.first + 1;
      }
    }
    while (next < 0 && sp > 0) {
      const Entry e = stack[std::size_t(--sp)];
      if (e.t <= best_t) next = e.node;
    }
    if (next < 0) break;
    node = next;
  }
  if (best.t == kInf) return std::nullopt;
  // Clamped into the triangle (the widened bounds let them stray by 1e-9).
  best.b1 = std::clamp(best.b1, 0.0, 1.0);
  best.b2 = std::clamp(best.b2, 0.0, 1.0);
  if (const double sum = best.b1 + best.b2; sum > 1) best.b1 /= sum, best.b2 /= sum;
  return best;
}

std::optional<MeshHit> MeshBvh::intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double tmin,
                                          double tmax) const {
  return traverse<false>(origin, dir, tmin, tmax);
}

bool MeshBvh::occluded(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double tmin, double tmax) const {
  return traverse<true>(origin, dir, tmin, tmax).has_value();
}

}  // namespace btfkit::render
