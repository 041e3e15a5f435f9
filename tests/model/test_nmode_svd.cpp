// The N-mode SVD: exact at full rank, orthonormal modes, the Gram route equal to the textbook one.
#include <catch2/catch.hpp>

#include "model/nmode_svd.hpp"
#include "support/random_tensor.hpp"

using namespace btfkit;
using namespace btfkit::model;
using test::random_matrix;
using test::random_tensor;

TEST_CASE("N-mode SVD reconstructs exactly at full rank", "[model][svd]") {
  const Tensor D = random_tensor({6, 5, 4}, 7);
  const NModeSvd s = hosvd_textbook(D);
  std::vector<MatrixXf> U;
  for (const auto& m : s.modes) {
    CHECK((m.U.transpose() * m.U - MatrixXf::Identity(m.U.cols(), m.U.cols())).cwiseAbs().maxCoeff() < 1e-5);
    for (size_t k = 1; k < m.singular_values.size(); ++k) CHECK(m.singular_values[k] <= m.singular_values[k - 1]);
    U.push_back(m.U);
  }
  CHECK(relative_error(multiply_all(s.core, U), D) < 1e-5);
  // All-orthogonality of the core: slices along each mode are mutually orthogonal, and their
  // norms are that mode's singular values.
  const MatrixXf Z1 = unfold(s.core, 0);
  const Eigen::MatrixXd G = (Z1 * Z1.transpose()).cast<double>();
  for (Index i = 0; i < G.rows(); ++i)
    for (Index j = 0; j < G.cols(); ++j)
      CHECK(std::abs(G(i, j) - (i == j ? std::pow(s.modes[0].singular_values[size_t(i)], 2) : 0.0)) < 1e-3);
}

TEST_CASE("the Gram route gives the textbook singular values and subspaces", "[model][svd]") {
  const Tensor D = random_tensor({500, 7, 6}, 8);
  const NModeSvd s = hosvd_textbook(D);
  for (size_t n = 1; n < 3; ++n) {
    const ModeBasis g = mode_basis_from_gram(mode_gram(D, n));
    REQUIRE(g.singular_values.size() == s.modes[n].singular_values.size());
    for (size_t k = 0; k < g.singular_values.size(); ++k)
      CHECK(g.singular_values[k] == Approx(s.modes[n].singular_values[k]).epsilon(1e-5));
    // Same column spaces (singular vectors are defined up to sign): |u_g . u_svd| = 1.
    for (Index k = 0; k < g.U.cols(); ++k)
      CHECK(std::abs(g.U.col(k).dot(s.modes[n].U.col(k))) == Approx(1.0f).epsilon(1e-4));
  }
}
