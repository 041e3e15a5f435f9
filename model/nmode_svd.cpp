#include "model/nmode_svd.hpp"

#include <cmath>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include "core/error.hpp"

namespace btfkit::model {

NModeSvd hosvd_textbook(const Tensor& D) {
  NModeSvd out;
  std::vector<MatrixXf> U;
  for (size_t n = 0; n < D.modes(); ++n) {
    const Eigen::MatrixXd Dn = unfold(D, n).cast<double>();
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(Dn, Eigen::ComputeFullU);
    ModeBasis b;
    b.U = svd.matrixU().cast<float>();
    for (Index k = 0; k < svd.singularValues().size(); ++k) b.singular_values.push_back(svd.singularValues()(k));
    b.singular_values.resize(size_t(D.dim(n)), 0.0);  // rank-deficient unfoldings: zeros
    U.push_back(b.U);
    out.modes.push_back(std::move(b));
  }
  out.core = project_all(D, U);
  return out;
}

ModeBasis mode_basis_from_gram(const MatrixXd& gram) {
  Eigen::SelfAdjointEigenSolver<MatrixXd> es(gram);
  if (es.info() != Eigen::Success) throw Error("N-mode SVD: eigen-decomposition of a Gram matrix failed");
  const Index n = gram.rows();
  ModeBasis b;
  b.U.resize(n, n);
  for (Index k = 0; k < n; ++k) {  // Eigen sorts ascending; the basis wants descending
    b.U.col(k) = es.eigenvectors().col(n - 1 - k).cast<float>();
    b.singular_values.push_back(std::sqrt(std::max(0.0, es.eigenvalues()(n - 1 - k))));
  }
  return b;
}

Tensor multiply_all(const Tensor& Z, const std::vector<MatrixXf>& U) {
  Tensor t = Z;
  for (size_t n = 0; n < U.size(); ++n) t = mode_product(t, U[n], n);
  return t;
}

Tensor project_all(const Tensor& D, const std::vector<MatrixXf>& U) {
  Tensor t = D;
  for (size_t n = 0; n < U.size(); ++n) t = mode_product(t, U[n].transpose(), n);
  return t;
}

double relative_error(const Tensor& A, const Tensor& B) {
  if (A.shape() != B.shape()) throw Error("relative_error: shapes differ");
  double num = 0, den = 0;
  for (Index k = 0; k < A.size(); ++k) {
    const double d = double(A.data()[k]) - B.data()[k];
    num += d * d;
    den += double(B.data()[k]) * B.data()[k];
  }
  return den > 0 ? std::sqrt(num / den) : std::sqrt(num);
}

}  // namespace btfkit::model
