#pragma once
// A CPU ray caster for TensorTextures: per pixel, the surface point under the pixel, its texture
// coordinates and tangent frame (render/geometry.hpp), the view and light directions turned into
// that frame, and the model evaluated there (model::TexelSynthesizer: the same direction
// interpolation as `btfkit synth`) with a bilinear texel lookup over the tiled texture.
//
// Radiometry: a BTF sample already holds the foreshortening of its light (it is a photo of the
// lit surface), so a pixel is the model's value times the light's irradiance scale E: 1 for a
// directional light; (power / r^2) for a point light at distance r, power defaulting to the
// squared distance from the light to the shape's centre (E = 1 there). No cos term is added.
// Surfaces facing away from the camera or the light are black, and so is what a mesh shadows.
#include <Eigen/Core>

#include "core/image.hpp"
#include "model/texel_synthesis.hpp"
#include "render/geometry.hpp"

namespace btfkit::render {

struct CameraSpec {
  Eigen::Vector3d eye{0, -1.8, 1.8}, target = Eigen::Vector3d::Zero(), up = Eigen::Vector3d::UnitZ();
  double fov_deg = 35;        // vertical field of view (perspective)
  bool orthographic = false;  // parallel rays along target - eye
  double ortho_height = 1;    // orthographic: the height of the view in scene units
  void validate() const;      // throws Error: eye = target, up along the view, fov outside (0, 170)
};

// The ray through pixel (x, y) of a width x height image; integer coordinates are pixel centres,
// x to the right, y down.
Ray camera_ray(const CameraSpec& camera, int width, int height, double x, double y);

// A camera looking at the shape's centre from direction (theta, phi) (degrees, z up), at the
// distance where its bounding sphere fills `fill` of the vertical field of view.
CameraSpec camera_looking_at(const Geometry& geometry, double theta_deg, double phi_deg, double fov_deg = 35,
                             double fill = 0.9);

struct LightSpec {
  bool point = false;                              // false: directional
  Eigen::Vector3d direction = Eigen::Vector3d(1, -1, 1.5).normalized();  // towards the light
  Eigen::Vector3d position = Eigen::Vector3d(1, -1, 1.5);                 // point light
  double power = 0;  // point light: E = power / r^2; 0: E = 1 at the shape's centre
  void validate() const;
};

struct RenderOptions {
  int width = 512, height = 512;
  Eigen::Vector2d tile{1, 1};  // texture repeats over u and v (wrapping)
  bool shadows = true;         // shadow rays for shapes that can shadow themselves (meshes)
  int threads = 0;             // 0: every core
  void validate() const;       // throws Error: sizes outside 1..16384, tile <= 0 or not finite
};

// What one pixel sees, before the model: its surface point and both directions in the point's
// tangent frame, and the light's irradiance scale (0 when facing away or shadowed).
struct PixelShading {
  bool hit = false;
  SurfacePoint point;
  Eigen::Vector3d view_local = Eigen::Vector3d::UnitZ(), light_local = Eigen::Vector3d::UnitZ();
  double irradiance = 0;
};
PixelShading shade_pixel(const Geometry& geometry, const CameraSpec& camera, const LightSpec& light,
                         const RenderOptions& options, int x, int y);

// The continuous texel coordinates of texture coordinates (u, v) under the tiling: column
// u' W - 1/2 and row (1 - v') H - 1/2 with u', v' the fractional parts of u tile_u, v tile_v (row 0
// is the texture's +v edge, docs/formats.md "Texture frame").
Eigen::Vector2d texel_coordinates(const Eigen::Vector2d& uv, const Eigen::Vector2d& tile, int width, int height);

struct RenderStats {
  long hits = 0, lit = 0, clamped = 0;  // pixels on the shape, lit, outside the sampled directions
};

// One frame: width x height x the model's channels, linear, black background.
Image render_frame(const Geometry& geometry, const model::TexelSynthesizer& model, const CameraSpec& camera,
                   const LightSpec& light, const RenderOptions& options, RenderStats* stats = nullptr);

}  // namespace btfkit::render
