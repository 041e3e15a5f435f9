#pragma once
// Synthesis from a TensorTextures model (the seed talk): d = T x_illum l^T x_view v^T, with l and
// v the blended rows of U_illum and U_view for the wanted light and view directions; with a
// truncated texel mode d = U_texel (Z x_illum l^T x_view v^T).
#include <Eigen/Core>

#include "core/image.hpp"
#include "model/direction_interpolation.hpp"
#include "model/model_file.hpp"

namespace btfkit::model {

class Synthesizer {
 public:
  explicit Synthesizer(const Model& model);  // keeps a reference: the model must outlive it

  // The texture for a view and a light direction (unit, sample frame). `clamped`, if given, is
  // set when either lies outside the sampled directions (see DirectionInterpolator).
  Image render(const Eigen::Vector3d& view_dir, const Eigen::Vector3d& light_dir, bool* clamped = nullptr) const;
  // The texture for coefficient vectors directly (rows of the U's for sampled directions).
  Image render(const Eigen::VectorXf& light_coeffs, const Eigen::VectorXf& view_coeffs) const;

 private:
  const Model& model_;
  DirectionInterpolator lights_, views_;
};

Eigen::VectorXf blend_rows(const MatrixXf& U, const DirectionInterpolator::Weights& w);

}  // namespace btfkit::model
