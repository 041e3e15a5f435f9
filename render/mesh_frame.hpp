#pragma once
// The tangent frame of a point on a mesh triangle (render/obj_mesh.hpp), from its positions, texture
// coordinates and vertex normals, for turning view and light directions into the model's frame.
//
// Per triangle, the derivatives of position along the texture coordinates (the standard formula):
// with e1 = p1 - p0, e2 = p2 - p0, (du1, dv1) = uv1 - uv0, (du2, dv2) = uv2 - uv0 and
// det = du1 dv2 - du2 dv1,
//   dP/du = (dv2 e1 - dv1 e2) / det,   dP/dv = (du1 e2 - du2 e1) / det.
// At barycentrics (b1, b2) (the weights of vertices 1 and 2, vertex 0 has 1 - b1 - b2):
//   normal    = the vertex normals interpolated and normalised (the triangle's geometric normal,
//               turned to the vertex normals' side, where they cancel);
//   tangent   = dP/du made orthogonal to the normal (Gram-Schmidt) and normalised: along +u, the
//               texture's columns;
//   bitangent = s (normal x tangent), s = +1, or -1 where the UV mapping is mirrored: along +v.
// The mapping is mirrored when dP/du x dP/dv points against the vertex normals (their sum), i.e.
// seen from the side the normals point to, the texture is laid on the surface mirror-inverted.
// So: an unmirrored triangle's frame is right-handed (tangent x bitangent = normal, like the
// analytic shapes of render/geometry.hpp); a mirrored triangle's is left-handed, its bitangent
// still along +v, so (t.d, b.d, n.d) is a direction in the texture's own frame on both halves of a
// mirrored UV layout, and a mirrored texture's anisotropy is mirrored with it.
#include <Eigen/Core>

#include "render/obj_mesh.hpp"

namespace btfkit::render {

struct TangentFrame {
  Eigen::Vector3d tangent, bitangent, normal;  // unit, orthogonal
};

// What is constant over a triangle.
struct TriangleTangents {
  Eigen::Vector3d dpdu, dpdv;        // dP/du, dP/dv (not normalised)
  Eigen::Vector3d geometric_normal;  // unit, e1 x e2 turned to the side of the vertex normals' sum
  bool mirrored = false;             // dP/du x dP/dv points against the vertex normals' sum
};

// Throws btfkit::Error when the triangle index or its corners are out of range, or the triangle is
// degenerate in position or texture space (parse_obj refuses those).
TriangleTangents triangle_tangents(const Mesh& mesh, int triangle);

// The frame at barycentrics (b1, b2) of the triangle.
TangentFrame shading_frame(const Mesh& mesh, int triangle, const TriangleTangents& tangents, double b1, double b2);
TangentFrame shading_frame(const Mesh& mesh, int triangle, double b1, double b2);

// Position and texture coordinates interpolated at barycentrics (b1, b2).
Eigen::Vector3d interpolate_position(const Mesh& mesh, int triangle, double b1, double b2);
Eigen::Vector2d interpolate_uv(const Mesh& mesh, int triangle, double b1, double b2);

}  // namespace btfkit::render
