#pragma once
// Synthesis at single texels, for a renderer that needs a different view and light direction at
// every pixel. The same model and the same direction interpolation as Synthesizer (the blended
// rows of U_illum and U_view, DirectionInterpolator), arranged for one texel at a time:
//   value(t) = sum_k rows(t, k) c_k
// where, with the texel mode whole, rows = T re-laid texel-major and c = l (x) v (c_{i + R_l j} =
// l_i v_j); with it truncated, rows = U_texel and c = Z x_illum l^T x_view v^T. One copy of T (or
// U_texel) is made, texel-major, so a texel's channels are one contiguous run.
#include <vector>

#include <Eigen/Core>

#include "model/direction_interpolation.hpp"
#include "model/model_file.hpp"

namespace btfkit::model {

class TexelSynthesizer {
 public:
  explicit TexelSynthesizer(const Model& model);  // copies what it needs: the model may go

  int width() const { return width_; }
  int height() const { return height_; }
  int channels() const { return channels_; }
  Index coefficient_count() const { return Index(k_); }

  // The coefficients c for a view and a light direction (unit, sample frame, z >= 0); `clamped`
  // as in Synthesizer::render. `c` must hold coefficient_count() floats.
  void coefficients(const Eigen::Vector3d& view_dir, const Eigen::Vector3d& light_dir, float* c,
                    bool* clamped = nullptr) const;
  // The channels of texel (x, y) (0 <= x < width, 0 <= y < height) for coefficients c; `out`
  // holds channels() floats.
  void texel(int x, int y, const float* c, float* out) const {
    const float* r = rows_.data() + (size_t(y) * size_t(width_) + size_t(x)) * size_t(channels_) * k_;
    for (int ch = 0; ch < channels_; ++ch, r += k_) {
      float s = 0;
      for (size_t k = 0; k < k_; ++k) s += r[k] * c[k];
      out[ch] = s;
    }
  }

 private:
  int width_, height_, channels_;
  size_t k_;
  std::vector<float> rows_;  // texels x k, row-major
  MatrixXf U_illum_, U_view_, core_;  // core_: Z as R_texel x (R_illum R_view); empty if whole
  DirectionInterpolator lights_, views_;
};

}  // namespace btfkit::model
