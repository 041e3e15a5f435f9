// Tangent frames on mesh triangles (render/mesh_frame.hpp).
#include "render/mesh_frame.hpp"

#include <cmath>
#include <string>

#include <Eigen/Geometry>

#include "core/error.hpp"

namespace btfkit::render {
namespace {

// The triangle's corners, every index checked against the mesh.
const std::array<Mesh::Corner, 3>& checked_triangle(const Mesh& mesh, int triangle) {
  if (triangle < 0 || static_cast<std::size_t>(triangle) >= mesh.triangles.size())
    throw Error("mesh triangle " + std::to_string(triangle) + " out of range (" +
                std::to_string(mesh.triangles.size()) + " triangles)");
  const auto& tri = mesh.triangles[static_cast<std::size_t>(triangle)];
  for (const Mesh::Corner& c : tri) {
    if (c.position < 0 || static_cast<std::size_t>(c.position) >= mesh.positions.size() || c.uv < 0 ||
        static_cast<std::size_t>(c.uv) >= mesh.uvs.size() || c.normal < 0 ||
        static_cast<std::size_t>(c.normal) >= mesh.normals.size())
      throw Error("mesh triangle " + std::to_string(triangle) + " has a corner index out of range");
  }
  return tri;
}

const Eigen::Vector3d& position(const Mesh& m, const Mesh::Corner& c) { return m.positions[std::size_t(c.position)]; }
const Eigen::Vector2d& uv(const Mesh& m, const Mesh::Corner& c) { return m.uvs[std::size_t(c.uv)]; }
const Eigen::Vector3d& normal(const Mesh& m, const Mesh::Corner& c) { return m.normals[std::size_t(c.normal)]; }

// Any unit vector orthogonal to the unit vector n.
Eigen::Vector3d orthogonal(const Eigen::Vector3d& n) {
  const Eigen::Vector3d a = std::abs(n.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  return (a - n * n.dot(a)).normalized();
}

}  // namespace

TriangleTangents triangle_tangents(const Mesh& mesh, int triangle) {
  const auto& tri = checked_triangle(mesh, triangle);
  const Eigen::Vector3d e1 = position(mesh, tri[1]) - position(mesh, tri[0]);
  const Eigen::Vector3d e2 = position(mesh, tri[2]) - position(mesh, tri[0]);
  const Eigen::Vector2d d1 = uv(mesh, tri[1]) - uv(mesh, tri[0]);
  const Eigen::Vector2d d2 = uv(mesh, tri[2]) - uv(mesh, tri[0]);
  const double det = d1.x() * d2.y() - d2.x() * d1.y();
  const Eigen::Vector3d cross = e1.cross(e2);
  const double area = cross.norm();
  if (!(det != 0) || !std::isfinite(1 / det) || !(area > 0))
    throw Error("mesh triangle " + std::to_string(triangle) + " is degenerate in position or texture space");
  TriangleTangents t;
  t.dpdu = (d2.y() * e1 - d1.y() * e2) / det;
  t.dpdv = (d1.x() * e2 - d2.x() * e1) / det;
  const Eigen::Vector3d normal_sum = normal(mesh, tri[0]) + normal(mesh, tri[1]) + normal(mesh, tri[2]);
  t.geometric_normal = cross / area;
  if (t.geometric_normal.dot(normal_sum) < 0) t.geometric_normal = -t.geometric_normal;
  // dP/du x dP/dv = (e1 x e2) / det.
  double side = cross.dot(normal_sum);
  if (side == 0) side = 1;  // normals in the triangle's plane: orientation from the winding alone
  t.mirrored = (det < 0) != (side < 0);
  return t;
}

TangentFrame shading_frame(const Mesh& mesh, int triangle, const TriangleTangents& tangents, double b1, double b2) {
  const auto& tri = checked_triangle(mesh, triangle);
  const double b0 = 1 - b1 - b2;
  Eigen::Vector3d n = b0 * normal(mesh, tri[0]) + b1 * normal(mesh, tri[1]) + b2 * normal(mesh, tri[2]);
  const double length = n.norm();
  n = length > 1e-12 ? Eigen::Vector3d(n / length) : tangents.geometric_normal;
  const double s = tangents.mirrored ? -1 : 1;

  TangentFrame f;
  f.normal = n;
  const Eigen::Vector3d t = tangents.dpdu - n * n.dot(tangents.dpdu);
  if (t.norm() > 1e-9 * tangents.dpdu.norm()) {
    f.tangent = t.normalized();
  } else {
    // The normal lies along dP/du (a shading normal far from the surface's): the tangent from
    // dP/dv instead, so that the bitangent still points along +v.
    const Eigen::Vector3d b = tangents.dpdv - n * n.dot(tangents.dpdv);
    f.tangent = b.norm() > 1e-9 * tangents.dpdv.norm() ? Eigen::Vector3d(s * b.normalized().cross(n)) : orthogonal(n);
  }
  f.bitangent = s * n.cross(f.tangent);
  return f;
}

TangentFrame shading_frame(const Mesh& mesh, int triangle, double b1, double b2) {
  return shading_frame(mesh, triangle, triangle_tangents(mesh, triangle), b1, b2);
}

Eigen::Vector3d interpolate_position(const Mesh& mesh, int triangle, double b1, double b2) {
  const auto& tri = checked_triangle(mesh, triangle);
  return (1 - b1 - b2) * position(mesh, tri[0]) + b1 * position(mesh, tri[1]) + b2 * position(mesh, tri[2]);
}

Eigen::Vector2d interpolate_uv(const Mesh& mesh, int triangle, double b1, double b2) {
  const auto& tri = checked_triangle(mesh, triangle);
  return (1 - b1 - b2) * uv(mesh, tri[0]) + b1 * uv(mesh, tri[1]) + b2 * uv(mesh, tri[2]);
}

}  // namespace btfkit::render
