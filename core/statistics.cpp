#include "core/statistics.hpp"

#include <algorithm>

namespace btfkit {

double upper_median(std::vector<double> values, double if_empty) {
  if (values.empty()) return if_empty;
  const auto middle = values.begin() + long(values.size() / 2);
  std::nth_element(values.begin(), middle, values.end());
  return *middle;
}

}  // namespace btfkit
