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
//
// Optionally the texel mode is truncated as well, last (ST-HOSVD order, after the method's
// illumination and view matrices): U_texel spans the leading left singular vectors of T's texel
// unfolding, found from its small (R_illum R_view)^2 column Gram, and the model keeps the core
// Z = T x_texels U_texel^T instead of T (T ~ Z x_texels U_texel).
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
  Index texel_rank = 0;          // 0 = keep the texel mode whole (the talk's TensorTextures)
  bool truncate_texels = false;  // with target_error: truncate the texel mode too (budget / 3)
};

struct TensorTextures {
  // T: texels x R_illum x R_view; when the texel mode is truncated, the core Z: R_texel x
  // R_illum x R_view, with T ~ Z x_texels U_texel.
  Tensor basis;
  MatrixXf U_illum, U_view;     // L x R_illum, V x R_view, orthonormal columns
  MatrixXf U_texel;             // texels x R_texel, orthonormal columns; empty: not truncated
  std::vector<double> illum_singular_values, view_singular_values;  // all, descending
  // Of T's texel unfolding (all R_illum R_view of them); empty when the texel mode is whole.
  std::vector<double> texel_singular_values;
  double relative_error = 0;    // ||D - T x U_illum x U_view|| / ||D||, from the energies
  std::vector<double> hooi_errors;  // relative error after each HOOI sweep (HOOI only)

  bool texels_truncated() const { return U_texel.size() > 0; }
  Index texels() const { return texels_truncated() ? U_texel.rows() : basis.dim(0); }
  Index storage_floats() const { return basis.size() + U_illum.size() + U_view.size() + U_texel.size(); }
};

// D must have 3 modes (texels, illuminations, views).
TensorTextures decompose(const Tensor& D, const DecompositionOptions& options);

// T x_illum U_illum x_view U_view (T = Z x_texels U_texel if truncated): the model's
// reconstruction of every sampled image.
Tensor reconstruct(const TensorTextures& model);

// Smallest rank whose discarded energy (sum of squares of the singular values beyond it) is at
// most `budget` (an energy, not an error).
Index rank_for_energy(const std::vector<double>& singular_values, double budget);

}  // namespace btfkit::model
