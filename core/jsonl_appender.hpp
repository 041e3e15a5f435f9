#pragma once
// Append-only JSON Lines file: each append is one write(2) of the whole line followed by fsync,
// so a crash leaves every earlier record intact and at most a truncated last line (which
// for_each_jsonl_record reports). Thread-safe.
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

}  // namespace btfkit
