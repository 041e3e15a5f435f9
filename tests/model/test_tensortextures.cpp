// TensorTextures decompositions against what theory says: exact at the true multilinear rank,
// ST-HOSVD's error equal to its discarded energy, HOOI never worse, ranks from a target error.
#include <algorithm>
#include <cmath>

#include <Eigen/QR>
#include <catch2/catch.hpp>

#include "model/tensortextures.hpp"
#include "support/random_tensor.hpp"

using namespace btfkit;
using namespace btfkit::model;
using test::random_matrix;
using test::random_tensor;

namespace {

// Multilinear rank (., 2, 3) plus optional noise.
Tensor low_rank(double noise) {
  const Tensor G = random_tensor({200, 2, 3}, 1);
  Tensor D = mode_product(mode_product(G, random_matrix(9, 2, 2), 1), random_matrix(7, 3, 3), 2);
  const Tensor N = random_tensor(D.shape(), 4);
  for (Index k = 0; k < D.size(); ++k) D.data()[k] += float(noise * N.data()[k]);
  return D;
}

double brute_error(const Tensor& D, const TensorTextures& m) { return relative_error(reconstruct(m), D); }

}  // namespace

TEST_CASE("at the true multilinear rank every method is exact", "[model][tensortextures]") {
  const Tensor D = low_rank(0);
  for (Method method : {Method::Hosvd, Method::StHosvd, Method::Hooi}) {
    DecompositionOptions o;
    o.method = method;
    o.illum_rank = 2;
    o.view_rank = 3;
    const TensorTextures m = decompose(D, o);
    CHECK(m.basis.shape() == std::vector<Index>{200, 2, 3});
    CHECK(brute_error(D, m) < 1e-5);
    CHECK(m.relative_error < 1e-3);  // from energies: sqrt of a difference, so less precise
    REQUIRE(m.illum_singular_values.size() == 9);
    CHECK(m.illum_singular_values[2] < 1e-3 * m.illum_singular_values[0]);
    CHECK(m.view_singular_values[3] < 1e-3 * m.view_singular_values[0]);
  }
  CHECK_THROWS_WITH(parse_method("tucker"), Catch::Matchers::Contains("hosvd, sthosvd or hooi"));
}

TEST_CASE("full rank: the efficient route reproduces the data like the textbook N-mode SVD", "[model][tensortextures]") {
  const Tensor D = random_tensor({50, 6, 5}, 9);
  const TensorTextures m = decompose(D, {.method = Method::Hosvd});
  const NModeSvd s = hosvd_textbook(D);
  CHECK(brute_error(D, m) < 1e-5);
  for (size_t k = 0; k < 6; ++k) CHECK(m.illum_singular_values[k] == Approx(s.modes[1].singular_values[k]).epsilon(1e-5));
}

TEST_CASE("ST-HOSVD: the error equals the discarded energy, and the energy error equals the brute force one", "[model][tensortextures]") {
  const Tensor D = low_rank(0.3);
  DecompositionOptions o;
  o.illum_rank = 3;
  o.view_rank = 2;
  const TensorTextures m = decompose(D, o);
  double total = 0;
  for (float v : D.values()) total += double(v) * v;
  // Views first here (7/2 > 9/3): discarded view energy of D, then illumination energy of D x3 Uv^T,
  // each from the SVD of an unfolding (the textbook route, not the Grams decompose uses).
  const ModeBasis bv = hosvd_textbook(D).modes[2];
  const ModeBasis bl = hosvd_textbook(mode_product(D, bv.U.leftCols(2).transpose(), 2)).modes[1];
  double dropped = 0;
  for (size_t k = 2; k < bv.singular_values.size(); ++k) dropped += std::pow(bv.singular_values[k], 2);
  for (size_t k = 3; k < bl.singular_values.size(); ++k) dropped += std::pow(bl.singular_values[k], 2);
  CHECK(m.relative_error == Approx(std::sqrt(dropped / total)).epsilon(1e-4));
  CHECK(brute_error(D, m) == Approx(m.relative_error).epsilon(1e-3));
}

