#pragma once
// Two model files compared by what they render: the same texture synthesised from each
// (btfkit synth, at one view and light), its largest difference relative to its peak.
#include <algorithm>
#include <cmath>
#include <filesystem>

#include <catch2/catch.hpp>

#include "core/image.hpp"
#include "support/run_btfkit.hpp"

namespace btfkit::test {

inline double synthesis_gap(const std::filesystem::path& a, const std::filesystem::path& b,
                            const std::filesystem::path& scratch) {
  const std::string ta = (scratch / "gap-a.exr").string(), tb = (scratch / "gap-b.exr").string();
  const std::string at = " --view 25,40 --light 30,120 --out ";
  REQUIRE(run_btfkit("synth " + a.string() + at + ta, scratch).code == 0);
  REQUIRE(run_btfkit("synth " + b.string() + at + tb, scratch).code == 0);
  const Image ia = load_image(ta), ib = load_image(tb);
  REQUIRE(ia.pixels.size() == ib.pixels.size());
  double worst = 0, peak = 0;
  for (size_t k = 0; k < ia.pixels.size(); ++k) {
    worst = std::max(worst, double(std::abs(ia.pixels[k] - ib.pixels[k])));
    peak = std::max(peak, double(std::abs(ia.pixels[k])));
  }
  return worst / peak;
}

}  // namespace btfkit::test
