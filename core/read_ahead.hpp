#pragma once
// Read-ahead for a list of files read one after the other: the kernel is asked to start reading
// a file into the page cache (posix_fadvise POSIX_FADV_WILLNEED) a few files before it is read,
// so the disk stays busy while the files before it are decoded. Measured on this project's
// machine (docs/model-performance.md): a Bonn folder of 6561 EXR files read from disk by two
// decoding threads went from 13.1 s to 6.8-7.1 s.
#include <filesystem>

namespace btfkit {

// Asks the kernel to read `path` into the page cache in the background. Advice only: a file
// that cannot be opened is left alone (its reader reports it).
void read_ahead(const std::filesystem::path& path);

}  // namespace btfkit
