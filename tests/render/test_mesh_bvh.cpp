// The mesh BVH (render/mesh_bvh.hpp) against brute force over every triangle: random rays on the
// example torus, shadow rays, rays through the shared edge of the example square, ties,
// unbalanced trees, concurrent queries.
#include <array>
#include <atomic>
#include <cmath>
#include <limits>
#include <optional>
#include <random>
#include <thread>
#include <vector>

#include <Eigen/Geometry>
#include <catch2/catch.hpp>

#include "core/error.hpp"
#include "render/mesh_bvh.hpp"
#include "render/mesh_frame.hpp"
#include "render/obj_mesh.hpp"

using namespace btfkit;
using namespace btfkit::render;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

const fs::path kMeshes = fs::path(BTFKIT_SOURCE_DIR) / "examples" / "meshes";
constexpr double kInf = std::numeric_limits<double>::infinity();

// One triangle, Moller-Trumbore with the BVH's widened bounds (1e-9), two-sided.
std::optional<double> hit_triangle(const Mesh& m, std::size_t t, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                                   double tmin, double tmax, double* b1 = nullptr, double* b2 = nullptr) {
  const auto& tri = m.triangles[t];
  const Eigen::Vector3d p0 = m.positions[std::size_t(tri[0].position)];
  const Eigen::Vector3d e1 = m.positions[std::size_t(tri[1].position)] - p0;
  const Eigen::Vector3d e2 = m.positions[std::size_t(tri[2].position)] - p0;
  const Eigen::Vector3d p = d.cross(e2);
  const double det = e1.dot(p);
  if (!(std::abs(det) > 1e-12 * d.norm() * e1.cross(e2).norm())) return std::nullopt;
  const Eigen::Vector3d s = o - p0;
  const double u = s.dot(p) / det;
  const Eigen::Vector3d q = s.cross(e1);
  const double v = d.dot(q) / det;
  if (u < -1e-9 || v < -1e-9 || u + v > 1 + 1e-9) return std::nullopt;
  const double hit = e2.dot(q) / det;
  if (!(hit > tmin && hit < tmax)) return std::nullopt;
  if (b1) *b1 = u;
  if (b2) *b2 = v;
  return hit;
}

std::optional<MeshHit> brute_force(const Mesh& m, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double tmin,
                                   double tmax) {
  std::optional<MeshHit> best;
  for (std::size_t t = 0; t < m.triangles.size(); ++t) {
    double b1 = 0, b2 = 0;
    const auto hit = hit_triangle(m, t, o, d, tmin, tmax, &b1, &b2);
    if (hit && (!best || *hit < best->t)) best = MeshHit{*hit, int(t), b1, b2};
  }
  return best;
}

struct Agreement {
  int rays = 0, hits = 0, ties = 0;
};

// The BVH's answer is brute force's: the same nearest t and triangle (or, at an edge within 1e-9,
// another triangle hit at the same t), and occluded() says the same, up to the nearest hit and
// not before it.
void check_ray(const Mesh& m, const MeshBvh& bvh, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double tmin,
               double tmax, Agreement& a) {
  ++a.rays;
  const auto got = bvh.intersect(o, d, tmin, tmax);
  const auto want = brute_force(m, o, d, tmin, tmax);
  INFO("ray " << o.transpose() << " + t " << d.transpose() << ", t in (" << tmin << ", " << tmax << ")");
  REQUIRE(got.has_value() == want.has_value());
  REQUIRE(bvh.occluded(o, d, tmin, tmax) == want.has_value());
  if (!got) return;
  ++a.hits;
  CHECK(got->t == Approx(want->t).epsilon(1e-12));
  if (got->triangle != want->triangle) {
    ++a.ties;
    const auto other = hit_triangle(m, std::size_t(got->triangle), o, d, tmin, tmax);
    REQUIRE(other.has_value());
    CHECK(*other == Approx(want->t).epsilon(1e-9));
  }
  CHECK(got->b1 >= 0);
  CHECK(got->b2 >= 0);
  CHECK(got->b1 + got->b2 <= 1);
  // The hit point from the barycentrics is the point along the ray.
  const Eigen::Vector3d along = o + got->t * d;
  const Eigen::Vector3d on = interpolate_position(m, got->triangle, got->b1, got->b2);
  CHECK((along - on).norm() < 1e-9 * (1 + got->t * d.norm()) + 1e-14 * (o.norm() + on.norm()));
  CHECK_FALSE(bvh.occluded(o, d, tmin, std::max(tmin, got->t * (1 - 1e-7))));
  CHECK(bvh.occluded(o, d, tmin, got->t * (1 + 1e-9) + 1e-300));
}

