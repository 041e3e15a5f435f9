#pragma once
// What `btfkit build` and `btfkit eval` read: a rectified set (btfkit rectify's output) or a
// folder in the Bonn BTF layout or a downloaded Bonn .zip (read in place), as a data tensor.
#include <filesystem>
#include <string>

#include "model/btf_data.hpp"

namespace btfkit::cli {

struct BtfInputOptions {
  Transfer transfer = Transfer::Auto;  // Bonn images: sRGB for 8-bit files (their JPEGs are)
  int threads = 0;
};

// `kind` receives "rectified set", "Bonn folder" or "Bonn zip". Throws with a clear message otherwise.
model::BtfData load_btf_input(const std::filesystem::path& input, const BtfInputOptions& o, std::string& kind);

}  // namespace btfkit::cli
