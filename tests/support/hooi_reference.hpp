#pragma once
// An independent HOOI for the tests: everything in double (the data, the projections, the
// Grams, the mode matrices), the unfoldings written out with Eigen, iterated until the error
// stops moving at double precision. Its error is ||D||^2 - ||core||^2 with mode matrices
// orthonormal to 1e-15, so good to about 1e-12 relative at the errors the tests use.
#include <cmath>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include "model/tensor.hpp"

namespace btfkit::test {

struct HooiReference {
  Eigen::MatrixXd U_illum, U_view;
  double relative_error = 0;
  int sweeps = 0;
};

namespace hooi_reference_detail {
// The leading `rank` eigenvectors of a symmetric matrix (descending eigenvalue).
inline Eigen::MatrixXd leading(const Eigen::MatrixXd& gram, Eigen::Index rank) {
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(gram);
  return es.eigenvectors().rightCols(rank).rowwise().reverse();
}
}  // namespace hooi_reference_detail

// D: texels x lights x views. Starts from the HOSVD's mode matrices.
inline HooiReference hooi_reference(const model::Tensor& Df, Eigen::Index rl, Eigen::Index rv, int max_sweeps = 2000) {
  using Eigen::MatrixXd;
  using hooi_reference_detail::leading;
  const Eigen::Index T = Df.dim(0), L = Df.dim(1), V = Df.dim(2);
  // (T L) x V: row t + T l, column v (the buffer's layout).
  const MatrixXd D = Eigen::Map<const Eigen::MatrixXf>(Df.data(), T * L, V).cast<double>();
  const double total = D.squaredNorm();
  auto gram_illum = [&](const MatrixXd& Uv) {  // of D x_view Uv^T, mode lights
    const MatrixXd Y = D * Uv;                 // (T L) x rv
    MatrixXd G = MatrixXd::Zero(L, L);
    for (Eigen::Index r = 0; r < Y.cols(); ++r) {
      const Eigen::Map<const MatrixXd> slice(Y.col(r).data(), T, L);
      G.noalias() += slice.transpose() * slice;
    }
    return G;
  };
  auto project_illum = [&](const MatrixXd& Ul) {  // D x_illum Ul^T as (T rl) x V
    MatrixXd W(T * Ul.cols(), V);
    for (Eigen::Index v = 0; v < V; ++v) {
      const Eigen::Map<const MatrixXd> slice(D.col(v).data(), T, L);
      const MatrixXd P = slice * Ul;  // T x rl
      W.col(v) = Eigen::Map<const Eigen::VectorXd>(P.data(), P.size());
    }
    return W;
  };
  HooiReference h;
  h.U_view = leading(D.transpose() * D, rv);
  h.U_illum = leading(gram_illum(MatrixXd::Identity(V, V)), rl);
  double previous = 2;
  for (h.sweeps = 0; h.sweeps < max_sweeps; ++h.sweeps) {
    h.U_illum = leading(gram_illum(h.U_view), rl);
    const MatrixXd W = project_illum(h.U_illum);
    h.U_view = leading(W.transpose() * W, rv);
    const double core = (W * h.U_view).squaredNorm();
    h.relative_error = std::sqrt(std::max(0.0, total - core) / total);
    if (previous - h.relative_error < 1e-15) break;
    previous = h.relative_error;
  }
  return h;
}

// ||D - D x_illum P_illum x_view P_view|| / ||D|| for the projectors U U^T of the given mode
// matrices, every product in double: the brute-force residual.
inline double projection_residual(const model::Tensor& Df, const Eigen::MatrixXd& Ul, const Eigen::MatrixXd& Uv) {
  using Eigen::MatrixXd;
  const Eigen::Index T = Df.dim(0), L = Df.dim(1), V = Df.dim(2);
  const MatrixXd D = Eigen::Map<const Eigen::MatrixXf>(Df.data(), T * L, V).cast<double>();
  const MatrixXd Pl = Ul * Ul.transpose(), Pv = Uv * Uv.transpose();
  const MatrixXd Dv = D * Pv;
  double residual = 0;
  for (Eigen::Index v = 0; v < V; ++v) {
    const Eigen::Map<const MatrixXd> slice(Dv.col(v).data(), T, L), orig(D.col(v).data(), T, L);
    residual += (orig - slice * Pl).squaredNorm();
  }
  return std::sqrt(residual / D.squaredNorm());
}

}  // namespace btfkit::test
