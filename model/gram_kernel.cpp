#include "model/gram_kernel.hpp"

#include <immintrin.h>

#include <algorithm>

#include "model/blas.hpp"

namespace btfkit::model {
namespace {

constexpr Index kRowBlock = 1024;  // rows per block: 3 + 3 columns of it stay in L1/L2 (measured best)

__attribute__((target("avx2,fma"))) inline float horizontal_sum(__m256 v) {
  __m128 s = _mm_add_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps(v, 1));
  s = _mm_add_ps(s, _mm_movehl_ps(s, s));
  s = _mm_add_ss(s, _mm_movehdup_ps(s));
  return _mm_cvtss_f32(s);
}

// Columns i and j of A over rows [r0, r1), r1 - r0 a multiple of 8.
__attribute__((target("avx2,fma"))) inline float dot(const float* a, const float* b, Index r0, Index r1) {
  __m256 s = _mm256_setzero_ps();
  for (Index r = r0; r < r1; r += 8) s = _mm256_fmadd_ps(_mm256_loadu_ps(a + r), _mm256_loadu_ps(b + r), s);
  return horizontal_sum(s);
}

__attribute__((target("avx2,fma"))) void gram_avx2(Index n, Index k, const float* A, Index lda, float* C) {
  for (Index j = 0; j < n; ++j) std::fill(C + j + n * j, C + n * (j + 1), 0.0f);
  const Index k8 = k / 8 * 8, n3 = n / 3 * 3;
  for (Index r0 = 0; r0 < k8; r0 += kRowBlock) {
    const Index r1 = std::min(k8, r0 + kRowBlock);
    // 3 x 3 tiles of the lower triangle: nine 8-lane sums, six column loads per nine FMAs.
    for (Index i0 = 0; i0 < n3; i0 += 3) {
      const float *a0 = A + lda * i0, *a1 = a0 + lda, *a2 = a1 + lda;
      for (Index j0 = 0; j0 <= i0; j0 += 3) {
        const float *b0 = A + lda * j0, *b1 = b0 + lda, *b2 = b1 + lda;
        __m256 c00 = _mm256_setzero_ps(), c01 = c00, c02 = c00, c10 = c00, c11 = c00, c12 = c00, c20 = c00,
               c21 = c00, c22 = c00;
        for (Index r = r0; r < r1; r += 8) {
          const __m256 x0 = _mm256_loadu_ps(a0 + r), x1 = _mm256_loadu_ps(a1 + r), x2 = _mm256_loadu_ps(a2 + r);
          __m256 y = _mm256_loadu_ps(b0 + r);
          c00 = _mm256_fmadd_ps(x0, y, c00);
          c10 = _mm256_fmadd_ps(x1, y, c10);
          c20 = _mm256_fmadd_ps(x2, y, c20);
          y = _mm256_loadu_ps(b1 + r);
          c01 = _mm256_fmadd_ps(x0, y, c01);
          c11 = _mm256_fmadd_ps(x1, y, c11);
          c21 = _mm256_fmadd_ps(x2, y, c21);
          y = _mm256_loadu_ps(b2 + r);
          c02 = _mm256_fmadd_ps(x0, y, c02);
          c12 = _mm256_fmadd_ps(x1, y, c12);
          c22 = _mm256_fmadd_ps(x2, y, c22);
        }
        float* c = C + i0 + n * j0;  // C(i0 + p, j0 + q) = c[p + n q]
        c[0] += horizontal_sum(c00);
        c[1] += horizontal_sum(c10);
        c[2] += horizontal_sum(c20);
        c[n + 1] += horizontal_sum(c11);
        c[n + 2] += horizontal_sum(c21);
        c[2 * n + 2] += horizontal_sum(c22);
        if (j0 < i0) {  // off the diagonal: the tile's upper part is in the lower triangle too
          c[n] += horizontal_sum(c01);
          c[2 * n] += horizontal_sum(c02);
          c[2 * n + 1] += horizontal_sum(c12);
        }
      }
    }
    // The last n mod 3 rows of the triangle, one dot product each.
    for (Index i = n3; i < n; ++i)
      for (Index j = 0; j <= i; ++j) C[i + n * j] += dot(A + lda * i, A + lda * j, r0, r1);
  }
  // The last k mod 8 rows.
  for (Index r = k8; r < k; ++r)
    for (Index j = 0; j < n; ++j) {
      const float b = A[r + lda * j];
      for (Index i = j; i < n; ++i) C[i + n * j] += A[r + lda * i] * b;
    }
}

}  // namespace

std::vector<GramKernel> gram_kernels_here() {
  std::vector<GramKernel> here{GramKernel::OpenBlas};
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) here.push_back(GramKernel::Avx2Fma);
  return here;
}

GramKernel best_gram_kernel() {
  static const GramKernel best = gram_kernels_here().back();
  return best;
}

void gram_lower_tn(GramKernel kernel, Index n, Index k, const float* A, Index lda, float* C) {
  switch (kernel) {
    case GramKernel::Avx2Fma: gram_avx2(n, k, A, lda, C); return;
    case GramKernel::OpenBlas: break;
  }
  if (k > 0)
    blas::syrk_lower_tn(n, k, A, lda, C);
  else
    for (Index j = 0; j < n; ++j) std::fill(C + j + n * j, C + n * (j + 1), 0.0f);
}

void gram_lower_tn(Index n, Index k, const float* A, Index lda, float* C) {
  gram_lower_tn(best_gram_kernel(), n, k, A, lda, C);
}

std::string gram_kernel_name(GramKernel kernel) {
  switch (kernel) {
    case GramKernel::Avx2Fma: return "avx2-fma";
    case GramKernel::OpenBlas: break;
  }
  return "openblas";
}

std::string gram_kernel_name() {
  return gram_kernel_name(best_gram_kernel());
}

}  // namespace btfkit::model
