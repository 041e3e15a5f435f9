#pragma once
// Opt-in tests against real devices. They are hidden Catch test cases (tag "[.device]"), run by
// CTest one by one (tests/CMakeLists.txt), and when the device's environment variable is unset
// they exit with kSkipReturnCode, which CTest reports as "Skipped" (SKIP_RETURN_CODE): a skip is
// seen as a skip, never as a pass.
#include <cstdio>
#include <cstdlib>

namespace btfkit::test {

constexpr int kSkipReturnCode = 77;

// The value of `variable`, or (printing why) the end of this test process as skipped.
inline const char* device_or_skip(const char* variable, const char* example) {
  const char* value = std::getenv(variable);
  if (value && *value) return value;
  std::printf("%s is not set: skipped (to run it: %s)\n", variable, example);
  std::fflush(stdout);
  std::exit(kSkipReturnCode);
}

}  // namespace btfkit::test
