#include "sim/scene.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/LU>

#include "core/error.hpp"
#include "core/parallel.hpp"

namespace btfkit::sim {

float ShadowMap::at(double x, double y) const {
  const double gx = std::clamp((x - x0) / spacing, 0.0, double(nx - 1) - 1e-6);
  const double gy = std::clamp((y - y0) / spacing, 0.0, double(ny - 1) - 1e-6);
  const int i = int(gx), j = int(gy);
  const float tx = float(gx - i), ty = float(gy - j);
  const size_t k = size_t(j) * nx + i;
  return (visibility[k] * (1 - tx) + visibility[k + 1] * tx) * (1 - ty) +
         (visibility[k + nx] * (1 - tx) + visibility[k + nx + 1] * tx) * ty;
}

Scene::Scene(Board board, MaterialField material, BoardAppearance appearance)
    : board_(std::move(board)), material_(std::move(material)), appearance_(appearance) {
  if (board_.is_chessboard()) throw Error("scene: a chessboard has no sample window to show a material through");
  place_tags();
}

Scene::Scene(Board board, BoardAppearance appearance) : board_(std::move(board)), appearance_(appearance) {
  board_.validate();
  if (!board_.is_chessboard()) {
    place_tags();
    return;
  }
  const Chessboard& c = *board_.chessboard;
  // The squares span [-s, columns s] x [-s, rows s]; the paper margin is at least one square.
  const double margin = std::max(appearance_.board_margin_mm, c.square_mm);
  board_lo_ = Eigen::Vector2d(-c.square_mm, -c.square_mm).array() - margin;
  board_hi_ = Eigen::Vector2d(c.columns * c.square_mm, c.rows * c.square_mm).array() + margin;
}

const MaterialField& Scene::material() const {
  if (!material_) throw Error("scene: a target without a window has no material");
  return *material_;
}

void Scene::place_tags() {
  board_lo_ = {board_.sample.x0, board_.sample.y0};
  board_hi_ = {board_.sample.x1, board_.sample.y1};
  for (const auto& t : board_.tags) {
    PlacedTag p;
    p.bitmap = render_tag(board_.family, t.id);
    // Tag coordinates: p[0] = (-1, 1), p[1] = (1, 1), p[3] = (-1, -1).
    const auto& c = t.corners_mm;
    p.centre = (c[0] + c[1] + c[2] + c[3]) / 4;
    Eigen::Matrix2d tag_to_mm;
    tag_to_mm.col(0) = (c[1] - c[0]) / 2;
    tag_to_mm.col(1) = (c[0] - c[3]) / 2;
    p.mm_to_tag = tag_to_mm.inverse();
    // The bitmap's white border lies outside the detected corners.
    const double scale = double(p.bitmap.total_width) / p.bitmap.width_at_border;
    p.lo = p.hi = p.centre;
    for (double su : {-scale, scale})
      for (double sv : {-scale, scale}) {
        Eigen::Vector2d q = p.centre + tag_to_mm * Eigen::Vector2d(su, sv);
        p.lo = p.lo.cwiseMin(q), p.hi = p.hi.cwiseMax(q);
      }
    board_lo_ = board_lo_.cwiseMin(p.lo), board_hi_ = board_hi_.cwiseMax(p.hi);
    tags_.push_back(std::move(p));
  }
  board_lo_.array() -= appearance_.board_margin_mm;
  board_hi_.array() += appearance_.board_margin_mm;
}

float Scene::board_reflectance(double x, double y) const {
  if (x < board_lo_.x() || y < board_lo_.y() || x > board_hi_.x() || y > board_hi_.y())
    return appearance_.table;
  if (board_.chessboard) {
    const Chessboard& c = *board_.chessboard;
    // Square (a, b), 0 <= a <= columns, 0 <= b <= rows, covers [(a-1) s, a s] x [(b-1) s, b s].
    const double a = std::floor(x / c.square_mm) + 1, b = std::floor(y / c.square_mm) + 1;
    if (a < 0 || b < 0 || a > c.columns || b > c.rows) return appearance_.paper;
    return (int(a) + int(b)) % 2 == 0 ? appearance_.ink : appearance_.paper;
  }
  for (const auto& t : tags_) {
    if (x < t.lo.x() || y < t.lo.y() || x > t.hi.x() || y > t.hi.y()) continue;
    const Eigen::Vector2d uv = t.mm_to_tag * (Eigen::Vector2d(x, y) - t.centre);
    const int T = t.bitmap.total_width, B = t.bitmap.width_at_border;
    const double border = (T - B) / 2.0;
    const int col = int(std::floor((uv.x() + 1) / 2 * B + border));
    const int row = int(std::floor((uv.y() + 1) / 2 * B + border));
    if (col < 0 || row < 0 || col >= T || row >= T) continue;
    return t.bitmap.black(col, row) ? appearance_.ink : appearance_.paper;
  }
  return appearance_.paper;
}

std::optional<Scene::Hit> Scene::trace(const Eigen::Vector3d& origin,
                                       const Eigen::Vector3d& dir) const {
  if (dir.z() >= 0 || origin.z() <= 0) return std::nullopt;
  const double t0 = -origin.z() / dir.z();
  const Eigen::Vector3d p0 = origin + t0 * dir;
  if (!in_window(p0.x(), p0.y())) return Hit{p0, false};
  // March below the window until the ray is under the height field, then bisect. Steps are one
  // grid spacing horizontally: the field is bilinear between grid points.
  const double t_end = t0 + material_->min_height() / dir.z();
  const double horizontal = std::hypot(dir.x(), dir.y());
  const int steps = std::max(1, int(std::ceil((t_end - t0) * horizontal / material_->spacing())));
  const double dt = (t_end - t0) / steps;
  auto below = [&](double t) {
    const Eigen::Vector3d p = origin + t * dir;
    return p.z() <= material_->height(p.x(), p.y());
  };
  double lo = t0, hi = t_end;
  for (int k = 1; k <= steps; ++k) {
    const double t = t0 + k * dt;
    if (below(t)) {
      hi = t;
      break;
    }
    lo = t;
  }
  for (int it = 0; it < 14; ++it) {  // one grid step / 2^14: far below 1e-4 mm
    const double mid = 0.5 * (lo + hi);
    (below(mid) ? hi : lo) = mid;
  }
  return Hit{origin + hi * dir, true};
}

ShadowMap Scene::shadow_map(const Eigen::Vector3d& light_pos, double spacing_mm, int threads) const {
  const MaterialField& m = material();
  ShadowMap s;
  s.x0 = m.x0();
  s.y0 = m.y0();
  s.spacing = spacing_mm;
  s.nx = int((m.nx() - 1) * m.spacing() / spacing_mm) + 1;
  s.ny = int((m.ny() - 1) * m.spacing() / spacing_mm) + 1;
  s.visibility.assign(size_t(s.nx) * s.ny, 0.0f);
  const double step = 0.5 * m.spacing() + 0.5 * spacing_mm;
  constexpr double kBias = 0.004;  // mm: keeps a lit surface from shadowing itself
  parallel_for(size_t(s.ny), threads, [&](size_t j) {
    for (int i = 0; i < s.nx; ++i) {
      const double x = s.x0 + i * spacing_mm, y = s.y0 + double(j) * spacing_mm;
      const Eigen::Vector3d q(x, y, m.height(x, y));
      Eigen::Vector3d w = light_pos - q;
      if (w.z() <= 0) continue;
      w.normalize();
      const double horizontal = std::hypot(w.x(), w.y());
      // Distance along w to reach the board plane z = 0.
      const double s_plane = -q.z() / w.z();
      bool lit = true;
      if (horizontal > 1e-9) {
        const double ds = step / horizontal;
        for (double d = ds; d < s_plane && lit; d += ds) {
          const Eigen::Vector3d p = q + d * w;
          lit = m.height(p.x(), p.y()) <= p.z() + kBias;
        }
      }
      const Eigen::Vector3d exit = q + s_plane * w;
      lit = lit && in_window(exit.x(), exit.y());  // else the sheet around the window blocks it
      s.visibility[j * size_t(s.nx) + i] = lit ? 1.0f : 0.0f;
    }
  });
  return s;
}

}  // namespace btfkit::sim
