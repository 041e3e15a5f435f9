#include <atomic>
#include <stdexcept>
#include <vector>

#include <catch2/catch.hpp>

#include "core/parallel.hpp"

using namespace btfkit;

TEST_CASE("parallel_for runs every item exactly once", "[core][parallel]") {
  for (int threads : {1, 2, 5}) {
    std::vector<std::atomic<int>> hits(1000);
    parallel_for(hits.size(), threads, [&](size_t i) { ++hits[i]; });
    for (const auto& h : hits) REQUIRE(h == 1);
  }
  parallel_for(0, 4, [](size_t) { FAIL("no items"); });
}

TEST_CASE("parallel_for rethrows the first failure and stops handing out work", "[core][parallel]") {
  std::atomic<int> ran{0};
  CHECK_THROWS_WITH(parallel_for(100000, 2,
                                 [&](size_t i) {
                                   ++ran;
                                   if (i == 10) throw std::runtime_error("item 10 failed");
                                 }),
                    "item 10 failed");
  CHECK(ran < 100000);
}