Eigen::Vector3d random_unit(std::mt19937_64& rng) {
  std::normal_distribution<double> normal;
  Eigen::Vector3d v;
  do v = {normal(rng), normal(rng), normal(rng)};
  while (v.norm() < 1e-6);
  return v.normalized();
}

Mesh mesh_of(const std::vector<std::array<Eigen::Vector3d, 3>>& triangles) {
  Mesh m;
  m.uvs = {{0, 0}, {1, 0}, {0, 1}};
  m.normals = {Eigen::Vector3d::UnitZ()};
  for (const auto& tri : triangles) {
    std::array<Mesh::Corner, 3> corners;
    for (int k = 0; k < 3; ++k) {
      corners[std::size_t(k)] = {int(m.positions.size()), k, 0};
      m.positions.push_back(tri[std::size_t(k)]);
    }
    m.triangles.push_back(corners);
    m.triangle_line.push_back(0);
  }
  return m;
}

}  // namespace

TEST_CASE("bvh: thousands of random rays on the torus agree with brute force", "[render][bvh]") {
  const Mesh m = load_obj(kMeshes / "torus.obj");
  const MeshBvh bvh(m);
  CHECK(bvh.node_count() <= 2 * int(m.triangles.size()) - 1);
  CHECK(bvh.depth() < 40);
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> uniform(-1, 1);
  Agreement a;
  // Aimed at the torus's box from outside, directions not unit.
  for (int i = 0; i < 4000; ++i) {
    const Eigen::Vector3d o = 1.5 * random_unit(rng);
    const Eigen::Vector3d target(0.5 * uniform(rng), 0.5 * uniform(rng), 0.15 * uniform(rng));
    check_ray(m, bvh, o, (target - o) * (0.5 + 0.5 * (uniform(rng) + 1)), 0, kInf, a);
  }
  // From anywhere near it (some inside the tube), with ranges that cut hits off at both ends.
  const double tmins[] = {0, 1e-3, 0.2}, tmaxs[] = {kInf, 0.3, 1};
  for (int i = 0; i < 2400; ++i) {
    const Eigen::Vector3d o(0.6 * uniform(rng), 0.6 * uniform(rng), 0.25 * uniform(rng));
    check_ray(m, bvh, o, random_unit(rng), tmins[i % 3], tmaxs[(i / 3) % 3], a);
  }
  // Along the axes: direction components exactly zero (the box test's 1/0).
  for (int i = 0; i < 600; ++i) {
    Eigen::Vector3d d = Eigen::Vector3d::Zero();
    d[i % 3] = (i / 3) % 2 ? 1 : -1;
    Eigen::Vector3d o(0.6 * uniform(rng), 0.6 * uniform(rng), 0.2 * uniform(rng));
    o[i % 3] = -2 * d[i % 3];
    check_ray(m, bvh, o, d, 0, kInf, a);
  }
  // Grazing the top of the torus, nearly parallel to z = 0.15.
  for (int i = 0; i < 600; ++i) {
    const Eigen::Vector3d o(-1, 0.5 * uniform(rng), 0.15 - 0.01 * (uniform(rng) + 1));
    check_ray(m, bvh, o, Eigen::Vector3d(1, 0.1 * uniform(rng), 1e-3 * uniform(rng)), 0, kInf, a);
  }
  INFO(a.rays << " rays, " << a.hits << " hits, " << a.ties << " ties at edges");
  CHECK(a.rays == 7600);
  CHECK(a.hits > 4000);
  CHECK(a.ties <= 5);
}

TEST_CASE("bvh: other leaf sizes and bin counts agree with brute force", "[render][bvh]") {
  const Mesh m = load_obj(kMeshes / "torus.obj");
  for (const BvhOptions& options : {BvhOptions{1, 2}, BvhOptions{2, 7}, BvhOptions{64, 256}}) {
    const MeshBvh bvh(m, options);
    std::mt19937_64 rng(2);
    std::uniform_real_distribution<double> uniform(-1, 1);
    Agreement a;
    for (int i = 0; i < 500; ++i) {
      const Eigen::Vector3d o = 1.2 * random_unit(rng);
      const Eigen::Vector3d target(0.5 * uniform(rng), 0.5 * uniform(rng), 0.15 * uniform(rng));
      check_ray(m, bvh, o, target - o, 0, kInf, a);
    }
    CHECK(a.hits > 250);
  }
  CHECK_THROWS_WITH(BvhOptions({0, 16}).validate(), Contains("leaf_triangles"));
  CHECK_THROWS_WITH(BvhOptions({65, 16}).validate(), Contains("leaf_triangles"));
  CHECK_THROWS_WITH(BvhOptions({4, 1}).validate(), Contains("bins"));
  CHECK_THROWS_WITH(BvhOptions({4, 257}).validate(), Contains("bins"));
  CHECK_THROWS_AS(MeshBvh(m, BvhOptions{4, 1}), Error);
}

