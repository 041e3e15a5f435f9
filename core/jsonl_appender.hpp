#pragma once
// Append-only JSON Lines file: each append is one write(2) of the whole line followed by fsync
// (through the seam file_syscalls(), core/atomic_file.hpp), so a crash leaves every earlier
// record intact and at most a truncated last line (which for_each_jsonl_record reports). A write
// that fails part-way (full disk, file-size limit) is cut back to the last whole line before the
// error is thrown; if even that fails, every later append is refused. Thread-safe.
#include <cstddef>
#include <filesystem>
#include <mutex>

#include <nlohmann/json_fwd.hpp>

namespace btfkit {

class JsonlAppender {
 public:
  explicit JsonlAppender(const std::filesystem::path& path);  // creates the file if absent
  ~JsonlAppender();
  JsonlAppender(const JsonlAppender&) = delete;
  JsonlAppender& operator=(const JsonlAppender&) = delete;

  void append(const nlohmann::json& record);
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
  int fd_ = -1;
  bool broken_ = false;  // a torn line could not be cut off
  std::mutex mutex_;
};

// Cuts a truncated last line (no end of line: the writer was interrupted mid-write) off the
// file, so appending can resume after the last complete record. Returns the bytes removed; a
// missing file is left alone (0). Throws FileError.
std::size_t drop_truncated_last_line(const std::filesystem::path& path);

}  // namespace btfkit
