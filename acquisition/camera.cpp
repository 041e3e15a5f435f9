#include "acquisition/camera.hpp"

#include <time.h>

namespace btfkit::acquisition {

std::int64_t monotonic_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return std::int64_t(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

}  // namespace btfkit::acquisition
