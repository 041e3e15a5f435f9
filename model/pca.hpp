#pragma once
// The PCA / eigentextures baseline of the seed talk: the images are the columns of the texel-mode
// unfolding D_(1) (texels x images, the buffer itself); D_(1) ~ B C with B the first k principal
// images (texels x k) and C their coefficients (k x images). Found from the images' Gram matrix
// (images x images, summed in double), never from the texel mode.
#include <vector>

#include "model/tensor.hpp"

namespace btfkit::model {

struct PcaModel {
  MatrixXf basis;   // texels x k
  MatrixXf coeffs;  // k x images (image = light + lights * view)
  std::vector<double> singular_values;  // all, descending
  double relative_error = 0;
};

PcaModel fit_pca(const Tensor& D, Index components);
// The tensor PCA reproduces (same shape as D).
Tensor reconstruct(const PcaModel& p, const std::vector<Index>& shape);
// Components whose storage (texels k + k images floats) fits in `floats`; at least 1.
Index pca_components_for_storage(Index texels, Index images, Index floats);

}  // namespace btfkit::model
