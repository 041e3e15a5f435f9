#pragma once
// Read-only access to a .zip archive through libzip: the entry names, and one entry's bytes.
// read() may be called from several threads: libzip's archive handle is not thread-safe, so reads
// are serialised here (decoding what was read is the expensive part, and that runs in parallel).
#include <cstdint>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

struct zip;

namespace btfkit::input {

// An entry larger than this (1 GiB), or over 1 MiB and inflating more than kMaxZipRatio-fold, is
// refused before it is read: a BTF image is neither.
constexpr std::uint64_t kMaxZipEntryBytes = std::uint64_t(1) << 30;
constexpr std::uint64_t kMaxZipRatio = 1000;

class ZipArchive {
 public:
  // Throws FileError naming the file if it is missing or not a zip archive.
  explicit ZipArchive(const std::filesystem::path& path);
  ~ZipArchive();
  ZipArchive(const ZipArchive&) = delete;
  ZipArchive& operator=(const ZipArchive&) = delete;

  const std::filesystem::path& path() const { return path_; }
  // Every file entry's name as stored (with its folders, '/'-separated); directories left out.
  const std::vector<std::string>& names() const { return names_; }
  // The uncompressed bytes of an entry. Throws FileError "archive: entry: why" (missing, corrupt:
  // libzip checks each entry's CRC as it reads; too large, see above; inflating past the size
  // its directory claims).
  std::string read(const std::string& name) const;

 private:
  std::filesystem::path path_;
  zip* archive_ = nullptr;
  std::vector<std::string> names_;
  mutable std::mutex mutex_;
};

}  // namespace btfkit::input
