#pragma once
// How a photo's stage times (StageTimes, BoardCornerFinder::Found) are measured.
#include <chrono>

namespace btfkit::rectify {

// Seconds on the steady clock from `start` until now.
inline double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace btfkit::rectify
