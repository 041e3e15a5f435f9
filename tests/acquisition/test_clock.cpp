#include <time.h>

#include <catch2/catch.hpp>

#include "acquisition/camera.hpp"

TEST_CASE("monotonic_ns is CLOCK_MONOTONIC, the clock of V4L2 buffer timestamps", "[acquisition]") {
  timespec ts{};
  const std::int64_t before = btfkit::acquisition::monotonic_ns();
  clock_gettime(CLOCK_MONOTONIC, &ts);
  const std::int64_t after = btfkit::acquisition::monotonic_ns();
  const std::int64_t direct = std::int64_t(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
  CHECK(before <= direct);
  CHECK(direct <= after);
}
