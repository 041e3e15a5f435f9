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
// Makes a new directory's entry durable: fsyncs the directory that holds it ("a/b/" -> "a").
void fsync_parent_of(const std::filesystem::path& dir);
// Reads the whole file; throws btfkit::FileError if it cannot. A file that is not a regular one
// (a device, a pipe) is read up to kMaxStreamBytes, then refused.
constexpr std::size_t kMaxStreamBytes = std::size_t(64) << 20;
std::string read_file(const std::filesystem::path& path);

}  // namespace btfkit
