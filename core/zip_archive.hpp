#pragma once
// Read-only access to a .zip archive through libzip: the entry names, and one entry's bytes.
// read() may be called from several threads: libzip's archive handle is not thread-safe, so reads
// are serialised here (decoding what was read is the expensive part, and that runs in parallel).
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

struct zip;

namespace btfkit {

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
  // libzip checks each entry's CRC as it reads).
  std::string read(const std::string& name) const;

 private:
  std::filesystem::path path_;
  zip* archive_ = nullptr;
  std::vector<std::string> names_;
  mutable std::mutex mutex_;
};

}  // namespace btfkit
