// Ranks chosen from a target error are the fewest that the rule allows. The rule
// (model/tensortextures.hpp, TuckerMPI's): per decomposed mode, the smallest rank (at least 1)
// whose discarded energy, the sum of the squared singular values beyond it, is at most
// target^2 ||D||^2 / 2 (/ 3 when the texel mode is truncated too). HOSVD takes both spectra from
// D; ST-HOSVD the first mode's from D (the first mode being the one that shrinks most by the
// ranks D's spectra give) and the second's from D projected onto the first mode's leading
// singular vectors. Every spectrum here is computed independently of the library: Eigen's
// JacobiSVD of an unfolding formed in this file, in double. A brute-force error (the library's
// reconstruction against D) shows the same for HOSVD: one component fewer in one mode, the other
// kept whole, discards more than the mode's budget.
#include <algorithm>
#include <cmath>
#include <set>
#include <vector>

#include <Eigen/SVD>
#include <catch2/catch.hpp>

#include "model/nmode_svd.hpp"
#include "model/tensortextures.hpp"
#include "support/random_tensor.hpp"

using namespace btfkit;
using namespace btfkit::model;

namespace {

// Element (t, l, v) of a texels x lights x views tensor: the first index fastest.
double at(const Tensor& D, Index t, Index l, Index v) { return D.data()[t + D.dim(0) * (l + D.dim(1) * v)]; }

// The mode-n unfolding: rows the mode's index, columns every combination of the other two.
Eigen::MatrixXd unfolding(const Tensor& D, int mode) {
  const Index T = D.dim(0), L = D.dim(1), V = D.dim(2);
  Eigen::MatrixXd X(D.dim(size_t(mode)), D.size() / D.dim(size_t(mode)));
  for (Index v = 0; v < V; ++v)
    for (Index l = 0; l < L; ++l)
      for (Index t = 0; t < T; ++t) {
        const double x = at(D, t, l, v);
        if (mode == 0) X(t, l + L * v) = x;
        if (mode == 1) X(l, t + T * v) = x;
        if (mode == 2) X(v, t + T * l) = x;
      }
  return X;
}

struct Spectrum {
  std::vector<double> sv;  // descending
  Eigen::MatrixXd U;       // left singular vectors
};

Spectrum spectrum(const Tensor& D, int mode) {
  const Eigen::MatrixXd X = unfolding(D, mode);
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(X, Eigen::ComputeThinU);
  Spectrum s;
  s.sv.assign(svd.singularValues().data(), svd.singularValues().data() + svd.singularValues().size());
  s.sv.resize(size_t(D.dim(size_t(mode))), 0.0);  // a mode longer than the rest has zero values too
  s.U = svd.matrixU();
  return s;
}

double discarded(const std::vector<double>& sv, Index rank) {
  double e = 0;
  for (size_t k = size_t(rank); k < sv.size(); ++k) e += sv[k] * sv[k];
  return e;
}

// The rule, written out: the smallest rank >= 1 discarding at most the budget.
Index fewest(const std::vector<double>& sv, double budget) {
  for (Index r = 1; r <= Index(sv.size()); ++r)
    if (discarded(sv, r) <= budget) return r;
  return Index(sv.size());
}

// The chosen rank meets the budget, and one fewer would not. The margins allow for the float
// data and the library's Grams; the data below keep every boundary far wider apart.
void check_fewest(const std::vector<double>& sv, Index rank, double budget, const char* what) {
  INFO(what << ": rank " << rank << " of " << sv.size() << ", discarded " << discarded(sv, rank) << ", budget " << budget
            << (rank > 1 ? ", one fewer discards " + std::to_string(discarded(sv, rank - 1)) : std::string()));
  REQUIRE(rank >= 1);
  REQUIRE(rank <= Index(sv.size()));
  CHECK(discarded(sv, rank) <= budget * (1 + 1e-5));
  if (rank > 1) CHECK(discarded(sv, rank - 1) > budget * (1 - 1e-5));
  CHECK(rank == fewest(sv, budget));
}

// D x_mode U_r^T, with U_r the first r columns of U.
Tensor project(const Tensor& D, int mode, const Eigen::MatrixXd& U, Index r) {
  std::vector<Index> shape = D.shape();
  shape[size_t(mode)] = r;
  Tensor P(shape);
  for (Index v = 0; v < P.dim(2); ++v)
    for (Index l = 0; l < P.dim(1); ++l)
      for (Index t = 0; t < P.dim(0); ++t) {
        double sum = 0;
        if (mode == 1)
          for (Index k = 0; k < D.dim(1); ++k) sum += U(k, l) * at(D, t, k, v);
        else
          for (Index k = 0; k < D.dim(2); ++k) sum += U(k, v) * at(D, t, l, k);
        P.data()[t + P.dim(0) * (l + P.dim(1) * v)] = float(sum);
      }
  return P;
}

double energy(const Tensor& D) {
  double e = 0;
  for (float x : D.values()) e += double(x) * x;
  return e;
}

// Spectra that decay gradually (9 lights, 7 views), so that targets from small to large pick
// most ranks from 1 or 2 to nearly full in both modes, with well separated discarded energies.
Tensor decaying() {
  const Tensor G = test::random_tensor({150, 9, 7}, 21);
  MatrixXf A = test::random_matrix(9, 9, 22), B = test::random_matrix(7, 7, 23);
  for (Index k = 0; k < 9; ++k) A.col(k) *= float(std::pow(0.6, double(k)));
  for (Index k = 0; k < 7; ++k) B.col(k) *= float(std::pow(0.45, double(k)));
  return mode_product(mode_product(G, A, 1), B, 2);
}

const std::vector<double> kTargets = {0.003, 0.01, 0.03, 0.06, 0.1, 0.15, 0.2, 0.3, 0.45, 0.6, 0.8, 0.95};

}  // namespace

