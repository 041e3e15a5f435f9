#include "model/measured_values.hpp"

#include <algorithm>

#include "core/error.hpp"

namespace btfkit::model {

MeasuredValues::MeasuredValues(Index texels, Index cells)
    : texels_(texels), measured_(texels * cells), present_(size_t(cells), 1) {}

MeasuredValues::MeasuredValues(const BtfData& data)
    : texels_(data.D.modes() == 3 ? data.D.dim(0) : 0), present_(data.present), masked_(data.masked) {
  if (data.D.modes() != 3 || Index(present_.size()) != data.D.dim(1) * data.D.dim(2))
    throw Error("measured values: the presence grid does not match the data");
  std::sort(masked_.begin(), masked_.end());
  masked_.erase(std::unique(masked_.begin(), masked_.end()), masked_.end());
  for (const auto& [cell, t] : masked_)
    if (cell >= present_.size() || t < 0 || t >= texels_) throw Error("measured values: a masked value lies outside the data");
  const Index present = Index(std::count(present_.begin(), present_.end(), 1));
  Index masked_present = 0;
  for (const auto& [cell, t] : masked_) masked_present += present_[cell] ? 1 : 0;
  measured_ = present * texels_ - masked_present;
}

Index MeasuredValues::of_cell(size_t cell, std::vector<char>& valid) const {
  const bool present = present_.at(cell) != 0;
  valid.assign(size_t(texels_), present ? 1 : 0);
  if (!present) return 0;
  Index n = texels_;
  auto it = std::lower_bound(masked_.begin(), masked_.end(), std::pair<size_t, Index>{cell, 0});
  for (; it != masked_.end() && it->first == cell; ++it) {
    valid[size_t(it->second)] = 0;
    --n;
  }
  return n;
}

}  // namespace btfkit::model
