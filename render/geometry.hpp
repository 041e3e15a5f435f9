#pragma once
// What the renderer traces rays against: a surface point with its texture coordinates and its
// tangent frame. The analytic shapes (all centred on the origin, z up, fitting in the unit cube):
//   plane     z = 0, |x|, |y| <= 1/2;            u = x + 1/2, v = y + 1/2;
//             tangent +x, bitangent +y, normal +z (the sample frame itself)
//   cylinder  x^2 + y^2 = 1/4, |z| <= 1/2, open; u = phi / 2 pi (phi from +x towards +y),
//             v = z + 1/2; tangent (-sin phi, cos phi, 0), bitangent +z, normal radial
//   sphere    radius 1/2; u = phi / 2 pi, v = (latitude + pi/2) / pi; tangent (-sin phi,
//             cos phi, 0), bitangent towards the north pole along the meridian, normal radial
// On these shapes tangent x bitangent = normal everywhere (meshes: render/mesh_frame.hpp, where a
// mirrored UV layout makes it left-handed): the frame maps to the sample frame's x, y, z, so a
// direction d seen from a surface point is (t.d, b.d, n.d) in the model's frame.
#include <memory>
#include <optional>
#include <string>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace btfkit::render {

struct Ray {
  Eigen::Vector3d origin, dir;  // dir unit
};

struct SurfacePoint {
  double t = 0;  // along the ray
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();
  Eigen::Vector3d tangent = Eigen::Vector3d::UnitX(), bitangent = Eigen::Vector3d::UnitY(),
                  normal = Eigen::Vector3d::UnitZ();
};

class Geometry {
 public:
  virtual ~Geometry() = default;
  // The nearest surface point along the ray with t in (t_min, t_max), if any. Thread-safe.
  virtual std::optional<SurfacePoint> intersect(const Ray& ray, double t_min, double t_max) const = 0;
  // Whether anything lies along the ray in (t_min, t_max): the shadow test.
  virtual bool occluded(const Ray& ray, double t_min, double t_max) const {
    return intersect(ray, t_min, t_max).has_value();
  }
  // A sphere around everything, to place the camera: centre and radius.
  virtual Eigen::Vector3d centre() const { return Eigen::Vector3d::Zero(); }
  virtual double radius() const = 0;
  // Whether the shape can shadow itself beyond what n.l <= 0 says (meshes).
  virtual bool casts_shadows() const { return false; }
};

std::unique_ptr<Geometry> make_plane();
std::unique_ptr<Geometry> make_cylinder();
std::unique_ptr<Geometry> make_sphere();
// "plane", "cylinder", "sphere", or a Wavefront OBJ file (render/obj_mesh.hpp) with UVs and
// normals, traced through a BVH, with shadows. Throws Error / FileError (naming the line).
std::unique_ptr<Geometry> make_geometry(const std::string& name_or_obj);
struct Mesh;
std::unique_ptr<Geometry> make_mesh(Mesh mesh);  // throws Error for a mesh the BVH refuses

}  // namespace btfkit::render
