// The renderer's shapes by name, and meshes: an OBJ file's triangles through a BVH, shaded with
// the interpolated normals and the UVs' tangent frame (render/mesh_frame.hpp).
#include <cmath>

#include "core/error.hpp"
#include "render/geometry.hpp"
#include "render/mesh_bvh.hpp"
#include "render/mesh_frame.hpp"

namespace btfkit::render {
namespace {

class MeshGeometry final : public Geometry {
 public:
  explicit MeshGeometry(Mesh mesh) : mesh_(std::move(mesh)), bvh_(mesh_) {
    tangents_.reserve(mesh_.triangles.size());
    for (size_t t = 0; t < mesh_.triangles.size(); ++t) tangents_.push_back(triangle_tangents(mesh_, int(t)));
    centre_ = (bvh_.lower() + bvh_.upper()) / 2;
    radius_ = 0;
    for (const auto& p : mesh_.positions) radius_ = std::max(radius_, (p - centre_).norm());
  }

  std::optional<SurfacePoint> intersect(const Ray& r, double t_min, double t_max) const override {
    const auto hit = bvh_.intersect(r.origin, r.dir, t_min, t_max);
    if (!hit) return std::nullopt;
    SurfacePoint s;
    s.t = hit->t;
    s.position = r.origin + hit->t * r.dir;
    s.uv = interpolate_uv(mesh_, hit->triangle, hit->b1, hit->b2);
    const TangentFrame f = shading_frame(mesh_, hit->triangle, tangents_[size_t(hit->triangle)], hit->b1, hit->b2);
    s.tangent = f.tangent, s.bitangent = f.bitangent, s.normal = f.normal;
    return s;
  }
  bool occluded(const Ray& r, double t_min, double t_max) const override {
    return bvh_.occluded(r.origin, r.dir, t_min, t_max);
  }
  Eigen::Vector3d centre() const override { return centre_; }
  double radius() const override { return radius_; }
  bool casts_shadows() const override { return true; }

 private:
  Mesh mesh_;
  MeshBvh bvh_;
  std::vector<TriangleTangents> tangents_;
  Eigen::Vector3d centre_;
  double radius_;
};

}  // namespace

std::unique_ptr<Geometry> make_mesh(Mesh mesh) { return std::make_unique<MeshGeometry>(std::move(mesh)); }

std::unique_ptr<Geometry> make_geometry(const std::string& name) {
  if (name == "plane") return make_plane();
  if (name == "cylinder") return make_cylinder();
  if (name == "sphere") return make_sphere();
  std::string ext = std::filesystem::path(name).extension().string();
  for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  if (ext != ".obj") throw Error("render: --geometry must be plane, cylinder, sphere or a .obj file, not '" + name + "'");
  return make_mesh(load_obj(name));
}

}  // namespace btfkit::render