TEST_CASE("HOSVD ranks from a target error are the fewest whose discarded energy per mode meets the budget", "[model][tensortextures][target_error]") {
  const Tensor D = decaying();
  const double total = energy(D);
  const Spectrum sl = spectrum(D, 1), sv = spectrum(D, 2);
  std::set<Index> illum_ranks, view_ranks;
  for (double target : kTargets) {
    INFO("target " << target);
    DecompositionOptions o;
    o.method = Method::Hosvd;
    o.target_error = target;
    const TensorTextures m = decompose(D, o);
    const Index rl = m.U_illum.cols(), rv = m.U_view.cols();
    const double budget = target * target * total / 2;
    check_fewest(sl.sv, rl, budget, "illumination");
    check_fewest(sv.sv, rv, budget, "view");
    illum_ranks.insert(rl);
    view_ranks.insert(rv);
    // The promise: the error is at most the target.
    CHECK(relative_error(reconstruct(m), D) <= target * (1 + 1e-4));
    // Brute force: one mode truncated alone (the other whole), the library's reconstruction
    // against D. At the chosen rank the squared error is within the budget, one fewer beyond it.
    for (int mode : {1, 2}) {
      const Index chosen = mode == 1 ? rl : rv;
      for (Index rank : {chosen, chosen - 1}) {
        if (rank < 1) continue;
        DecompositionOptions f;
        f.method = Method::Hosvd;
        (mode == 1 ? f.illum_rank : f.view_rank) = rank;
        (mode == 1 ? f.view_rank : f.illum_rank) = 0;  // whole
        const double e = relative_error(reconstruct(decompose(D, f)), D);
        INFO("mode " << mode << " alone at rank " << rank << " (chosen " << chosen << "): error^2 ||D||^2 = "
                     << e * e * total << ", budget " << budget);
        if (rank == chosen) CHECK(e * e * total <= budget * (1 + 1e-3));
        else CHECK(e * e * total > budget * (1 - 1e-3));
      }
    }
  }
  // Not a vacuous sweep: the targets pick from one or two components to (nearly) all in both modes.
  CHECK(illum_ranks.size() >= 6);
  CHECK(view_ranks.size() >= 5);
  CHECK(*illum_ranks.begin() <= 2);
  CHECK(*view_ranks.begin() <= 2);
  CHECK(*illum_ranks.rbegin() >= 8);
  CHECK(*view_ranks.rbegin() >= 6);
}

