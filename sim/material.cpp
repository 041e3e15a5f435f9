#include "sim/material.hpp"

#include <algorithm>
#include <cmath>

#include "core/error.hpp"
#include "core/parallel.hpp"
#include "sim/random.hpp"

namespace btfkit::sim {
namespace {

using Eigen::Vector3f;
constexpr double kTwoPi = 6.283185307179586;

double smooth_clamp01(double v) { return std::clamp(v, 0.0, 1.0); }

// ---- pebbles: rounded stones of varied colour, lightly polished, on coarse sand -----------------
struct Pebble {
  double cx, cy, r, aspect, angle, height;
  Vector3f colour;
};

Pebble pebble_in_cell(long ci, long cj, double pitch, std::uint64_t seed) {
  const std::uint64_t k = hash_combine(seed, hash_combine(std::uint64_t(ci), std::uint64_t(cj)));
  Pebble p;
  p.cx = (ci + 0.2 + 0.6 * uniform01(k + 1)) * pitch;
  p.cy = (cj + 0.2 + 0.6 * uniform01(k + 2)) * pitch;
  p.r = pitch * (0.36 + 0.16 * uniform01(k + 3));
  p.aspect = 0.65 + 0.35 * uniform01(k + 4);
  p.angle = kTwoPi * uniform01(k + 5);
  p.height = std::min(1.8, p.r * (0.55 + 0.25 * uniform01(k + 6)));
  static const Vector3f palette[] = {{0.55f, 0.52f, 0.48f}, {0.42f, 0.30f, 0.22f},
                                     {0.70f, 0.62f, 0.50f}, {0.30f, 0.30f, 0.32f},
                                     {0.60f, 0.38f, 0.28f}, {0.78f, 0.76f, 0.72f}};
  p.colour = palette[mix64(k + 7) % 6];
  return p;
}

void make_pebbles(MaterialField& m, std::uint64_t seed) {
  const double pitch = 4.5;
  parallel_for(size_t(m.ny()), 0, [&](size_t jj) {
    const int j = int(jj);
    for (int i = 0; i < m.nx(); ++i) {
      const double x = m.x0() + i * m.spacing(), y = m.y0() + j * m.spacing();
      double h = 0.15 * fbm(x / 0.35, y / 0.35, 3, seed + 11);  // sand
      const double grain = fbm(x / 0.12, y / 0.12, 2, seed + 12);
      SurfacePoint s{Vector3f(0.55f, 0.47f, 0.36f) * float(0.75 + 0.5 * grain),
                     Vector3f::Constant(0.01f), 5.0f};
      const long ci = long(std::floor(x / pitch)), cj = long(std::floor(y / pitch));
      for (long dj = -1; dj <= 1; ++dj)
        for (long di = -1; di <= 1; ++di) {
          const Pebble p = pebble_in_cell(ci + di, cj + dj, pitch, seed);
          const double dx = x - p.cx, dy = y - p.cy;
          const double u = (dx * std::cos(p.angle) + dy * std::sin(p.angle)) / p.r;
          const double v = (-dx * std::sin(p.angle) + dy * std::cos(p.angle)) / (p.r * p.aspect);
          const double q = 1 - (u * u + v * v);
          if (q <= 0) continue;
          const double hp = p.height * std::pow(q, 0.55) + 0.02 * fbm(x / 0.5, y / 0.5, 2, seed + 13);
          if (hp <= h) continue;
          h = hp;
          const float tint = float(0.8 + 0.4 * fbm(x / 0.9, y / 0.9, 3, seed + 14));
          s = {p.colour * tint, Vector3f::Constant(0.06f), 45.0f};
        }
      m.height_at(i, j) = float(h);
      m.surface_at(i, j) = s;
    }
  });
}

// ---- coins: embossed metal discs (copper, brass, silver) lying on dark velvet -------------------
struct Coin {
  double cx, cy, r;
  Vector3f ks, albedo;
};

std::vector<Coin> place_coins(const MaterialField& m, std::uint64_t seed) {
  std::vector<Coin> coins;
  const double w = (m.nx() - 1) * m.spacing(), h = (m.ny() - 1) * m.spacing();
  const Vector3f metals[][2] = {{{0.95f, 0.64f, 0.54f}, {0.10f, 0.05f, 0.03f}},   // copper
                                {{0.90f, 0.76f, 0.40f}, {0.10f, 0.08f, 0.03f}},   // brass
                                {{0.90f, 0.90f, 0.92f}, {0.08f, 0.08f, 0.08f}}};  // silver
  for (int attempt = 0; attempt < 400 && coins.size() < 14; ++attempt) {
    const std::uint64_t k = hash_combine(seed, std::uint64_t(attempt));
    Coin c;
    c.r = 5.0 + 3.0 * uniform01(k + 1);
    c.cx = m.x0() + c.r + (w - 2 * c.r) * uniform01(k + 2);
    c.cy = m.y0() + c.r + (h - 2 * c.r) * uniform01(k + 3);
    bool overlaps = false;
    for (const auto& o : coins)
      overlaps |= std::hypot(c.cx - o.cx, c.cy - o.cy) < c.r + o.r + 0.8;
    if (overlaps) continue;
    const auto& metal = metals[mix64(k + 4) % 3];
    c.ks = metal[0] * 0.75f;
    c.albedo = metal[1];
    coins.push_back(c);
  }
  return coins;
}

void make_coins(MaterialField& m, std::uint64_t seed) {
  const std::vector<Coin> coins = place_coins(m, seed);
  parallel_for(size_t(m.ny()), 0, [&](size_t jj) {
    const int j = int(jj);
    for (int i = 0; i < m.nx(); ++i) {
      const double x = m.x0() + i * m.spacing(), y = m.y0() + j * m.spacing();
      const double pile = fbm(x / 0.15, y / 0.15, 2, seed + 21);
      double h = 0.08 * pile;  // velvet
      SurfacePoint s{Vector3f(0.07f, 0.08f, 0.22f) * float(0.8 + 0.4 * pile),
                     Vector3f::Constant(0.02f), 6.0f};
      for (const auto& c : coins) {
        const double dx = x - c.cx, dy = y - c.cy, rho = std::hypot(dx, dy) / c.r;
        if (rho >= 1) continue;
        const double phi = std::atan2(dy, dx);
        double relief = 0;
        if (rho > 0.86) relief = 0.25;                                  // raised rim
        else if (std::abs(rho - 0.62) < 0.035) relief = 0.12;           // inner ring
        else if (rho < 0.45) relief = 0.15 * smooth_clamp01((0.5 + 0.5 * std::cos(5 * phi)) * 1.6 - rho * 2.2);  // star
        relief += 0.03 * fbm(x / 0.3, y / 0.3, 2, seed + 22);          // wear
        h = 1.1 + relief;
        const float wear = float(fbm(x / 1.5, y / 1.5, 3, seed + 23));
        s = {c.albedo, c.ks * (0.8f + 0.2f * wear), 90.0f + 160.0f * wear};
      }
      m.height_at(i, j) = float(h);
      m.surface_at(i, j) = s;
    }
  });
}

// ---- cloth: plain weave of red warp and cream weft, with slubs ---------------------------------
void make_cloth(MaterialField& m, std::uint64_t seed) {
  const double pitch = 1.0, width = 0.86, thread = 0.32;
  auto profile = [&](double across) {  // across in [-0.5, 0.5] of a pitch
    const double a = 1 - std::pow(2 * across / width, 2);
    return a > 0 ? std::sqrt(a) : -1.0;
  };
  parallel_for(size_t(m.ny()), 0, [&](size_t jj) {
    const int j = int(jj);
    for (int i = 0; i < m.nx(); ++i) {
      const double x = m.x0() + i * m.spacing(), y = m.y0() + j * m.spacing();
      // Slight waviness of the yarn paths, so the weave is not a perfect lattice.
      const double u = x / pitch + 0.08 * (fbm(y / 6, x / 30, 2, seed + 31) - 0.5);
      const double v = y / pitch + 0.08 * (fbm(x / 6, y / 30, 2, seed + 32) - 0.5);
      const long ci = long(std::floor(u)), cj = long(std::floor(v));
      const double fu = u - ci - 0.5, fv = v - cj - 0.5;
      const bool warp_over = ((ci + cj) & 1) == 0;
      // Warp runs along x (varies across with v), weft along y.
      const double warp_lift = 0.5 + 0.5 * (warp_over ? 1 : -1) * std::cos(kTwoPi * fu / 2);
      const double weft_lift = 1 - warp_lift;
      const double pw = profile(fv), pf = profile(fu);
      const double h_warp = pw >= 0 ? thread * (0.35 + 0.65 * warp_lift) * pw : -1;
      const double h_weft = pf >= 0 ? thread * (0.35 + 0.65 * weft_lift) * pf : -1;
      double h = 0;
      SurfacePoint s{Vector3f(0.05f, 0.03f, 0.03f), Vector3f::Constant(0.0f), 4.0f};  // gaps
      if (h_warp >= h_weft && h_warp > 0) {
        const float slub = float(0.75 + 0.5 * fbm(x / 3.0, double(cj) * 13.1, 2, seed + 33));
        h = h_warp;
        s = {Vector3f(0.62f, 0.09f, 0.10f) * slub, Vector3f::Constant(0.05f), 14.0f};
      } else if (h_weft > 0) {
        const float slub = float(0.75 + 0.5 * fbm(double(ci) * 11.7, y / 3.0, 2, seed + 34));
        h = h_weft;
        s = {Vector3f(0.78f, 0.72f, 0.56f) * slub, Vector3f::Constant(0.05f), 14.0f};
      }
      m.height_at(i, j) = float(h + 0.01 * fbm(x / 0.05, y / 0.05, 1, seed + 35));  // fibres
      m.surface_at(i, j) = s;
    }
  });
}

// ---- white: a flat Lambertian reference of known albedo (a Spectralon-like tile) --------------
void make_white(MaterialField& m, double albedo) {
  const SurfacePoint s{Vector3f::Constant(float(albedo)), Vector3f::Zero(), 1.0f};
  for (int j = 0; j < m.ny(); ++j)
    for (int i = 0; i < m.nx(); ++i) m.height_at(i, j) = 0, m.surface_at(i, j) = s;
}

std::string names_list() {
  std::string list;
  for (const auto& n : material_names()) list += (list.empty() ? "" : ", ") + n;
  return list;
}

}  // namespace

MaterialField::MaterialField(std::string name, double x0, double y0, double spacing, int nx, int ny)
    : name_(std::move(name)), x0_(x0), y0_(y0), spacing_(spacing), nx_(nx), ny_(ny),
      height_(size_t(nx) * size_t(ny), 0.0f), normal_(size_t(nx) * size_t(ny), Vector3f::UnitZ()),
      surface_(size_t(nx) * size_t(ny)) {}

MaterialField::Cell MaterialField::locate(double x, double y) const {
  double gx = std::clamp((x - x0_) / spacing_, 0.0, double(nx_ - 1) - 1e-6);
  double gy = std::clamp((y - y0_) / spacing_, 0.0, double(ny_ - 1) - 1e-6);
  int i = int(gx), j = int(gy);
  return {i, j, float(gx - i), float(gy - j)};
}

float MaterialField::height(double x, double y) const {
  const Cell c = locate(x, y);
  const size_t k = idx(c.i, c.j);
  const float a = height_[k], b = height_[k + 1], d = height_[k + nx_], e = height_[k + nx_ + 1];
  return (a + (b - a) * c.tx) * (1 - c.ty) + (d + (e - d) * c.tx) * c.ty;
}

Eigen::Vector3f MaterialField::normal(double x, double y) const {
  const Cell c = locate(x, y);
  const size_t k = idx(c.i, c.j);
  Vector3f n = (normal_[k] * (1 - c.tx) + normal_[k + 1] * c.tx) * (1 - c.ty) +
               (normal_[k + nx_] * (1 - c.tx) + normal_[k + nx_ + 1] * c.tx) * c.ty;
  return n.normalized();
}

SurfacePoint MaterialField::surface(double x, double y) const {
  const Cell c = locate(x, y);
  const size_t k = idx(c.i, c.j);
  const float w00 = (1 - c.tx) * (1 - c.ty), w10 = c.tx * (1 - c.ty), w01 = (1 - c.tx) * c.ty,
              w11 = c.tx * c.ty;
  const SurfacePoint &a = surface_[k], &b = surface_[k + 1], &d = surface_[k + nx_],
                     &e = surface_[k + nx_ + 1];
  return {a.albedo * w00 + b.albedo * w10 + d.albedo * w01 + e.albedo * w11,
          a.ks * w00 + b.ks * w10 + d.ks * w01 + e.ks * w11,
          a.shininess * w00 + b.shininess * w10 + d.shininess * w01 + e.shininess * w11};
}

void MaterialField::finish(double top_gap_mm) {
  const float top = *std::max_element(height_.begin(), height_.end());
  for (float& h : height_) h -= top + float(top_gap_mm);
  min_height_ = *std::min_element(height_.begin(), height_.end());
  for (int j = 0; j < ny_; ++j)
    for (int i = 0; i < nx_; ++i) {
      const int il = std::max(i - 1, 0), ir = std::min(i + 1, nx_ - 1);
      const int jd = std::max(j - 1, 0), ju = std::min(j + 1, ny_ - 1);
      const float dhdx = (height_[idx(ir, j)] - height_[idx(il, j)]) / float((ir - il) * spacing_);
      const float dhdy = (height_[idx(i, ju)] - height_[idx(i, jd)]) / float((ju - jd) * spacing_);
      normal_[idx(i, j)] = Vector3f(-dhdx, -dhdy, 1).normalized();
    }
}

std::vector<std::string> material_names() { return {"pebbles", "coins", "cloth", "white"}; }

MaterialField make_material(const MaterialOptions& o, const RectMm& window) {
  if (!(o.spacing_mm > 0 && o.margin_mm >= 0)) throw Error("material: spacing must be positive");
  if (!(o.white_albedo > 0 && o.white_albedo <= 1)) throw Error("material: white_albedo must be in (0, 1]");
  const double x0 = window.x0 - o.margin_mm, y0 = window.y0 - o.margin_mm;
  const int nx = int(std::ceil((window.width() + 2 * o.margin_mm) / o.spacing_mm)) + 1;
  const int ny = int(std::ceil((window.height() + 2 * o.margin_mm) / o.spacing_mm)) + 1;
  MaterialField m(o.name, x0, y0, o.spacing_mm, nx, ny);
  if (o.name == "pebbles") make_pebbles(m, o.seed);
  else if (o.name == "coins") make_coins(m, o.seed);
  else if (o.name == "cloth") make_cloth(m, o.seed);
  else if (o.name == "white") make_white(m, o.white_albedo);
  else throw Error("unknown material '" + o.name + "' (built in: " + names_list() + ")");
  m.finish(o.top_gap_mm);
  return m;
}

}  // namespace btfkit::sim
