#pragma once
// The median of measured errors, for tests that report and bound them.
#include <vector>

#include <catch2/catch.hpp>

#include "core/statistics.hpp"

namespace btfkit::test {

// The upper median (element n/2 of the sorted values); REQUIREs at least one value.
inline double median(std::vector<double> v) {
  REQUIRE_FALSE(v.empty());
  return upper_median(std::move(v));
}

}  // namespace btfkit::test