TEST_CASE("ST-HOSVD reports the spectra it truncated: the first mode's of D, the second's of the projected tensor", "[model][tensortextures]") {
  const Tensor D = low_rank(0.3);  // multilinear rank (., 2, 3) plus noise; 9 lights, 7 views
  double total = 0;
  for (float v : D.values()) total += double(v) * v;
  const NModeSvd sd = hosvd_textbook(D);  // each mode from the SVD of an unfolding
  for (bool by_error : {false, true}) {
    DecompositionOptions o;
    if (by_error) {
      o.target_error = 0.2;  // drops lights and views: ranks 2 and 3 (lights first, 9/2 > 7/3)
    } else {
      o.illum_rank = 3;  // views first: 7/2 > 9/3
      o.view_rank = 2;
    }
    const TensorTextures m = decompose(D, o);
    const Index rl = m.U_illum.cols(), rv = m.U_view.cols();
    INFO((by_error ? "ranks from a target error" : "fixed ranks") << ": " << rl << ", " << rv);
    REQUIRE(rl == (by_error ? 2 : 3));
    REQUIRE(rv == (by_error ? 3 : 2));
    const bool views_first = !by_error;
    const size_t first = views_first ? 2 : 1, second = views_first ? 1 : 2;
    // The second mode's textbook spectrum: of D projected onto the first mode's leading vectors.
    const Tensor Dp = mode_product(D, sd.modes[first].U.leftCols(views_first ? rv : rl).transpose(), first);
    const NModeSvd sp = hosvd_textbook(Dp);
    const auto& reported_first = views_first ? m.view_singular_values : m.illum_singular_values;
    const auto& reported_second = views_first ? m.illum_singular_values : m.view_singular_values;
    REQUIRE(reported_first.size() == size_t(D.dim(first)));
    REQUIRE(reported_second.size() == size_t(D.dim(second)));
    for (size_t k = 0; k < reported_first.size(); ++k)
      CHECK(reported_first[k] == Approx(sd.modes[first].singular_values[k]).epsilon(1e-4));
    for (size_t k = 0; k < reported_second.size(); ++k)
      CHECK(reported_second[k] == Approx(sp.modes[second].singular_values[k]).epsilon(1e-4).margin(1e-5));
    // So the squared error is the sum of what the reported spectra discard.
    double dropped = 0;
    for (size_t k = size_t(rv); k < m.view_singular_values.size(); ++k) dropped += std::pow(m.view_singular_values[k], 2);
    for (size_t k = size_t(rl); k < m.illum_singular_values.size(); ++k) dropped += std::pow(m.illum_singular_values[k], 2);
    CHECK(m.relative_error == Approx(std::sqrt(dropped / total)).epsilon(1e-4));
  }
}

TEST_CASE("HOOI never increases the error and ends no worse than ST-HOSVD", "[model][tensortextures]") {
  const Tensor D = random_tensor({300, 8, 8}, 11);  // no low-rank structure: HOOI has work to do
  DecompositionOptions o;
  o.illum_rank = 3;
  o.view_rank = 3;
  const double st = decompose(D, o).relative_error;
  o.method = Method::Hooi;
  o.hooi_iterations = 20;
  o.hooi_tolerance = 0;
  const TensorTextures h = decompose(D, o);
  REQUIRE(h.hooi_errors.size() >= 2);
  double previous = st;
  for (double e : h.hooi_errors) {
    CHECK(e <= previous + 1e-7);
    previous = e;
  }
  CHECK(h.relative_error <= st + 1e-7);
  CHECK(brute_error(D, h) == Approx(h.relative_error).epsilon(1e-3));
}

TEST_CASE("ranks from a target error meet it with the fewest components", "[model][tensortextures]") {
  const Tensor D = low_rank(0.05);
  for (double target : {0.5, 0.2, 0.1, 0.03}) {
    DecompositionOptions o;
    o.target_error = target;
    const TensorTextures m = decompose(D, o);
    INFO("target " << target << ": ranks " << m.U_illum.cols() << ", " << m.U_view.cols() << ", error " << m.relative_error);
    CHECK(brute_error(D, m) <= target + 1e-6);
  }
  CHECK(rank_for_energy({3, 2, 1}, 1.0) == 2);   // dropping 1^2 = 1 fits the budget
  CHECK(rank_for_energy({3, 2, 1}, 4.9) == 2);   // 1 + 4 = 5 does not
  CHECK(rank_for_energy({3, 2, 1}, 100) == 1);   // never below one component
}

