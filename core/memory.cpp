#include "core/memory.hpp"

#include <sys/resource.h>
#include <unistd.h>

#include <cstdio>

#include "core/error.hpp"

namespace btfkit {

std::uint64_t physical_memory_bytes() {
  const long pages = ::sysconf(_SC_PHYS_PAGES), page = ::sysconf(_SC_PAGESIZE);
  return pages > 0 && page > 0 ? std::uint64_t(pages) * std::uint64_t(page) : 0;
}

std::uint64_t resident_bytes() {
  unsigned long size = 0, resident = 0;
  std::FILE* f = std::fopen("/proc/self/statm", "r");
  if (!f) return 0;
  const int n = std::fscanf(f, "%lu %lu", &size, &resident);
  std::fclose(f);
  const long page = ::sysconf(_SC_PAGESIZE);
  return n == 2 && page > 0 ? std::uint64_t(resident) * std::uint64_t(page) : 0;
}

std::uint64_t peak_resident_bytes() {
  rusage u{};
  return ::getrusage(RUSAGE_SELF, &u) == 0 ? std::uint64_t(u.ru_maxrss) * 1024 : 0;  // ru_maxrss is in KiB
}

void check_fits_in_memory(double bytes, const std::string& what, const std::string& hint) {
  const std::uint64_t have = physical_memory_bytes();
  if (have == 0 || bytes <= double(have)) return;
  char text[128];
  std::snprintf(text, sizeof text, " would need %.1f GiB, more than this machine's %.1f GiB of memory", bytes / 1073741824.0,
                double(have) / 1073741824.0);
  throw Error(what + text + hint);
}

}  // namespace btfkit
