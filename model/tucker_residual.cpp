#include "model/tucker_residual.hpp"

#include <algorithm>

#include "core/error.hpp"
#include "core/parallel.hpp"

namespace btfkit::model {

double residual_squares(const Tensor& D, const Tensor& C, const MatrixXf& U_illum, const MatrixXf& U_view, int threads) {
  auto fits = [&](const MatrixXf& U, size_t mode) {
    return U.size() == 0 ? C.dim(mode) == D.dim(mode) : C.dim(mode) == U.cols() && U.rows() == D.dim(mode);
  };
  if (D.modes() != 3 || C.modes() != 3 || C.dim(0) != D.dim(0) || !fits(U_illum, 1) || !fits(U_view, 2))
    throw Error("residual: the model's shapes do not match the data's");
  const Index T = D.dim(0), L = D.dim(1), V = D.dim(2), rl = C.dim(1), rv = C.dim(2);
  if (T == 0) return 0.0;
  // Blocks of about 2^21 reconstructed floats (8 MiB per worker).
  const Index rows = std::clamp<Index>((Index(1) << 21) / std::max<Index>(1, L * V), 1, T);
  const Index blocks = (T + rows - 1) / rows;
  std::vector<double> part(size_t(blocks), 0.0);
  parallel_for(size_t(blocks), threads, [&](size_t b) {
    const Index first = Index(b) * rows, n = std::min(rows, T - first);
    Tensor Cb = Tensor::uninitialized({n, rl, rv});
    for (Index c = 0; c < rl * rv; ++c) std::copy_n(C.data() + first + c * T, n, Cb.data() + c * n);
    if (U_illum.size() > 0) Cb = mode_product(Cb, U_illum, 1, 1);
    const Tensor R = U_view.size() > 0 ? mode_product(Cb, U_view, 2, 1) : std::move(Cb);  // n x L x V
    double sum = 0;
    for (Index c = 0; c < L * V; ++c) {
      const Eigen::Map<const Eigen::VectorXf> d(D.data() + first + c * T, n), r(R.data() + c * n, n);
      sum += (d.cast<double>() - r.cast<double>()).squaredNorm();
    }
    part[b] = sum;
  });
  double sum = 0;
  for (double p : part) sum += p;
  return sum;
}

double sum_of_squares(const Tensor& t) {
  constexpr Index kChunk = 1 << 20;
  const Index chunks = (t.size() + kChunk - 1) / kChunk;
  std::vector<double> part(size_t(chunks), 0.0);
  parallel_for(size_t(chunks), 0, [&](size_t c) {
    const Index lo = Index(c) * kChunk, hi = std::min(t.size(), lo + kChunk);
    // Eigen's reduction runs on vector lanes (a plain loop's one double sum would be latency-bound).
    part[c] = Eigen::Map<const Eigen::VectorXf>(t.data() + lo, hi - lo).cast<double>().squaredNorm();
  });
  double e = 0;
  for (double p : part) e += p;
  return e;
}

namespace {
// U^T U - I in double: how far a float mode matrix is from orthonormal.
MatrixXd orthonormality_defect(const MatrixXf& U) {
  const MatrixXd Ud = U.cast<double>();
  return Ud.transpose() * Ud - MatrixXd::Identity(U.cols(), U.cols());
}
}  // namespace

double energy_residual_squares(double total, const Tensor& C, const MatrixXf& U_illum, const MatrixXf& U_view) {
  const ModeGrams12 g = mode_grams_12(C);
  return total - sum_of_squares(C) + orthonormality_defect(U_illum).cwiseProduct(g.mode1).sum() +
         orthonormality_defect(U_view).cwiseProduct(g.mode2).sum();
}

}  // namespace btfkit::model
