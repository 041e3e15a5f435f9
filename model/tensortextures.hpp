#pragma once
// The TensorTextures decomposition of a BTF data tensor D (texels x illuminations x views):
//   D ~ T x_illum U_illum x_view U_view,   T = D x_illum U_illum^T x_view U_view^T
// T is the TensorTextures basis of the seed talk (T = Z x_texels U_texels), computed without
// ever decomposing the texel mode: only the illumination and view Gram matrices (small, summed in
// double over the texels) are decomposed.
//
// Methods: "hosvd" (both mode matrices from D's Grams), "sthosvd" (sequentially truncated: the
// mode that shrinks most first, the next Gram from the already projected tensor; its error is
// exactly the sum of the discarded energies), "hooi" (N-mode orthogonal iteration from the
// ST-HOSVD start; the error never increases).
#include <string>
#include <vector>

#include "model/nmode_svd.hpp"

namespace btfkit::model {

enum class Method { Hosvd, StHosvd, Hooi };
Method parse_method(const std::string& name);  // "hosvd", "sthosvd", "hooi"; throws Error

struct DecompositionOptions {
  Method method = Method::StHosvd;
  // Fixed ranks (0 = keep all) or, when target_error > 0, the smallest ranks whose discarded
  // energy per mode is at most target_error^2 ||D||^2 / 2 (TuckerMPI's rule; the relative
  // error is then at most target_error).
  Index illum_rank = 0, view_rank = 0;
  double target_error = 0;
  int hooi_iterations = 10;
  double hooi_tolerance = 1e-7;  // stop when the relative error improves by less
};

struct TensorTextures {
  Tensor basis;                 // T: texels x R_illum x R_view
  MatrixXf U_illum, U_view;     // L x R_illum, V x R_view, orthonormal columns
  std::vector<double> illum_singular_values, view_singular_values;  // all, descending
  double relative_error = 0;    // ||D - T x U_illum x U_view|| / ||D||, from the energies
  std::vector<double> hooi_errors;  // relative error after each HOOI sweep (HOOI only)
};

// D must have 3 modes (texels, illuminations, views).
TensorTextures decompose(const Tensor& D, const DecompositionOptions& options);

// T x_illum U_illum x_view U_view: the model's reconstruction of every sampled image.
Tensor reconstruct(const TensorTextures& model);

// Smallest rank whose discarded energy (sum of squares of the singular values beyond it) is at
// most `budget` (an energy, not an error).
Index rank_for_energy(const std::vector<double>& singular_values, double budget);

}  // namespace btfkit::model
