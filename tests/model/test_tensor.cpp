// Mode-n products and unfoldings against their definitions written as loops.
#include <catch2/catch.hpp>

#include "core/error.hpp"
#include "model/tensor.hpp"
#include "support/random_tensor.hpp"

using namespace btfkit;
using namespace btfkit::model;
using test::random_matrix;
using test::random_tensor;

namespace {

// Every multi-index of a shape, first index fastest.
std::vector<std::vector<Index>> all_indices(const std::vector<Index>& shape) {
  std::vector<std::vector<Index>> out;
  std::vector<Index> i(shape.size(), 0);
  while (true) {
    out.push_back(i);
    size_t m = 0;
    while (m < shape.size() && ++i[m] == shape[m]) i[m++] = 0;
    if (m == shape.size()) return out;
  }
}

}  // namespace

TEST_CASE("tensor layout: first index fastest", "[model][tensor]") {
  Tensor t({3, 4, 5});
  CHECK(t.offset({0, 0, 0}) == 0);
  CHECK(t.offset({1, 0, 0}) == 1);
  CHECK(t.offset({0, 1, 0}) == 3);
  CHECK(t.offset({0, 0, 1}) == 12);
  CHECK(t.offset({2, 3, 4}) == 59);
  CHECK(t.before(1) == 3);
  CHECK(t.after(1) == 5);
  CHECK_THROWS_WITH(Tensor({3, 0}), Catch::Matchers::Contains("at least 1"));
}

TEST_CASE("mode-n product equals its definition as loops, every mode of a 4-mode tensor", "[model][tensor]") {
  const Tensor A = random_tensor({4, 3, 5, 2}, 1);
  for (size_t n = 0; n < 4; ++n) {
    const MatrixXf M = random_matrix(6, A.dim(n), 10 + n);
    const Tensor B = mode_product(A, M, n);
    INFO("mode " << n);
    REQUIRE(B.dim(n) == 6);
    double worst = 0;
    for (const auto& idx : all_indices(B.shape())) {
      double sum = 0;
      std::vector<Index> a_idx = idx;
      for (Index i = 0; i < A.dim(n); ++i) {
        a_idx[n] = i;
        sum += double(A.at(a_idx)) * M(idx[n], i);
      }
      worst = std::max(worst, std::abs(sum - B.at(idx)));
    }
    CHECK(worst < 1e-5);
  }
  CHECK_THROWS_WITH(mode_product(A, random_matrix(2, 7, 3), 1), Catch::Matchers::Contains("7 columns"));
}

TEST_CASE("unfolding: the definition, and (A x_n M)_(n) = M A_(n)", "[model][tensor]") {
  const Tensor A = random_tensor({3, 4, 2}, 2);
  for (size_t n = 0; n < 3; ++n) {
    const MatrixXf An = unfold(A, n);
    REQUIRE(An.rows() == A.dim(n));
    REQUIRE(An.cols() == A.size() / A.dim(n));
    // Column j enumerates the other indices in increasing mode order, the first fastest.
    for (const auto& idx : all_indices(A.shape())) {
      Index col = 0, stride = 1;
      for (size_t m = 0; m < 3; ++m)
        if (m != n) col += idx[m] * stride, stride *= A.dim(m);
      REQUIRE(An(idx[n], col) == A.at(idx));
    }
    const MatrixXf M = random_matrix(5, A.dim(n), 20 + n);
    CHECK((unfold(mode_product(A, M, n), n) - M * An).cwiseAbs().maxCoeff() < 1e-5);
  }
}

TEST_CASE("both Gram matrices in one pass equal the double-precision textbook ones", "[model][tensor]") {
  // Texel counts on either side of the block sizes (a last short block), modes of unequal size.
  for (const Index texels : {1, 37, 5000}) {
    const Tensor A = random_tensor({texels, 7, 5}, 11);
    const ModeGrams12 g = mode_grams_12(A);
    for (size_t n : {1, 2}) {
      const Eigen::MatrixXd An = unfold(A, n).cast<double>();
      const Eigen::MatrixXd exact = An * An.transpose();
      const Eigen::MatrixXd& G = n == 1 ? g.mode1 : g.mode2;
      INFO(texels << " texels, mode " << n);
      REQUIRE(G.rows() == exact.rows());
      CHECK((G - exact).cwiseAbs().maxCoeff() / exact.cwiseAbs().maxCoeff() < 1e-6);
      CHECK(G == G.transpose());
    }
    // The trace is ||A||^2, in double.
    double e = 0;
    for (Index k = 0; k < A.size(); ++k) e += double(A.data()[k]) * A.data()[k];
    CHECK(std::abs(g.mode1.trace() - e) <= 1e-6 * e);
    // One of the two alone: the same sums, the other left empty.
    const ModeGrams12 only1 = mode_grams_12(A, 0, {.mode1 = true, .mode2 = false});
    const ModeGrams12 only2 = mode_grams_12(A, 0, {.mode1 = false, .mode2 = true});
    CHECK(only1.mode1 == g.mode1);
    CHECK(only1.mode2.size() == 0);
    CHECK(only2.mode2 == g.mode2);
    CHECK(only2.mode1.size() == 0);
  }
  CHECK_THROWS_WITH(mode_grams_12(random_tensor({4, 3}, 1)), Catch::Matchers::Contains("must have 3 modes"));
}

TEST_CASE("mode Gram matrices equal A_(n) A_(n)^T", "[model][tensor]") {
  const Tensor A = random_tensor({3000, 5, 4}, 3);  // long texel mode: chunked float sums
  for (size_t n = 0; n < 3; ++n) {
    const Eigen::MatrixXd An = unfold(A, n).cast<double>();
    const Eigen::MatrixXd exact = An * An.transpose();
    const Eigen::MatrixXd G = mode_gram(A, n);
    INFO("mode " << n);
    CHECK((G - exact).cwiseAbs().maxCoeff() / exact.cwiseAbs().maxCoeff() < 1e-6);
  }
}
