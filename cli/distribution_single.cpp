// `btfkit` runs in one process: sums and gathers are the identity (cli/distribution.hpp).
#include "cli/distribution.hpp"

#include <algorithm>

namespace btfkit::cli {

const Distribution& distribution() {
  static const Distribution one{0, 1, 1, [](double*, std::size_t) {},
                                [](const float* mine, float* all, const std::vector<int>& counts,
                                   const std::vector<int>& offsets) { std::copy_n(mine, counts[0], all + offsets[0]); },
                                [](int) {}};
  return one;
}

}  // namespace btfkit::cli
