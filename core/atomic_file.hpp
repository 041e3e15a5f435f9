#pragma once
// Crash-safe file writing: write to a temporary name in the same directory, fsync it, rename it
// over the final name, fsync the directory. A reader sees either no file or the complete file.
#include <cstddef>
#include <filesystem>
#include <functional>
#include <string_view>

namespace btfkit {

// Temporary sibling of `final_path` that keeps its extension, so format-by-extension writers
// (OpenImageIO) still pick the right format: "dir/.name.tmp-<pid>-<n>.png" for
// "dir/name.png", n counting calls in this process.
std::filesystem::path temporary_sibling(const std::filesystem::path& final_path);

// Calls write(tmp) to produce the file at a temporary path, then fsyncs and renames it to
// final_path. If write throws, the temporary file is removed and the exception propagates (a
// FileError about the temporary becomes one about final_path); final_path is untouched.
void write_atomically(const std::filesystem::path& final_path,
                      const std::function<void(const std::filesystem::path& tmp)>& write);
// Convenience: atomically write a string as the whole file.
void write_file_atomically(const std::filesystem::path& final_path, std::string_view contents);

void fsync_path(const std::filesystem::path& path);  // file or directory

// The system calls behind the functions above (write_file_atomically's writes, every fsync, the
// rename) and JsonlAppender's fsync, replaceable so that a test can watch their order or make one
// fail. Each behaves as the POSIX call of its name (returns -1 and sets errno on failure); the
// defaults are those calls.
// Process-wide and not synchronised: replace them only while nothing else writes files.
struct FileSyscalls {
  std::function<long(int fd, const void* data, std::size_t size)> write;
  std::function<int(int fd)> fsync;
  std::function<int(const char* from, const char* to)> rename;
};
FileSyscalls real_file_syscalls();
FileSyscalls& file_syscalls();  // the ones in use: real_file_syscalls() unless replaced
// Makes a new directory's entry durable: fsyncs the directory that holds it ("a/b/" -> "a").
void fsync_parent_of(const std::filesystem::path& dir);
// Reads the whole file; throws btfkit::FileError if it cannot. A file that is not a regular one
// (a device, a pipe) is read up to kMaxStreamBytes, then refused.
constexpr std::size_t kMaxStreamBytes = std::size_t(64) << 20;
std::string read_file(const std::filesystem::path& path);

}  // namespace btfkit
