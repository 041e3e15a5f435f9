#include "model/blas.hpp"

#include <limits>
#include <mutex>
#include <string>

#include <cblas.h>

#include "core/error.hpp"

namespace btfkit::model::blas {
namespace {
void single_threaded() {
  static std::once_flag once;
  std::call_once(once, [] { openblas_set_num_threads(1); });
}
// Debian's OpenBLAS takes 32-bit sizes; a larger dimension or stride is refused, never wrapped.
blasint to_blas(Index v) {
  if (v < 0 || v > std::numeric_limits<blasint>::max())
    throw Error("BLAS: a dimension of " + std::to_string(v) + " does not fit the library's 32-bit sizes");
  return blasint(v);
}
}  // namespace

std::string kernel_name() {
  return openblas_get_corename();
}

void syrk_lower_tn(Index n, Index k, const float* A, Index lda, float* C) {
  single_threaded();
  cblas_ssyrk(CblasColMajor, CblasLower, CblasTrans, to_blas(n), to_blas(k), 1.0f, A, to_blas(lda), 0.0f, C, to_blas(n));
}

void gemm_nt(Index m, Index n, Index k, const float* A, Index lda, const float* B, Index ldb, float* C, Index ldc) {
  single_threaded();
  cblas_sgemm(CblasColMajor, CblasNoTrans, CblasTrans, to_blas(m), to_blas(n), to_blas(k), 1.0f, A, to_blas(lda), B,
              to_blas(ldb), 0.0f, C, to_blas(ldc));
}

void gemm_tn(Index m, Index n, Index k, const float* A, Index lda, const float* B, Index ldb, float* C, Index ldc) {
  single_threaded();
  cblas_sgemm(CblasColMajor, CblasTrans, CblasNoTrans, to_blas(m), to_blas(n), to_blas(k), 1.0f, A, to_blas(lda), B,
              to_blas(ldb), 0.0f, C, to_blas(ldc));
}

void gemv_n(Index m, Index n, const float* A, Index lda, const float* x, float* y) {
  single_threaded();
  cblas_sgemv(CblasColMajor, CblasNoTrans, to_blas(m), to_blas(n), 1.0f, A, to_blas(lda), x, 1, 0.0f, y, 1);
}

}  // namespace btfkit::model::blas
