#include "model/grid_completion.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/error.hpp"
#include "model/tensortextures.hpp"

namespace btfkit::model {

namespace {
// Each step moves the missing cells this far along (reconstruction - current): hard-impute
// converges linearly, and over-relaxation (as in SOR) shortens the tail several times.
constexpr double kOverRelaxation = 1.5;
}  // namespace

void GridCompletionOptions::validate() const {
  if (max_iterations < 1 || max_iterations > 100000) throw Error("grid completion: max_iterations must be 1..100000");
  if (!(tolerance > 0)) throw Error("grid completion: the tolerance must be positive");
  if (illum_rank < 0 || view_rank < 0) throw Error("grid completion: ranks must be >= 0");
}

GridCompletionReport complete_grid(Tensor& D, const std::vector<char>& present, const GridCompletionOptions& o) {
  o.validate();
  if (D.modes() != 3) throw Error("grid completion: the data must have 3 modes");
  const Index T = D.dim(0), L = D.dim(1), V = D.dim(2);
  if (Index(present.size()) != L * V) throw Error("grid completion: the presence grid does not match the data");
  GridCompletionReport rep;
  rep.cells = long(L * V);
  std::vector<Index> per_view(size_t(V), 0), per_light(size_t(L), 0);
  for (Index v = 0; v < V; ++v)
    for (Index l = 0; l < L; ++l)
      if (present[size_t(l + L * v)]) ++per_view[size_t(v)], ++per_light[size_t(l)];
      else ++rep.missing_cells;
  for (Index l = 0; l < L; ++l)
    if (per_light[size_t(l)] == 0)
      throw Error("grid completion: light " + std::to_string(l) + " has no image in any view: nothing to complete it from");
  for (Index v = 0; v < V; ++v)
    if (per_view[size_t(v)] == 0)
      throw Error("grid completion: view " + std::to_string(v) + " has no image under any light: nothing to complete it from");
  // The sampled cells must link every light and view (a bipartite graph of one piece): cells of
  // two unlinked groups, such as two turntable angles that share no direction, cannot be related
  // by any model (the lights' brightness in one group trades against the views' in the other).
  std::vector<Index> parent(size_t(L + V));
  for (Index k = 0; k < L + V; ++k) parent[size_t(k)] = k;
  auto root = [&](Index k) {
    while (parent[size_t(k)] != k) k = parent[size_t(k)] = parent[size_t(parent[size_t(k)])];
    return k;
  };
  for (Index v = 0; v < V; ++v)
    for (Index l = 0; l < L; ++l)
      if (present[size_t(l + L * v)]) parent[size_t(root(l))] = root(L + v);
  Index groups = 0;
  for (Index k = 0; k < L + V; ++k) groups += root(k) == k;
  if (groups > 1)
    throw Error("grid completion: the sampled (light, view) cells fall into " + std::to_string(groups) +
                " groups that share no light and no view; the missing cells between them are not determined");
  const Index max_illum = *std::min_element(per_view.begin(), per_view.end());
  const Index max_view = *std::min_element(per_light.begin(), per_light.end());
  rep.illum_rank = o.illum_rank > 0 ? std::min(o.illum_rank, L) : max_illum;
  rep.view_rank = o.view_rank > 0 ? std::min(o.view_rank, V) : max_view;
  if (rep.missing_cells == 0) {
    rep.converged = true;
    return rep;
  }
  double data_sq = 0;
  long observed = 0;
  for (Index cell = 0; cell < L * V; ++cell) {
    if (!present[size_t(cell)]) continue;
    const float* p = D.data() + cell * T;
    for (Index t = 0; t < T; ++t) data_sq += double(p[t]) * p[t];
    observed += long(T);
  }
  const double data_rms = std::sqrt(data_sq / double(std::max(observed, 1L)));
  DecompositionOptions d;
  d.illum_rank = rep.illum_rank;
  d.view_rank = rep.view_rank;
  for (int it = 0; it < o.max_iterations; ++it) {
    const Tensor R = reconstruct(decompose(D, d));
    double change_sq = 0;
    for (Index cell = 0; cell < L * V; ++cell) {
      if (present[size_t(cell)]) continue;
      float* dst = D.data() + cell * T;
      const float* src = R.data() + cell * T;
      for (Index t = 0; t < T; ++t) {
        const double c = double(src[t]) - dst[t];
        change_sq += c * c;
        dst[t] = float(dst[t] + kOverRelaxation * c);
      }
    }
    const double change = std::sqrt(change_sq / double(rep.missing_cells * T)) / std::max(data_rms, 1e-30);
    rep.changes.push_back(change);
    if (change < o.tolerance) {
      rep.converged = true;
      break;
    }
  }
  return rep;
}

}  // namespace btfkit::model