TEST_CASE("bvh: shadow rays stop at the first occluder and agree with intersect", "[render][bvh]") {
  const Mesh m = load_obj(kMeshes / "torus.obj");
  const MeshBvh bvh(m);
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> uniform(0, 1);
  int shadowed = 0, lit = 0;
  // From points on the surface (slightly off it, along the normal) towards random lights.
  for (int i = 0; i < 3000; ++i) {
    const int t = int(rng() % m.triangles.size());
    double b1 = uniform(rng), b2 = uniform(rng);
    if (b1 + b2 > 1) b1 = 1 - b1, b2 = 1 - b2;
    const Eigen::Vector3d n = shading_frame(m, t, b1, b2).normal;
    const Eigen::Vector3d p = interpolate_position(m, t, b1, b2) + 1e-6 * n;
    Eigen::Vector3d l = random_unit(rng);
    if (l.dot(n) < 0) l = -l;
    const Eigen::Vector3d light = p + 3 * l;
    const bool occluded = bvh.occluded(p, light - p, 1e-9, 1);
    CHECK(occluded == bvh.intersect(p, light - p, 1e-9, 1).has_value());
    CHECK(occluded == brute_force(m, p, light - p, 1e-9, 1).has_value());
    (occluded ? shadowed : lit) += 1;
  }
  INFO(shadowed << " shadowed, " << lit << " lit");
  CHECK(shadowed > 100);
  CHECK(lit > 1000);
}

TEST_CASE("bvh: rays through the shared diagonal of the example square always hit", "[render][bvh]") {
  const Mesh m = load_obj(kMeshes / "square.obj");
  REQUIRE(m.triangles.size() == 2);
  const MeshBvh bvh(m);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> uniform(-0.5, 0.5);
  int seen[2] = {0, 0};
  // Across the diagonal: on it, within rounding of it, within the widened edge (1e-9), beyond it.
  const double across[] = {0, 1e-17, -1e-17, 1e-16, -1e-16, 1e-12, -1e-12, 1e-8, -1e-8};
  for (int i = 0; i < 20000; ++i) {
    // Points on the diagonal x = y (a grid, then random), from above and from below.
    const double s = i < 1025 ? -0.5 + i / 1024.0 : uniform(rng);
    const double off = std::abs(s) < 0.49 ? across[i % 9] : 0;
    const Eigen::Vector3d p(s + off, s - off, 0);
    Eigen::Vector3d w = i % 4 == 0 ? Eigen::Vector3d::UnitZ() : random_unit(rng);
    if (std::abs(w.z()) < 0.05) w.z() = 0.05, w.normalize();
    if (i % 2) w = -w;
    const double distance = 0.5 + (uniform(rng) + 0.5) * 3;
    const Eigen::Vector3d o = p + distance * w;
    const auto hit = bvh.intersect(o, -w, 0, kInf);
    INFO("through (" << s << ", " << s << ", 0) from " << o.transpose());
    REQUIRE(hit.has_value());
    ++seen[hit->triangle];
    // Triangle 0 is the half y < x, 1 the half y > x; on the edge both are hit and 0 wins the tie.
    if (std::abs(off) > 1e-9) CHECK(hit->triangle == (off > 0 ? 0 : 1));
    if (std::abs(off) < 1e-9) CHECK(hit->triangle == 0);
    CHECK(hit->t == Approx(distance).epsilon(1e-9));
    CHECK((o - hit->t * w - p).norm() < 1e-9);
    CHECK(bvh.occluded(o, -w, 0, kInf));
  }
  CHECK(seen[0] > 1000);
  CHECK(seen[1] > 1000);
  // The shared corners too.
  for (const Eigen::Vector3d& corner : {Eigen::Vector3d(-0.5, -0.5, 0), Eigen::Vector3d(0.5, 0.5, 0)}) {
    CHECK(bvh.intersect(corner + Eigen::Vector3d(0.1, 0.2, 1), -Eigen::Vector3d(0.1, 0.2, 1), 0, kInf).has_value());
  }
}

