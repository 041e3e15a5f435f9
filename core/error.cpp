#include "core/error.hpp"

namespace btfkit {

static std::string format_file_error(const std::filesystem::path& file, const std::string& message,
                                     long line) {
  // Appended piece by piece: GCC 12 warns (-Wrestrict, a known false positive) on a + chain here.
  std::string where = file.string();
  if (line > 0) {
    where += ':';
    where += std::to_string(line);
  }
  where += ": ";
  where += message;
  return where;
}

FileError::FileError(const std::filesystem::path& file, const std::string& message, long line)
    : Error(format_file_error(file, message, line)), file_(file), line_(line) {}

}  // namespace btfkit
