// The Gram kernel (model/gram_kernel): A^T A against the double-precision definition and against
// OpenBLAS's ssyrk, each kernel this CPU runs, for every shape their edges handle (n mod 3, k mod 8,
// blocks of 1024 rows).
#include <cmath>
#include <limits>

#include <catch2/catch.hpp>

#include "model/blas.hpp"
#include "model/gram_kernel.hpp"
#include "support/random_tensor.hpp"

using namespace btfkit;
using namespace btfkit::model;

TEST_CASE("the Gram kernel equals the double-precision A^T A and OpenBLAS's ssyrk, lower triangle only", "[model][gram]") {
  const std::vector<GramKernel> here = gram_kernels_here();
  CHECK(here.front() == GramKernel::OpenBlas);
  CHECK(best_gram_kernel() == here.back());
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) CHECK(best_gram_kernel() == GramKernel::Avx2Fma);
  for (const GramKernel kernel : here) for (Index n : {1, 2, 3, 4, 5, 7, 81, 83}) {
    for (Index k : {0, 1, 7, 8, 9, 1023, 1024, 1025, 4101}) {
      INFO("kernel " << gram_kernel_name(kernel) << ", n " << n << ", k " << k);
      const Index lda = k + 3;  // a leading dimension larger than the rows, as in a tensor's slices
      const MatrixXf A = test::random_matrix(lda, n, 40 + n + k);
      const float nan = std::numeric_limits<float>::quiet_NaN();
      std::vector<float> C(size_t(n * n), nan), B(size_t(n * n), nan);
      gram_lower_tn(kernel, n, k, A.data(), lda, C.data());
      if (k > 0) blas::syrk_lower_tn(n, k, A.data(), lda, B.data());
      const Eigen::MatrixXd Ak = A.topRows(k).cast<double>();
      const Eigen::MatrixXd exact = Ak.transpose() * Ak;
      const double scale = std::max(1.0, exact.cwiseAbs().maxCoeff());
      double worst = 0, worst_blas = 0;
      bool upper_untouched = true;
      for (Index j = 0; j < n; ++j)
        for (Index i = 0; i < n; ++i) {
          const float c = C[size_t(i + n * j)];
          if (i < j) {
            upper_untouched = upper_untouched && std::isnan(c);
            continue;
          }
          worst = std::max(worst, std::abs(c - exact(i, j)) / scale);
          if (k > 0) worst_blas = std::max(worst_blas, std::abs(c - double(B[size_t(i + n * j)])) / scale);
        }
      CHECK(worst < 1e-6);
      CHECK(worst_blas < 1e-6);
      CHECK(upper_untouched);
    }
  }
}
