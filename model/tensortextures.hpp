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
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "model/nmode_svd.hpp"
#include "model/texel_block_source.hpp"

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
  int hooi_iterations = 100;     // at most this many sweeps
  // Stop when a sweep improves the relative error by less than this fraction of it. HOOI
  // converges linearly, often slowly: the gain still to come is many times the last sweep's.
  double hooi_tolerance = 1e-8;
  Index texel_rank = 0;          // 0 = keep the texel mode whole (the talk's TensorTextures)
  bool truncate_texels = false;  // with target_error: truncate the texel mode too (budget / 3)
};

struct TensorTextures {
  // T: texels x R_illum x R_view; when the texel mode is truncated, the core Z: R_texel x
  // R_illum x R_view, with T ~ Z x_texels U_texel.
  Tensor basis;
  MatrixXf U_illum, U_view;     // L x R_illum, V x R_view, orthonormal columns
  MatrixXf U_texel;             // texels x R_texel, orthonormal columns; empty: not truncated
  // All, descending: the spectra the method truncated. HOSVD: both of D. ST-HOSVD and HOOI: the
  // first mode's of D, the second's of D projected onto the first mode's matrix.
  std::vector<double> illum_singular_values, view_singular_values;
  // Of T's texel unfolding (all R_illum R_view of them); empty when the texel mode is whole.
  std::vector<double> texel_singular_values;
  // ||D - T x U_illum x U_view|| / ||D||: the residual computed directly (model/tucker_residual)
  double relative_error = 0;
  std::vector<double> hooi_errors;  // relative error after each HOOI sweep kept (HOOI only)
  bool hooi_converged = false;      // HOOI: the last sweep gained less than the tolerance

  bool texels_truncated() const { return U_texel.size() > 0; }
  Index texels() const { return texels_truncated() ? U_texel.rows() : basis.dim(0); }
  Index storage_floats() const { return basis.size() + U_illum.size() + U_view.size() + U_texel.size(); }
};

// D must have 3 modes (texels, illuminations, views).
TensorTextures decompose(const Tensor& D, const DecompositionOptions& options);

// Out of core: the same decomposition (hosvd or sthosvd; HOOI is refused), reading D from a
// source one block of texel rows at a time, never holding it: one pass for the Grams (the
// first mode's only for a fixed-rank sthosvd), for sthosvd one for the second mode's Gram of
// the partly projected blocks, and one that projects each block into its rows of T. The passes and their bytes: docs/model-performance.md.
struct StreamingOptions {
  Index block_rows = 65536;  // texel rows per block: a block is block_rows x lights x views floats
  // The largest T allowed (texels x R_illum x R_view floats), in bytes, checked as soon as the
  // ranks are known, before T is allocated (0: any). A memory limit's share for the model.
  double max_basis_bytes = 0;
  // After each block: the pass (1-based) of `passes`, its name, and the texel rows done in it.
  std::function<void(int pass, int passes, const std::string& name, Index rows_done)> progress;
  // Across processes (btfkit-mpi): the source is this process's slab of texel rows. `sum` makes
  // a matrix the sum of its values over all processes (MPI_Allreduce); `gather` collects the
  // slabs of T into the whole T on the first process and says whether this is it. The others
  // then return their slab's T, without the error or a texel truncation. Empty: one process.
  std::function<void(MatrixXd&)> sum;
  std::function<bool(Tensor& basis)> gather;
  // ST-HOSVD: a folder for a scratch file of D projected onto the first mode (pass 2 writes it,
  // r/I of D, so pass 3 reads that instead of D and does the second product only: the same
  // floats). Empty: pass 3 reads the source again.
  std::filesystem::path scratch_dir;
};
TensorTextures decompose_streamed(TexelBlockSource& D, const DecompositionOptions& options,
                                  const StreamingOptions& streaming);

// T x_illum U_illum x_view U_view (T = Z x_texels U_texel if truncated): the model's
// reconstruction of every sampled image.
Tensor reconstruct(const TensorTextures& model);

// Smallest rank whose discarded energy (sum of squares of the singular values beyond it) is at
// most `budget` (an energy, not an error).
Index rank_for_energy(const std::vector<double>& singular_values, double budget);

}  // namespace btfkit::model