TEST_CASE("texel mode at full rank: lossless, and its singular values are the textbook ones", "[model][tensortextures][texel]") {
  const Tensor D = random_tensor({40, 5, 4}, 21);
  // All illumination and view components: T is D rotated, so T's texel unfolding has D's texel
  // singular values.
  const TensorTextures m = decompose(D, {.method = Method::Hosvd, .texel_rank = 20});
  REQUIRE(m.texels_truncated());
  CHECK(m.basis.shape() == std::vector<Index>{20, 5, 4});
  CHECK(m.U_texel.rows() == 40);
  CHECK(m.texels() == 40);
  CHECK((m.U_texel.transpose() * m.U_texel - MatrixXf::Identity(20, 20)).cwiseAbs().maxCoeff() < 1e-5);
  CHECK(brute_error(D, m) < 1e-5);
  const NModeSvd s = hosvd_textbook(D);
  REQUIRE(m.texel_singular_values.size() == 20);
  for (size_t k = 0; k < 20; ++k) CHECK(m.texel_singular_values[k] == Approx(s.modes[0].singular_values[k]).epsilon(1e-4));
}

TEST_CASE("texel mode truncated: the error adds exactly the discarded texel energy", "[model][tensortextures][texel]") {
  const Tensor D = low_rank(0.3);
  DecompositionOptions o;
  o.illum_rank = 3;
  o.view_rank = 2;
  const TensorTextures whole = decompose(D, o);
  o.texel_rank = 4;
  const TensorTextures m = decompose(D, o);
  CHECK(m.basis.shape() == std::vector<Index>{4, 3, 2});
  CHECK(m.U_illum == whole.U_illum);  // the texel mode comes last and changes nothing before it
  double total = 0;
  for (float v : D.values()) total += double(v) * v;
  double dropped = 0;
  for (size_t k = 4; k < m.texel_singular_values.size(); ++k) dropped += std::pow(m.texel_singular_values[k], 2);
  const double expected = std::sqrt(whole.relative_error * whole.relative_error + dropped / total);
  CHECK(m.relative_error == Approx(expected).epsilon(1e-4));
  CHECK(brute_error(D, m) == Approx(m.relative_error).epsilon(1e-3));
  CHECK(m.storage_floats() == 4 * 3 * 2 + 9 * 3 + 7 * 2 + 200 * 4);
  // By error target, three modes share the budget and the target still holds.
  for (double target : {0.5, 0.3}) {
    const TensorTextures t = decompose(D, {.target_error = target, .truncate_texels = true});
    INFO("target " << target << ": texel rank " << t.U_texel.cols());
    REQUIRE(t.texels_truncated());
    CHECK(t.U_texel.cols() < 6);
    CHECK(brute_error(D, t) <= target + 1e-6);
  }
}

TEST_CASE("texel mode with a spectrum down to 1e-6: U_texel stays orthonormal and the error is the residual", "[model][tensortextures][texel]") {
  // D's texel unfolding (2000 x 36) = A diag(sigma) B^T, A and B orthonormal (QR of Gaussian
  // matrices), sigma from 1 down to 1e-6: T at full illumination and view ranks has the same.
  constexpr Index texels = 2000, L = 6, V = 6, n = L * V;
  const Eigen::MatrixXd A = Eigen::HouseholderQR<Eigen::MatrixXd>(random_matrix(texels, n, 31).cast<double>()).householderQ() *
                            Eigen::MatrixXd::Identity(texels, n);
  const Eigen::MatrixXd B = Eigen::HouseholderQR<Eigen::MatrixXd>(random_matrix(n, n, 32).cast<double>()).householderQ();
  Eigen::VectorXd sigma(n);
  for (Index k = 0; k < n; ++k) sigma[k] = std::pow(10.0, -6.0 * double(k) / double(n - 1));
  const Eigen::MatrixXf M = (A * sigma.asDiagonal() * B.transpose()).cast<float>();
  Tensor D({texels, L, V});
  std::copy_n(M.data(), M.size(), D.data());
  for (Index rank : {Index(20), Index(30), n}) {
    const TensorTextures m = decompose(D, {.method = Method::Hosvd, .texel_rank = rank});
    const Index kept = m.U_texel.cols();
    INFO("texel rank " << rank << ": kept " << kept);
    CHECK(kept >= std::min<Index>(rank, 30));  // directions down to 1e-5 sigma_0 are kept
    const double defect = (m.U_texel.cast<double>().transpose() * m.U_texel.cast<double>() -
                           Eigen::MatrixXd::Identity(kept, kept)).cwiseAbs().maxCoeff();
    INFO("||U^T U - I||_max " << defect);
    CHECK(defect < 1e-6);  // one round of Cholesky QR instead of two: 1e-5 to 2e-5 here
    CHECK(m.relative_error == Approx(brute_error(D, m)).epsilon(1e-4).margin(1e-7));
  }
}