TEST_CASE("ST-HOSVD and HOOI ranks from a target error: the fewest for D's first spectrum and the projected second", "[model][tensortextures][target_error]") {
  const Tensor D = decaying();
  const Index L = D.dim(1), V = D.dim(2);
  const double total = energy(D);
  const Spectrum sl = spectrum(D, 1), sv = spectrum(D, 2);
  std::set<std::pair<Index, Index>> seen;
  bool views_first_seen = false, lights_first_seen = false;
  for (double target : kTargets) {
    INFO("target " << target);
    const double budget = target * target * total / 2;
    // The order from D's spectra: the mode that shrinks most goes first.
    const Index rl0 = fewest(sl.sv, budget), rv0 = fewest(sv.sv, budget);
    const bool views_first = double(V) / double(rv0) >= double(L) / double(rl0);
    (views_first ? views_first_seen : lights_first_seen) = true;
    const int first = views_first ? 2 : 1, second = views_first ? 1 : 2;
    const Spectrum& s1 = views_first ? sv : sl;
    const Index r1 = views_first ? rv0 : rl0;
    const Spectrum s2 = spectrum(project(D, first, s1.U, r1), second);
    for (Method method : {Method::StHosvd, Method::Hooi}) {
      INFO((method == Method::Hooi ? "HOOI" : "ST-HOSVD"));
      DecompositionOptions o;
      o.method = method;
      o.target_error = target;
      const TensorTextures m = decompose(D, o);
      const Index rl = m.U_illum.cols(), rv = m.U_view.cols();
      check_fewest(s1.sv, views_first ? rv : rl, budget, "first mode, D's spectrum");
      check_fewest(s2.sv, views_first ? rl : rv, budget, "second mode, the projected tensor's spectrum");
      CHECK(relative_error(reconstruct(m), D) <= target * (1 + 1e-4));
      if (method == Method::StHosvd) {
        // Its squared error is exactly what the two truncations discard.
        const double e = relative_error(reconstruct(m), D);
        CHECK(e * e * total == Approx(discarded(s1.sv, r1) + discarded(s2.sv, views_first ? rl : rv)).epsilon(1e-3).margin(1e-6 * total));
        seen.insert({rl, rv});
      }
    }
  }
  CHECK(seen.size() >= 6);
  CHECK(views_first_seen);
  CHECK(lights_first_seen);
}

TEST_CASE("with the texel mode truncated too, each of the three modes gets the fewest components for a third of the budget", "[model][tensortextures][target_error]") {
  const Tensor D = decaying();
  const Index L = D.dim(1), V = D.dim(2);
  const double total = energy(D);
  const Spectrum sl = spectrum(D, 1), sv = spectrum(D, 2);
  std::set<Index> texel_ranks;
  for (double target : {0.01, 0.05, 0.1, 0.2, 0.4}) {
    INFO("target " << target);
    const double budget = target * target * total / 3;
    DecompositionOptions o;
    o.target_error = target;
    o.truncate_texels = true;
    const TensorTextures m = decompose(D, o);
    REQUIRE(m.texels_truncated());
    const Index rl = m.U_illum.cols(), rv = m.U_view.cols(), rt = m.U_texel.cols();
    const Index rl0 = fewest(sl.sv, budget), rv0 = fewest(sv.sv, budget);
    const bool views_first = double(V) / double(rv0) >= double(L) / double(rl0);
    const int first = views_first ? 2 : 1, second = views_first ? 1 : 2;
    const Spectrum& s1 = views_first ? sv : sl;
    const Index r1 = views_first ? rv : rl, r2 = views_first ? rl : rv;
    check_fewest(s1.sv, r1, budget, "first mode");
    const Tensor P1 = project(D, first, s1.U, r1);
    const Spectrum s2 = spectrum(P1, second);
    check_fewest(s2.sv, r2, budget, "second mode");
    // Last the texel mode, of T = D projected onto both modes' leading vectors.
    const Spectrum st = spectrum(project(P1, second, s2.U, r2), 0);
    std::vector<double> texel_sv(st.sv.begin(), st.sv.begin() + std::min<size_t>(st.sv.size(), size_t(rl * rv)));
    check_fewest(texel_sv, rt, budget, "texel mode");
    texel_ranks.insert(rt);
    CHECK(relative_error(reconstruct(m), D) <= target * (1 + 1e-4));
  }
  CHECK(texel_ranks.size() >= 3);
}
