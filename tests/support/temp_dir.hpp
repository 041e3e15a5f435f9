#pragma once
// A unique empty directory under the system temp dir for one test, removed at destruction.
#include <filesystem>
#include <string>
#include <vector>

namespace btfkit::test {

struct TempDir {
  std::filesystem::path path;
  explicit TempDir(const std::string& tag = "test");
  ~TempDir();
  std::filesystem::path operator/(const std::string& name) const { return path / name; }
  std::vector<std::string> entries() const;  // file names directly inside, sorted
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
};

// Reads a whole file as bytes (for comparing before/after a failed operation).
std::string slurp(const std::filesystem::path& path);

}  // namespace btfkit::test
