#include "model/pca.hpp"

#include <cmath>

#include <Eigen/Eigenvalues>

#include "core/error.hpp"

namespace btfkit::model {

PcaModel fit_pca(const Tensor& D, Index k) {
  const Index T = D.dim(0), N = D.size() / T;
  if (k < 1 || k > N) throw Error("PCA: components must be between 1 and the number of images");
  const Eigen::Map<const MatrixXf> X(D.data(), T, N);
  MatrixXd G = MatrixXd::Zero(N, N);
  constexpr Index kChunk = 1024;  // float GEMM over short row chunks, summed in double
  for (Index r = 0; r < T; r += kChunk) {
    const auto rows = X.middleRows(r, std::min(kChunk, T - r));
    G += (rows.transpose() * rows).cast<double>();
  }
  Eigen::SelfAdjointEigenSolver<MatrixXd> es(G);
  if (es.info() != Eigen::Success) throw Error("PCA: eigen-decomposition failed");
  PcaModel p;
  double total = 0, kept = 0;
  for (Index i = N - 1; i >= 0; --i) {
    const double lambda = std::max(0.0, es.eigenvalues()(i));
    p.singular_values.push_back(std::sqrt(lambda));
    total += lambda;
    if (N - 1 - i < k) kept += lambda;
  }
  // V: the top k eigenvectors; basis = X V S^-1 (orthonormal), coeffs = S V^T = basis^T X.
  MatrixXf V(N, k);
  for (Index c = 0; c < k; ++c) V.col(c) = es.eigenvectors().col(N - 1 - c).cast<float>();
  p.basis = X * V;
  for (Index c = 0; c < k; ++c) {
    const float s = float(p.singular_values[size_t(c)]);
    if (s > 0) p.basis.col(c) /= s;
  }
  p.coeffs = p.basis.transpose() * X;
  p.relative_error = total > 0 ? std::sqrt(std::max(0.0, total - kept) / total) : 0.0;
  return p;
}

Tensor reconstruct(const PcaModel& p, const std::vector<Index>& shape) {
  Tensor out(shape);
  Eigen::Map<MatrixXf>(out.data(), p.basis.rows(), p.coeffs.cols()) = p.basis * p.coeffs;
  return out;
}

Index pca_components_for_storage(Index texels, Index images, Index floats) {
  return std::max<Index>(1, std::min(images, floats / (texels + images)));
}

}  // namespace btfkit::model
