#pragma once
// What the simulated camera looks at: the fiducial board (a thin printed sheet in the plane z = 0
// with a window over the sample) lying on a procedural material, or a calibration target (a sheet
// without a window: a chessboard or a grid of tags). Geometry queries only; shading is in
// sim/render.hpp.
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "core/board.hpp"
#include "sim/material.hpp"
#include "sim/mirror_spheres.hpp"
#include "sim/tag_family.hpp"

namespace btfkit::sim {

struct BoardAppearance {
  float paper = 0.85f;           // diffuse reflectance of the white print
  float ink = 0.04f;             // of the black print
  float table = 0.12f;           // beyond the board's edge
  double board_margin_mm = 10;   // paper beyond the outermost tags (or squares: at least one
                                 // square of a chessboard, the quiet zone its detectors need)
};

// Visibility of a light from the material surface, on a grid (1 lit, 0 shadowed), bilinear.
struct ShadowMap {
  double x0 = 0, y0 = 0, spacing = 1;
  int nx = 0, ny = 0;
  std::vector<float> visibility;
  float at(double x, double y) const;
};

class Scene {
 public:
  // A fiducial board with the material seen through its sample window.
  Scene(Board board, MaterialField material, BoardAppearance appearance = {});
  // A sheet without a window (calibration targets): printed paper over the sample rectangle too,
  // no material anywhere. A chessboard Board is only rendered this way.
  explicit Scene(Board board, BoardAppearance appearance = {});

  const Board& board() const { return board_; }
  bool has_window() const { return material_.has_value(); }
  const MaterialField& material() const;  // throws btfkit::Error for a scene without a window
  bool in_window(double x, double y) const { return material_ && board_.sample.contains(x, y); }
  // The printed sheet's extent in the board frame (mm): the pattern and its paper margin.
  RectMm sheet() const { return {board_lo_.x(), board_lo_.y(), board_hi_.x(), board_hi_.y()}; }

  // Diffuse reflectance of the sheet at (x, y, 0): tag ink, paper, or the table. A chessboard's
  // (columns + 1) x (rows + 1) squares have their edges on the multiples of square_mm, so its
  // inner corners are exactly at Chessboard::corner_mm; the square in the corner at (-square,
  // -square) is black (docs/sim.md: which corner OpenCV reports first).
  float board_reflectance(double x, double y) const;

  // A ray from `origin` (above the plane) along `dir` (dir.z < 0): the point it meets, on the
  // sheet or, through the window, on the material. Empty if it never reaches the plane.
  struct Hit {
    Eigen::Vector3d point;
    bool on_material = false;
  };
  std::optional<Hit> trace(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir) const;

  // Mirror spheres above the sheet (none by default). They occlude what lies behind them; their
  // shadows and reflections of the scene are not simulated (docs/sim.md).
  void set_mirror_spheres(MirrorSpheres spheres) { spheres_ = std::move(spheres); }
  const MirrorSpheres& mirror_spheres() const { return spheres_; }

  // Shadowing of the material by itself and by the sheet around the window, for a point light.
  ShadowMap shadow_map(const Eigen::Vector3d& light_pos, double spacing_mm, int threads) const;

 private:
  struct PlacedTag {
    TagBitmap bitmap;
    Eigen::Vector2d centre;
    Eigen::Matrix2d mm_to_tag;  // inverse of the affine tag -> mm map
    Eigen::Vector2d lo, hi;     // bounding box of the whole bitmap
  };
  void place_tags();
  Board board_;
  std::optional<MaterialField> material_;
  BoardAppearance appearance_;
  std::vector<PlacedTag> tags_;
  MirrorSpheres spheres_;
  Eigen::Vector2d board_lo_, board_hi_;
};

}  // namespace btfkit::sim
