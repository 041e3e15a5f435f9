#pragma once
// How well a TensorTextures model reproduces the data it was built from and predicts directions it
// was not built from (btfkit eval, the report; docs/model.md, "Evaluation"):
// - the RMSE of its reconstruction of every sampled image, against PCA at matched storage
//   (model/pca.hpp);
// - leave one out: lights, then views, spread over their indices, one at a time: the model is
//   rebuilt without it at the same ranks and the left-out slice predicted by interpolation;
// - a second capture at new directions: each of its images predicted by interpolation and, for
//   comparison, from the nearest sampled light and view.
// Every figure counts measured values only (model/measured_values.hpp): not the cells without an
// image, not masked texels, in the data and in the held-out "truth" alike, since both hold
// filled values there. Each says how many values it scored and what fraction of the values it
// covers were filled. RMSE is in the data's units (the RMS over the values scored); PSNR against
// a peak (peak_of).
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "model/btf_data.hpp"
#include "model/measured_values.hpp"
#include "model/model_file.hpp"
#include "model/tensor.hpp"

namespace btfkit::model {

struct EvaluationOptions {
  // Lights and views to leave out, one at a time each (held_out_indices): at most the count
  // less 3 of either (none with 3 or fewer). 0: no leave-one-out test.
  int holdout = 4;
  // What errors call the data (btfkit eval: its INPUT).
  std::string data_name = "the data";
  void validate() const;  // throws Error
};

// What a figure scored: the measured values, and the fraction of the values it covers that were
// filled (not scored).
struct Coverage {
  Index measured_values = 0;
  double filled_fraction = 0;
};

struct Score {
  double rmse = 0, psnr_db = 0;
  Index storage_floats = 0;
  Coverage coverage;  // of the whole data tensor
};

struct PcaScore {
  double rmse = 0, psnr_db = 0;
  Index storage_floats = 0;  // components (texels + images)
  Index components = 0;      // pca_components_for_storage at the model's storage
};

struct ImageScore {  // one sampled image with a measured value
  Index light = 0, view = 0;
  double tensortextures_rmse = 0, pca_rmse = 0;  // over its measured texels
  Index measured_values = 0;
};

struct HeldOutSlice {  // one light or view left out
  Index index = 0;
  double rmse = NAN;     // over the measured values of every image of the other mode (NaN: none)
  bool clamped = false;  // some direction predicted lay outside the remaining sampled ones
  Coverage coverage;     // of the slice
};

struct HeldOut {
  // Over the slices' measured values (RMS); NaN and inf when none.
  double rmse = 0, psnr_db = 0;
  Coverage coverage;  // of the slices left out
  std::vector<HeldOutSlice> slices;
};

struct NovelImage {
  Index light = 0, view = 0;            // cell of the novel capture
  Eigen::Vector3d light_dir, view_dir;  // its directions
  double rmse = 0, nearest_rmse = 0;    // predicted by interpolation / by the nearest pair
  bool clamped = false;                 // outside the sampled directions
  Index measured_values = 0;
};

struct NovelEvaluation {
  std::string input;  // the name it was given (evaluate_novel's `name`)
  long images = 0, clamped = 0;
  double rmse = 0, psnr_db = 0;  // RMS over the images' measured values
  double nearest_rmse = 0, nearest_psnr_db = 0;
  Coverage coverage;  // of the novel capture's tensor
  std::vector<NovelImage> per_image;  // the cells with an image, view-major
};

struct Evaluation {
  double peak = 1;              // PSNR's peak (peak_of)
  std::string units = "value";  // the data's (BtfData::units)
  Index images = 0;             // lights x views (sampled or not)
  Score tensortextures;         // over the sampled images; storage: the model's floats
  PcaScore pca;
  std::vector<ImageScore> per_image;  // the sampled images, view-major
  HeldOut held_out_lights, held_out_views;
  std::optional<NovelEvaluation> novel;  // not set by evaluate: evaluate_novel's
};

// The data against the model built from it. Throws Error "eval: the model's shape does not match
// <data_name> (was it built from it?)" when its texels, lights or views differ; Error when its
// `present` is not one per cell.
Evaluation evaluate(const Model& model, const BtfData& data, const EvaluationOptions& options = {});

// Every image of a second capture of the material (`novel`, its cells with data.present), at
// directions the model was not built from. Throws Error naming `name` when its textures' size
// differs from the model's, its `present` is not one per cell, or it has no images.
NovelEvaluation evaluate_novel(const Model& model, const BtfData& novel, const std::string& name, double peak);

// PSNR's peak: 1 for values of full scale and for reflectance (a white diffuser); for radiance
// per microsecond ("value_per_us", merged brackets), which has no full scale, the data's largest
// value (1 if none is positive).
double peak_of(const BtfData& data);
// 20 log10(peak / rmse); infinity for rmse 0 (and for NaN).
double psnr(double rmse, double peak);

// The index of the direction nearest `direction` (largest dot product; the first of equals).
// Throws Error if there are none.
Index nearest_direction(const std::vector<Eigen::Vector3d>& directions, const Eigen::Vector3d& direction);

// The indices left out of `n` lights or views: count = min(holdout, n - 3) of them (none if that
// is < 1), the h-th at floor(h n / count) + floor(n / (2 count)): the middles of count equal runs.
std::vector<Index> held_out_indices(Index n, int holdout);

// D without one slice of mode 1 (a light) or 2 (a view).
Tensor drop_slice(const Tensor& D, size_t mode, Index which);

// The model rebuilt from D (the data `model` was built from) without light (mode 1) or view
// (mode 2) `which`: at the same ranks (at most the remaining count; the texel rank if truncated),
// with the model's directions but that one (so indices past `which` shift down by one).
Model held_out_model(const Model& model, const Tensor& D, size_t mode, Index which);
// Leave that light or view out (held_out_model) and predict its slice for every image of the
// other mode by interpolation, scored on the slice's measured values.
HeldOutSlice held_out_error(const Model& model, const Tensor& D, const MeasuredValues& measured, size_t mode, Index which);

// What `btfkit eval --json` prints: the names are the command's arguments.
struct EvaluationSources {
  std::string model, input, directions;
};
nlohmann::json to_json(const Evaluation& evaluation, const EvaluationSources& sources);
nlohmann::json to_json(const NovelEvaluation& novel);

}  // namespace btfkit::model