TEST_CASE("bvh: the two-triangle square is hit like the analytic plane, with its uv and frame", "[render][bvh]") {
  const Mesh m = load_obj(kMeshes / "square.obj");
  const MeshBvh bvh(m);
  std::mt19937_64 rng(6);
  std::uniform_real_distribution<double> uniform(-0.6, 0.6);
  int hits = 0;
  for (int i = 0; i < 5000; ++i) {
    const Eigen::Vector3d eye = Eigen::Vector3d(uniform(rng), uniform(rng), 0) + (1 + uniform(rng)) * random_unit(rng);
    const Eigen::Vector3d target(uniform(rng), uniform(rng), 0);
    if (std::abs(std::abs(target.x()) - 0.5) < 1e-6 || std::abs(std::abs(target.y()) - 0.5) < 1e-6) continue;
    if (std::abs(eye.z()) < 1e-3) continue;
    const Eigen::Vector3d d = (target - eye).normalized();
    // The plane z = 0, |x|, |y| <= 1/2 (render/geometry.hpp: u = x + 1/2, v = y + 1/2, the sample frame).
    const double t = -eye.z() / d.z();
    const Eigen::Vector3d p = eye + t * d;
    const bool inside = std::abs(p.x()) < 0.5 && std::abs(p.y()) < 0.5;
    const auto hit = bvh.intersect(eye, d, 0, kInf);
    INFO("eye " << eye.transpose() << ", towards " << target.transpose());
    REQUIRE(hit.has_value() == inside);
    if (!hit) continue;
    ++hits;
    CHECK(hit->t == Approx(t).epsilon(1e-10));
    const Eigen::Vector2d uv = interpolate_uv(m, hit->triangle, hit->b1, hit->b2);
    CHECK(uv.x() == Approx(p.x() + 0.5).margin(1e-9));
    CHECK(uv.y() == Approx(p.y() + 0.5).margin(1e-9));
    const TangentFrame f = shading_frame(m, hit->triangle, hit->b1, hit->b2);
    CHECK((f.tangent - Eigen::Vector3d::UnitX()).norm() < 1e-12);
    CHECK((f.bitangent - Eigen::Vector3d::UnitY()).norm() < 1e-12);
    CHECK((f.normal - Eigen::Vector3d::UnitZ()).norm() < 1e-12);
  }
  CHECK(hits > 2000);
}

TEST_CASE("bvh: identical triangles tie to the lowest index, in any tree", "[render][bvh]") {
  std::vector<std::array<Eigen::Vector3d, 3>> tris;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> uniform(-1, 1);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d c(uniform(rng), uniform(rng), uniform(rng));
    tris.push_back({c, c + 0.1 * random_unit(rng), c + 0.1 * random_unit(rng)});
  }
  const std::array<Eigen::Vector3d, 3> copy{Eigen::Vector3d(0, 0, 2), Eigen::Vector3d(1, 0, 2), Eigen::Vector3d(0, 1, 2)};
  for (int i = 0; i < 40; ++i) tris.insert(tris.begin() + 37 + 3 * i, copy);  // copies at 37, 40, ...
  const Mesh m = mesh_of(tris);
  for (const BvhOptions& options : {BvhOptions{}, BvhOptions{1, 2}}) {
    const MeshBvh bvh(m, options);
    for (int i = 0; i < 200; ++i) {
      const Eigen::Vector3d o(0.1 + 0.3 * (uniform(rng) + 1) / 2, 0.1 + 0.3 * (uniform(rng) + 1) / 2, 3);
      const auto hit = bvh.intersect(o, Eigen::Vector3d(0, 0, -1), 0, kInf);
      REQUIRE(hit.has_value());
      CHECK(hit->triangle == 37);
      CHECK(hit->t == Approx(1).epsilon(1e-12));
    }
  }
}

TEST_CASE("bvh: a badly unbalanced mesh stays shallow enough and agrees with brute force", "[render][bvh]") {
  // 20000 small triangles along x at exponentially growing spacing: SAH splits off the far ones.
  std::vector<std::array<Eigen::Vector3d, 3>> tris;
  std::mt19937_64 rng(8);
  std::uniform_real_distribution<double> uniform(-1, 1);
  for (int k = 0; k < 20000; ++k) {
    const Eigen::Vector3d c(std::pow(1.001, k), 0.01 * uniform(rng), 0.01 * uniform(rng));
    tris.push_back({c, c + 0.005 * random_unit(rng), c + 0.005 * random_unit(rng)});
  }
  const Mesh m = mesh_of(tris);
  const MeshBvh bvh(m, BvhOptions{1, 16});
  INFO("depth " << bvh.depth() << ", " << bvh.node_count() << " nodes");
  CHECK(bvh.depth() < 128);
  Agreement a;
  for (int i = 0; i < 300; ++i) {
    const int k = int(rng() % 20000);
    const Eigen::Vector3d target = (tris[std::size_t(k)][0] + tris[std::size_t(k)][1] + tris[std::size_t(k)][2]) / 3;
    const Eigen::Vector3d o = target + Eigen::Vector3d(0.3 * uniform(rng), 1, 0.3 * uniform(rng));
    check_ray(m, bvh, o, target - o, 0, kInf, a);
  }
  CHECK(a.hits > 250);
}

