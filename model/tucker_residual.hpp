#pragma once
// The squared residual of a model against its data, ||D - C x_illum U_illum x_view U_view||^2,
// in two ways (docs/model.md, "How the error is computed"):
// - directly: the model reconstructed block by block of texel rows (in float, as `reconstruct`
//   does), the differences squared and summed in double. Good to ~1e-8 of the squared error,
//   at the cost of a reconstruction (the flops of the first projection, and a read of D);
// - from energies: ||D||^2 - ||C||^2, corrected for the float mode matrices' departure from
//   orthonormality. No pass over D, but the float core's rounding moves ||C||^2 by about
//   eps sqrt(R) / sqrt(size of C) of ||D||^2: ~5e-9 for a core of 1e5 values (1e-4 of the squared
//   error at a relative error of 7e-3), ~5e-10 for a BTF's 1e7.
// decompose() computes it directly for HOOI's sweeps and for data of at most
// kDirectResidualValues values, from energies above that.
#include "model/tensor.hpp"

namespace btfkit::model {

inline constexpr Index kDirectResidualValues = Index(1) << 26;  // 256 MiB of floats

// D: texels x lights x views (whole, or the texel rows of one block), C: the same texel rows x
// R_illum x R_view. An empty mode matrix (0 x 0) stands for the identity: C keeps that mode
// whole (a partial projection). Parallel over blocks of texel rows (threads 0 = all cores).
double residual_squares(const Tensor& D, const Tensor& C, const MatrixXf& U_illum, const MatrixXf& U_view, int threads = 0);

// The same from energies, for C = D x_illum U_illum^T x_view U_view^T and total = ||D||^2 (in
// double): with E_n = U_n^T U_n - I,
//   ||D - C x U||^2 = ||D||^2 - 2 <D x U^T, C> + ||C x U||^2
//                   = ||D||^2 - ||C||^2 + sum_n tr(E_n Gram_n(C)) + O(E^2),
// ||C||^2 summed in double, the Grams (which only multiply E ~ 1e-7) on the float kernels.
double energy_residual_squares(double total, const Tensor& C, const MatrixXf& U_illum, const MatrixXf& U_view);

// Sum of squares, every product and sum in double, in parallel chunks (a pass over the tensor).
double sum_of_squares(const Tensor& t);

}  // namespace btfkit::model
