#pragma once
// Errors carry what failed and where. The CLI prints what() on one line as "btfkit: error: ...".
#include <filesystem>
#include <stdexcept>
#include <string>

namespace btfkit {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// An error about a file, optionally at a line: "path:line: message" (the compiler convention, so
// editors and terminals can jump to it).
class FileError : public Error {
 public:
  FileError(const std::filesystem::path& file, const std::string& message, long line = 0);
  const std::filesystem::path& file() const { return file_; }
  long line() const { return line_; }

 private:
  std::filesystem::path file_;
  long line_;
};

}  // namespace btfkit
