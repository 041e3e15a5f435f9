#include "core/jsonl_appender.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>

#include <nlohmann/json.hpp>

#include "core/atomic_file.hpp"
#include "core/error.hpp"

namespace btfkit {

JsonlAppender::JsonlAppender(const std::filesystem::path& path) : path_(path) {
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd_ < 0) throw FileError(path, std::string("cannot open for appending: ") + std::strerror(errno));
}

JsonlAppender::~JsonlAppender() {
  if (fd_ >= 0) ::close(fd_);
}

void JsonlAppender::append(const nlohmann::json& record) {
  const std::string line = record.dump() + "\n";
  std::lock_guard lock(mutex_);
  if (broken_) throw FileError(path_, "an earlier record could not be written or cut off again; nothing more is appended");
  struct stat info {};
  if (::fstat(fd_, &info) != 0) throw FileError(path_, std::string("cannot stat: ") + std::strerror(errno));
  size_t off = 0;
  while (off < line.size()) {
    ssize_t n = ::write(fd_, line.data() + off, line.size() - off);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      // Part of the line may be in the file (a full disk, a size limit): cut it off, so that the
      // next record starts a line of its own, or refuse all further records.
      const int err = errno;
      if (::ftruncate(fd_, info.st_size) != 0) broken_ = true;
      throw FileError(path_, std::string("write failed: ") + std::strerror(err));
    }
    off += size_t(n);
  }
  if (file_syscalls().fsync(fd_) != 0) throw FileError(path_, std::string("fsync failed: ") + std::strerror(errno));
}

std::size_t drop_truncated_last_line(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return 0;
  const std::string text = read_file(path);
  const size_t keep = text.rfind('\n') == std::string::npos ? 0 : text.rfind('\n') + 1;
  if (keep == text.size()) return 0;
  if (::truncate(path.c_str(), off_t(keep)) != 0)
    throw FileError(path, std::string("cannot cut the truncated last record: ") + std::strerror(errno));
  fsync_path(path);
  return text.size() - keep;
}

}  // namespace btfkit
