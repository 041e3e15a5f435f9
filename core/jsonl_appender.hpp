#pragma once
// Append-only JSON Lines file: each append is one write(2) of the whole line followed by fsync,
// so a crash leaves every earlier record intact and at most a truncated last line (which
// for_each_jsonl_record reports). Thread-safe.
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
  std::mutex mutex_;
};

// Cuts a truncated last line (no end of line: the writer was interrupted mid-write) off the
// file, so appending can resume after the last complete record. Returns the bytes removed; a
// missing file is left alone (0). Throws FileError.
std::size_t drop_truncated_last_line(const std::filesystem::path& path);

}  // namespace btfkit
