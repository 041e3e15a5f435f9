#pragma once
// Procedural BTF materials: a height field with spatially varying albedo and a glossy lobe,
// sampled on a regular grid over the sample window plus a margin (the surface continues under
// the board's edge, so grazing rays and shadows near the window edge behave as in a real rig).
//
// Heights are in mm and never above -top_gap_mm: the board is a thin sheet at z = 0 lying on the
// material, and the sample is seen through its window. Reflectance model: Lambert albedo plus a
// normalised Blinn-Phong lobe, f = albedo/pi + ks (n+8)/(8 pi) (n.h)^n.
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/board.hpp"

namespace btfkit::sim {

struct SurfacePoint {
  Eigen::Vector3f albedo;  // Lambert reflectance, linear RGB
  Eigen::Vector3f ks;      // specular reflectance, linear RGB
  float shininess = 1;     // Blinn-Phong exponent
};

class MaterialField {
 public:
  MaterialField(std::string name, double x0, double y0, double spacing, int nx, int ny);

  const std::string& name() const { return name_; }
  double spacing() const { return spacing_; }
  double min_height() const { return min_height_; }
  double x0() const { return x0_; }
  double y0() const { return y0_; }
  int nx() const { return nx_; }
  int ny() const { return ny_; }

  // Bilinear lookups at (x, y) in mm; outside the grid the edge value is used.
  float height(double x, double y) const;
  Eigen::Vector3f normal(double x, double y) const;
  SurfacePoint surface(double x, double y) const;

  // Grid access for the generators.
  float& height_at(int i, int j) { return height_[idx(i, j)]; }
  SurfacePoint& surface_at(int i, int j) { return surface_[idx(i, j)]; }
  // Shifts heights so the highest is -top_gap_mm and computes normals; generators call it last.
  void finish(double top_gap_mm);

 private:
  size_t idx(int i, int j) const { return size_t(j) * size_t(nx_) + size_t(i); }
  struct Cell {
    int i, j;
    float tx, ty;
  };
  Cell locate(double x, double y) const;

  std::string name_;
  double x0_, y0_, spacing_;
  int nx_, ny_;
  double min_height_ = 0;
  std::vector<float> height_;
  std::vector<Eigen::Vector3f> normal_;
  std::vector<SurfacePoint> surface_;
};

struct MaterialOptions {
  std::string name = "pebbles";  // one of material_names()
  double spacing_mm = 0.05;      // grid spacing: finer than a texel and a pixel's footprint
  double margin_mm = 8;          // grid extends this far beyond the window (grazing rays)
  double top_gap_mm = 0.02;      // highest point sits this far below the board plane
  std::uint64_t seed = 1;        // layout of pebbles, coins, yarn irregularities
  double white_albedo = 0.99;    // of `white`, the same in R, G and B (a reflectance standard)
};

// "pebbles", "coins", "cloth", and "white": a flat Lambertian reference (no relief, no lobe).
std::vector<std::string> material_names();
// Builds the named material over `window`; throws btfkit::Error for an unknown name.
MaterialField make_material(const MaterialOptions& options, const RectMm& window);

}  // namespace btfkit::sim
