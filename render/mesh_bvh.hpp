#pragma once
// A bounding volume hierarchy over a mesh's triangles (render/obj_mesh.hpp), for the renderer's
// camera and shadow rays.
//
// Built top-down with the surface area heuristic over binned triangle centroids (BvhOptions::bins
// bins per axis); from depth 48 down it splits at the median instead, so the tree is at most about
// 72 deep for kMaxObjElements triangles and traversal runs on a fixed stack, without recursion. The
// BVH keeps its own copy of the triangles (in leaf order): the mesh need not outlive it.
//
// Rays: o + t d with t in (tmin, tmax); d need not be unit (t is in units of d). Triangles are
// intersected with Moller-Trumbore in double, their barycentric bounds widened by 1e-9 and every
// box padded to match, so a ray through an edge shared by two triangles hits one of them (or both:
// the nearer, ties to the lower triangle index). Hits are two-sided. Queries are const and keep no
// state: any number of threads may share one BVH.
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "render/obj_mesh.hpp"

namespace btfkit::render {

struct MeshHit {
  double t;      // along the ray, in units of dir
  int triangle;  // index into Mesh::triangles
  double b1, b2;  // barycentrics of the triangle's vertices 1 and 2 (clamped into the triangle)
};

struct BvhOptions {
  int leaf_triangles = 4;  // nodes with at most this many triangles are leaves
  int bins = 16;           // SAH bins per axis
  void validate() const;   // throws Error: leaf_triangles outside 1..64, bins outside 2..256
};

class MeshBvh {
 public:
  // Throws btfkit::Error when the mesh has no triangles, more than kMaxObjElements, or a corner
  // index out of range of its positions.
  explicit MeshBvh(const Mesh& mesh, const BvhOptions& options = {});

  // The nearest hit with tmin < t < tmax, if any. Non-finite origins or directions, and d = 0,
  // hit nothing.
  std::optional<MeshHit> intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double tmin,
                                   double tmax) const;
  // Whether any triangle lies along the ray with tmin < t < tmax (shadow rays): stops at the first.
  bool occluded(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double tmin, double tmax) const;

  int node_count() const { return static_cast<int>(nodes_.size()); }
  int depth() const { return depth_; }  // the root alone: 1
  const Eigen::Vector3d& lower() const { return nodes_.front().lower; }  // the root's box (padded)
  const Eigen::Vector3d& upper() const { return nodes_.front().upper; }

 private:
  struct Node {
    Eigen::Vector3d lower, upper;
    int first = 0;  // leaf: the first of its triangles; inner node: its children, first and first + 1
    int count = 0;  // leaf: how many triangles (>= 1); inner node: 0
  };
  struct Triangle {
    Eigen::Vector3d p0, e1, e2;  // p1 = p0 + e1, p2 = p0 + e2
    double area2 = 0;            // |e1 x e2|
    int index = 0;               // in Mesh::triangles
  };
  template <bool any_hit>
  std::optional<MeshHit> traverse(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double tmin,
                                  double tmax) const;

  std::vector<Node> nodes_;
  std::vector<Triangle> triangles_;
  int depth_ = 0;
};

}  // namespace btfkit::render
