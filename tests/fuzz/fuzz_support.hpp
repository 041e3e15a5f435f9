#pragma once
// What the libFuzzer targets share (docs/fuzzing.md): a scratch folder of this process, files
// written into it from the fuzzer's bytes, and the rule every target checks: a reader either
// returns or throws btfkit::Error. Any other exception, like a crash or a sanitizer report, is a
// finding (the target aborts, so libFuzzer saves the input).
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <typeinfo>
#include <vector>

#include "core/error.hpp"

namespace btfkit::fuzz {

// A folder of this process, emptied by clear() before each input; removed at exit.
inline const std::filesystem::path& scratch_dir() {
  static const std::filesystem::path dir = [] {
    const char* tmp = std::getenv("TMPDIR");
    std::string templ = std::string(tmp && *tmp ? tmp : "/tmp") + "/btfkit-fuzz-XXXXXX";
    if (!mkdtemp(templ.data())) {
      std::perror("btfkit fuzz: mkdtemp");
      std::abort();
    }
    static const std::filesystem::path made = templ;
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(made, ec);
    });
    return made;
  }();
  return dir;
}

inline void clear_scratch() {
  for (const auto& entry : std::filesystem::directory_iterator(scratch_dir())) std::filesystem::remove_all(entry.path());
}

inline std::filesystem::path write_scratch(const std::string& name, std::string_view bytes) {
  const std::filesystem::path path = scratch_dir() / name;
  std::filesystem::create_directories(path.parent_path());
  std::ofstream(path, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size()));
  return path;
}

// The input after its first byte, cut at each NUL: the files of a folder reader, in order (a
// JSON or .lp file holds no NUL of its own). Seeds are made that way (scripts/fuzz-seeds.sh).
inline std::vector<std::string_view> split_parts(std::string_view rest) {
  std::vector<std::string_view> parts;
  for (size_t start = 0;;) {
    const size_t end = rest.find('\0', start);
    parts.push_back(rest.substr(start, end == std::string_view::npos ? std::string_view::npos : end - start));
    if (end == std::string_view::npos) return parts;
    start = end + 1;
  }
}

// Runs a reader; a btfkit::Error is its clean refusal, anything else is reported and aborts.
// With BTFKIT_FUZZ_VERBOSE set, each verdict is printed (to see what a seed reaches).
template <class F>
void expect_clean(const char* reader, F&& f) {
  static const bool verbose = std::getenv("BTFKIT_FUZZ_VERBOSE") != nullptr;
  try {
    f();
    if (verbose) std::fprintf(stderr, "btfkit fuzz: %s accepted the input\n", reader);
  } catch (const Error& e) {
    if (verbose) std::fprintf(stderr, "btfkit fuzz: %s refused: %s\n", reader, e.what());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "btfkit fuzz: %s threw %s, not btfkit::Error: %s\n", reader, typeid(e).name(), e.what());
    std::abort();
  }
}

}  // namespace btfkit::fuzz