TEST_CASE("bvh: concurrent queries give the answers of one thread", "[render][bvh]") {
  const Mesh m = load_obj(kMeshes / "torus.obj");
  const MeshBvh bvh(m);
  std::mt19937_64 rng(9);
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> rays;
  for (int i = 0; i < 4000; ++i) {
    const Eigen::Vector3d o = 1.5 * random_unit(rng);
    rays.emplace_back(o, (0.4 * random_unit(rng) - o).normalized());
  }
  std::vector<std::optional<MeshHit>> serial;
  for (const auto& [o, d] : rays) serial.push_back(bvh.intersect(o, d, 0, kInf));
  std::atomic<int> mismatches{0};
  std::vector<std::thread> threads;
  for (int k = 0; k < 4; ++k)
    threads.emplace_back([&, k] {
      for (int pass = 0; pass < 3; ++pass)
        for (std::size_t i = std::size_t(k); i < rays.size(); i += (pass == 1 ? 1 : 4)) {
          const auto hit = bvh.intersect(rays[i].first, rays[i].second, 0, kInf);
          const bool same = hit.has_value() == serial[i].has_value() &&
                            (!hit || (hit->t == serial[i]->t && hit->triangle == serial[i]->triangle &&
                                      hit->b1 == serial[i]->b1 && hit->b2 == serial[i]->b2));
          if (!same || bvh.occluded(rays[i].first, rays[i].second, 0, kInf) != serial[i].has_value()) ++mismatches;
        }
    });
  for (auto& t : threads) t.join();
  CHECK(mismatches == 0);
}

TEST_CASE("bvh: degenerate rays hit nothing and bad meshes are refused", "[render][bvh]") {
  const Mesh m = load_obj(kMeshes / "square.obj");
  const MeshBvh bvh(m);
  const Eigen::Vector3d o(0, 0, 1), down(0, 0, -1);
  REQUIRE(bvh.intersect(o, down, 0, kInf).has_value());
  CHECK(bvh.intersect(o, down, 0, kInf)->t == 1);
  CHECK_FALSE(bvh.intersect(o, Eigen::Vector3d::Zero(), 0, kInf));
  CHECK_FALSE(bvh.occluded(o, Eigen::Vector3d::Zero(), 0, kInf));
  CHECK_FALSE(bvh.intersect(Eigen::Vector3d(0, std::nan(""), 1), down, 0, kInf));
  CHECK_FALSE(bvh.intersect(o, Eigen::Vector3d(0, 0, -kInf), 0, kInf));
  CHECK_FALSE(bvh.intersect(o, down, 1, 1));
  CHECK_FALSE(bvh.intersect(o, down, 2, 1));
  CHECK_FALSE(bvh.intersect(o, down, std::nan(""), kInf));
  CHECK_FALSE(bvh.intersect(o, down, 0, 1));   // t = 1 is not inside (0, 1)
  CHECK_FALSE(bvh.intersect(o, down, 1, 5));   // nor inside (1, 5)
  CHECK(bvh.intersect(o, down, 0, 1.0000001));
  CHECK_FALSE(bvh.intersect(o, -down, 0, kInf));  // behind the origin
  CHECK(bvh.intersect(Eigen::Vector3d(0.1, 0.2, -1), -down, 0, kInf));  // from below: two-sided
  // In the plane of the square: parallel, no hit.
  CHECK_FALSE(bvh.intersect(Eigen::Vector3d(-2, 0.1, 0), Eigen::Vector3d(1, 0, 0), 0, kInf));

  Mesh empty;
  CHECK_THROWS_WITH(MeshBvh(empty), Contains("no triangles") || Contains("with triangles"));
  Mesh broken = m;
  broken.triangles[1][2].position = 4;
  CHECK_THROWS_WITH(MeshBvh(broken), Contains("position index out of range"));
  broken.triangles[1][2].position = -1;
  CHECK_THROWS_WITH(MeshBvh(broken), Contains("position index out of range"));
}
