#pragma once
// The Gram of a tall matrix, G = A^T A (A k x n, n small: the lights or views of a BTF), the
// product that dominates a model build. OpenBLAS's ssyrk reaches about 55% of its own GEMM peak
// at n = 81 (61 of 112 GFLOP/s per core on AVX2, whatever k); a dot-product kernel with 3 x 3
// tiles over blocks of 1024 rows reads A's columns in place, needs no packing and wastes 2% on
// the diagonal, and reaches about 90 (docs/model-performance.md). It runs where the CPU has AVX2
// and FMA (checked at run time, so the binary stays baseline x86-64); elsewhere OpenBLAS does. A
// 16-lane AVX-512 version was slower in the build's loop (docs/model-performance.md).
#include <string>
#include <vector>

#include "model/tensor.hpp"

namespace btfkit::model {

// C (n x n, column-major, its lower triangle written) = A^T A, A k x n with leading dimension
// lda (>= k). Float products summed in float (8 lanes, blocks of 1024 rows), as BLAS does; sum
// chunks of rows in double for long sums (model/tensor.cpp).
// Runs the best kernel this CPU has (best_gram_kernel).
void gram_lower_tn(Index n, Index k, const float* A, Index lda, float* C);

enum class GramKernel { OpenBlas, Avx2Fma };
// The kernels this CPU runs, OpenBLAS first and the best last.
std::vector<GramKernel> gram_kernels_here();
GramKernel best_gram_kernel();
// One kernel by name (tests and benchmarks compare them); it must be in gram_kernels_here().
void gram_lower_tn(GramKernel kernel, Index n, Index k, const float* A, Index lda, float* C);

// "avx2-fma" (btfkit's kernel) or "openblas" (cblas_ssyrk).
std::string gram_kernel_name(GramKernel kernel);
std::string gram_kernel_name();  // what gram_lower_tn runs here

}  // namespace btfkit::model
