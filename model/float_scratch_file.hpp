#pragma once
// A scratch file of floats for out-of-core builds: created in a folder and unlinked at once, so
// it takes disk space while the object lives and none after it, even if the process is killed.
// Reads and writes are positioned (pread/pwrite): workers may use disjoint ranges at once.
#include <filesystem>
#include <string>

#include "model/tensor.hpp"

namespace btfkit::model {

class FloatScratchFile {
 public:
  // A file of `floats` values in `dir`; `what` names it in errors ("the build's scratch file").
  // Throws FileError when `dir` has less free space than it needs, or the file cannot be made.
  FloatScratchFile(const std::filesystem::path& dir, Index floats, const std::string& what);
  ~FloatScratchFile();
  FloatScratchFile(const FloatScratchFile&) = delete;
  FloatScratchFile& operator=(const FloatScratchFile&) = delete;

  Index size() const { return floats_; }
  // `count` floats at float offset `at`; the range must lie in the file. Throw Error / FileError.
  void write(Index at, const float* values, Index count);
  void read(Index at, float* values, Index count) const;

 private:
  void check_range(Index at, Index count) const;
  std::filesystem::path dir_;
  std::string what_;
  Index floats_ = 0;
  int fd_ = -1;
};

}  // namespace btfkit::model
