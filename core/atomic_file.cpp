#include "core/atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string>
#include <system_error>
#include <utility>

#include "core/error.hpp"

namespace btfkit {

namespace {

// Takes errno by value: building the message could otherwise clobber it first.
std::string errno_text(std::string_view what, int err = errno) {
  return std::string(what) + ": " + std::strerror(err);
}

// Closes on scope exit; close() errors on the success path are checked by the caller explicitly.
class FileDescriptor {
 public:
  explicit FileDescriptor(int fd) : fd_(fd) {}
  FileDescriptor(const FileDescriptor&) = delete;
  FileDescriptor& operator=(const FileDescriptor&) = delete;
  ~FileDescriptor() {
    if (fd_ >= 0) ::close(fd_);
  }
  int get() const { return fd_; }
  int release() { return std::exchange(fd_, -1); }

 private:
  int fd_;
};

int open_or_throw(const std::filesystem::path& path, int flags, mode_t mode = 0) {
  int fd;
  do fd = ::open(path.c_str(), flags | O_CLOEXEC, mode);
  while (fd < 0 && errno == EINTR);
  if (fd < 0) throw FileError(path, errno_text("cannot open"));
  return fd;
}

void close_or_throw(const std::filesystem::path& path, FileDescriptor& fd) {
  // Not retried on EINTR: on Linux the descriptor is released even then.
  if (::close(fd.release()) != 0) throw FileError(path, errno_text("cannot close"));
}

void remove_quietly(const std::filesystem::path& path) {
  std::error_code ignored;
  std::filesystem::remove(path, ignored);
}

}  // namespace

FileSyscalls real_file_syscalls() {
  return {.write = [](int fd, const void* data, std::size_t size) { return long(::write(fd, data, size)); },
          .fsync = [](int fd) { return ::fsync(fd); },
          .rename = [](const char* from, const char* to) { return ::rename(from, to); }};
}

FileSyscalls& file_syscalls() {
  static FileSyscalls calls = real_file_syscalls();
  return calls;
}

std::filesystem::path temporary_sibling(const std::filesystem::path& final_path) {
  // Appended piecewise: `"." + std::string` trips GCC 12's false -Wrestrict at -O3.
  std::string name = ".";
  name += final_path.stem().string();
  name += ".tmp-";
  name += std::to_string(::getpid());
  // A per-process counter: two threads writing the same final path never share a temporary.
  static std::atomic<unsigned> counter{0};
  name += '-';
  name += std::to_string(counter++);
  name += final_path.extension().string();
  return final_path.parent_path() / name;
}

void fsync_path(const std::filesystem::path& path) {
  // O_RDONLY works for files and directories alike; fsync through any descriptor flushes the inode.
  FileDescriptor fd(open_or_throw(path, O_RDONLY));
  if (file_syscalls().fsync(fd.get()) != 0) {
    // Some file systems cannot fsync a directory (EINVAL); there is nothing more to flush then.
    const int err = errno;
    std::error_code ec;
    const bool directory_unsupported = err == EINVAL && std::filesystem::is_directory(path, ec);
    if (!directory_unsupported) throw FileError(path, errno_text("cannot fsync", err));
  }
  close_or_throw(path, fd);
}

void fsync_parent_of(const std::filesystem::path& dir) {
  std::filesystem::path p = std::filesystem::absolute(dir).lexically_normal();
  if (!p.has_filename()) p = p.parent_path();  // "a/b/" names b, as "a/b" does
  fsync_path(p.parent_path());
}

void write_atomically(const std::filesystem::path& final_path,
                      const std::function<void(const std::filesystem::path& tmp)>& write) {
  const std::filesystem::path tmp = temporary_sibling(final_path);
  try {
    write(tmp);
    fsync_path(tmp);  // the data must be on disk before the name points at it
    if (file_syscalls().rename(tmp.c_str(), final_path.c_str()) != 0) {
      const int err = errno;
      throw FileError(final_path, errno_text("cannot rename " + tmp.string() + " over it", err));
    }
  } catch (const FileError& e) {
    remove_quietly(tmp);
    // The error names the file being written, not its hidden temporary (in the place of the
    // file, and in the message of the library that wrote it).
    if (e.file() != tmp) throw;
    const size_t prefix = std::string_view(FileError(tmp, "", e.line()).what()).size();  // "tmp[:line]: "
    std::string message = std::string(e.what()).substr(prefix);
    const std::string hidden = tmp.string(), shown = final_path.string();
    for (size_t at = 0; (at = message.find(hidden, at)) != std::string::npos; at += shown.size())
      message.replace(at, hidden.size(), shown);
    throw FileError(final_path, message, e.line());
  } catch (...) {
    remove_quietly(tmp);
    throw;
  }
  // Make the rename itself durable.
  const std::filesystem::path dir = final_path.parent_path();
  fsync_path(dir.empty() ? std::filesystem::path(".") : dir);
}

void write_file_atomically(const std::filesystem::path& final_path, std::string_view contents) {
  write_atomically(final_path, [contents](const std::filesystem::path& tmp) {
    FileDescriptor fd(open_or_throw(tmp, O_WRONLY | O_CREAT | O_TRUNC, 0666));
    const char* data = contents.data();
    size_t left = contents.size();
    while (left > 0) {
      const long n = file_syscalls().write(fd.get(), data, left);
      if (n < 0) {
        if (errno == EINTR) continue;
        throw FileError(tmp, errno_text("cannot write"));
      }
      data += n;
      left -= size_t(n);
    }
    close_or_throw(tmp, fd);
  });
}

std::string read_file(const std::filesystem::path& path) {
  FileDescriptor fd(open_or_throw(path, O_RDONLY));
  struct stat info {};
  if (::fstat(fd.get(), &info) != 0) throw FileError(path, errno_text("cannot stat"));
  std::string contents;
  if (S_ISREG(info.st_mode)) contents.reserve(size_t(info.st_size));
  char buffer[1 << 16];
  for (;;) {
    // A device or pipe (/dev/zero) may never end: read no more than a file could reasonably hold.
    if (!S_ISREG(info.st_mode) && contents.size() > kMaxStreamBytes)
      throw FileError(path, "is not a regular file and gives more than " + std::to_string(kMaxStreamBytes >> 20) + " MiB");
    const ssize_t n = ::read(fd.get(), buffer, sizeof buffer);
    if (n == 0) break;
    if (n < 0) {
      if (errno == EINTR) continue;
      throw FileError(path, errno_text("cannot read"));
    }
    contents.append(buffer, size_t(n));
  }
  return contents;
}

}  // namespace btfkit
