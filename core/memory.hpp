#pragma once
// How much memory there is, for refusing work that could never fit before allocating it.
#include <cstdint>
#include <string>

namespace btfkit {

// Physical memory of this machine (sysconf), in bytes; 0 when unknown.
std::uint64_t physical_memory_bytes();

// This process's resident memory now (/proc/self/statm) and its peak so far (getrusage), in
// bytes; 0 when unknown.
std::uint64_t resident_bytes();
std::uint64_t peak_resident_bytes();

// Throws btfkit::Error "<what> would need X GiB, more than this machine's Y GiB of memory<hint>"
// when `bytes` exceeds the physical memory (nothing is allocated before that).
void check_fits_in_memory(double bytes, const std::string& what, const std::string& hint = "");

}  // namespace btfkit
