#pragma once
// The median of measured errors, for tests that report and bound them.
#include <algorithm>
#include <vector>

#include <catch2/catch.hpp>

namespace btfkit::test {

// The upper median (element n/2 of the sorted values); REQUIREs at least one value.
inline double median(std::vector<double> v) {
  REQUIRE_FALSE(v.empty());
  std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
  return v[v.size() / 2];
}

}  // namespace btfkit::test
