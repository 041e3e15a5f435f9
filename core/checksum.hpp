#pragma once
// SHA-256 (OpenSSL) of files and buffers, as lowercase hex: the same string `sha256sum` prints, so
// a dataset can be verified without btfkit.
#include <filesystem>
#include <string>
#include <string_view>

namespace btfkit {

std::string sha256_hex(std::string_view bytes);
// Throws btfkit::FileError if the file cannot be read.
std::string sha256_file(const std::filesystem::path& path);

}  // namespace btfkit
