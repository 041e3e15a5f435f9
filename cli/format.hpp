#pragma once
// Numbers for people, shared by the subcommands.
#include <cstdint>
#include <cstdio>
#include <string>

#include "core/progress.hpp"  // format_duration

namespace btfkit::cli {

inline std::string format_bytes(std::uint64_t b) {
  char buf[32];
  if (b < 1024) std::snprintf(buf, sizeof buf, "%llu B", (unsigned long long)b);
  else if (b < (1ull << 20)) std::snprintf(buf, sizeof buf, "%.1f KiB", b / 1024.0);
  else if (b < (1ull << 30)) std::snprintf(buf, sizeof buf, "%.1f MiB", b / 1048576.0);
  else std::snprintf(buf, sizeof buf, "%.2f GiB", b / 1073741824.0);
  return buf;
}

// A fraction as a percentage with three significant digits: "2.5%", "0.0417%".
inline std::string format_percent(double fraction) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g%%", 100.0 * fraction);
  return buf;
}

}  // namespace btfkit::cli
