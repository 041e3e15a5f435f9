#pragma once
// The N-mode SVD of the seed talk (De Lathauwer's HOSVD): U_n the left singular vectors of each
// unfolding D_(n), core Z = D x_1 U_1^T x_2 U_2^T ... x_N U_N^T, so D = Z x_1 U_1 ... x_N U_N.
// `hosvd_textbook` forms the unfoldings and is for small tensors and tests; `mode_basis_from_gram`
// is the same mode matrix from a Gram matrix (accumulated without an unfolding), the efficient
// route for the illumination and view modes.
#include <vector>

#include "model/tensor.hpp"

namespace btfkit::model {

struct ModeBasis {
  MatrixXf U;                          // I_n x I_n (or x rank), orthonormal columns
  std::vector<double> singular_values;  // all of them, descending
};

struct NModeSvd {
  Tensor core;                  // Z
  std::vector<ModeBasis> modes;  // U_1 ... U_N
};

// Textbook N-mode SVD at full rank (JacobiSVD of each unfolding).
NModeSvd hosvd_textbook(const Tensor& D);

// U_n and the singular values of D_(n) from G = D_(n) D_(n)^T (double): eigenvectors by
// descending eigenvalue, sigma = sqrt(max(eigenvalue, 0)).
ModeBasis mode_basis_from_gram(const MatrixXd& gram);

// Z x_1 U_1 x_2 U_2 ... (the reconstruction), and D x_1 U_1^T ... (the core).
Tensor multiply_all(const Tensor& Z, const std::vector<MatrixXf>& U);
Tensor project_all(const Tensor& D, const std::vector<MatrixXf>& U);

// ||A - B||_F / ||B||_F.
double relative_error(const Tensor& A, const Tensor& B);

}  // namespace btfkit::model
