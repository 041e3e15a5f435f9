#pragma once
// Coefficients for a new view or light direction, by barycentric blending over a triangulation
// of the sampled directions (the seed talk's "homogeneous barycentric blend"):
//   v_new ~ w_i v_i + w_j v_j + w_k v_k,  w >= 0,  w_i + w_j + w_k = 1
// The sampled directions are triangulated (Delaunay) in the azimuthal equidistant projection of
// the hemisphere (point = theta (cos phi, sin phi)), which keeps triangles well shaped down to
// the horizon. Weights are the homogeneous coordinates of v_new in its triangle's 3-D basis, so a
// sampled direction gets weight 1 on itself exactly.
//
// Outside the sampled cone (beyond the outermost ring) nothing is extrapolated: the direction
// is clamped to the nearest point of the triangulation's boundary and blended from that edge's
// two directions. `Weights::clamped` says so.
#include <array>
#include <vector>

#include <Eigen/Core>
#include <Eigen/LU>

namespace btfkit::model {

class DirectionInterpolator {
 public:
  // Unit directions with z >= 0 (throws btfkit::Error otherwise, or if there are none).
  explicit DirectionInterpolator(std::vector<Eigen::Vector3d> directions);

  struct Weights {
    std::array<int, 3> index{0, 0, 0};
    std::array<double, 3> weight{1, 0, 0};
    bool clamped = false;  // outside the sampled directions: clamped to the boundary
  };
  Weights weights(const Eigen::Vector3d& direction) const;

  const std::vector<std::array<int, 3>>& triangles() const { return triangles_; }
  const std::vector<Eigen::Vector3d>& directions() const { return directions_; }

 private:
  std::vector<Eigen::Vector3d> directions_;
  std::vector<Eigen::Vector2d> projected_;
  std::vector<std::array<int, 3>> triangles_;
  // Per triangle, the LU factors of its directions as columns, made once: a renderer asks for
  // weights at every pixel.
  std::vector<Eigen::PartialPivLU<Eigen::Matrix3d>> lu_;
  std::vector<std::array<int, 2>> boundary_;  // hull edges
};

// The azimuthal equidistant projection used above.
Eigen::Vector2d project_hemisphere(const Eigen::Vector3d& direction);

}  // namespace btfkit::model
