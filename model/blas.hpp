#pragma once
// The large float products of the model (Grams, mode products, projections) on an optimised
// BLAS: OpenBLAS, whose kernels are chosen at run time for the CPU (AVX2, AVX-512, ...), so one
// binary runs at each machine's speed (docs/dependencies.md, docs/model-performance.md).
// Column-major. btfkit parallelises over blocks itself (core/parallel.hpp), so BLAS calls are
// made single-threaded: the first call here sets OpenBLAS to one thread for the process.
#include "model/tensor.hpp"

#include <string>

namespace btfkit::model::blas {

// The kernels the BLAS chose for this CPU (OpenBLAS's core name, e.g. "Haswell", "Cooperlake";
// the environment variable OPENBLAS_CORETYPE overrides its choice).
std::string kernel_name();

// C (n x n, its lower triangle written) = A^T A, A a k x n matrix with leading dimension lda.
void syrk_lower_tn(Index n, Index k, const float* A, Index lda, float* C);

// C (m x n, leading dimension ldc) = A B^T, A m x k (lda), B n x k (ldb).
void gemm_nt(Index m, Index n, Index k, const float* A, Index lda, const float* B, Index ldb, float* C, Index ldc);

// C (m x n, leading dimension ldc) = A^T B, A k x m (lda), B k x n (ldb).
void gemm_tn(Index m, Index n, Index k, const float* A, Index lda, const float* B, Index ldb, float* C, Index ldc);

// y (m) = A x, A m x n (lda), x n.
void gemv_n(Index m, Index n, const float* A, Index lda, const float* x, float* y);

}  // namespace btfkit::model::blas
