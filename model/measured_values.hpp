#pragma once
// Which values of a data tensor were measured, not filled: a cell (light, view) without an image
// is filled whole, a masked texel of one with an image is filled with the texel's mean
// (model/btf_data.hpp). Scores count the measured values only (model/evaluate.hpp).
#include <utility>
#include <vector>

#include "model/btf_data.hpp"

namespace btfkit::model {

class MeasuredValues {
 public:
  // Every value of a tensor of `texels` x `cells` (e.g. data without holes).
  MeasuredValues(Index texels, Index cells);
  // `data`'s present cells less its masked texels. Throws Error if `present` is not one per cell
  // or a masked entry is outside the tensor.
  explicit MeasuredValues(const BtfData& data);

  // valid[t] for every texel of `cell` (resized to the texel count); returns how many are valid.
  Index of_cell(size_t cell, std::vector<char>& valid) const;
  Index measured() const { return measured_; }  // over the whole tensor
  Index total() const { return texels_ * Index(present_.size()); }
  double filled_fraction() const { return total() > 0 ? 1.0 - double(measured_) / double(total()) : 0.0; }

 private:
  Index texels_ = 0, measured_ = 0;
  std::vector<char> present_;
  std::vector<std::pair<size_t, Index>> masked_;  // sorted
};

}  // namespace btfkit::model
