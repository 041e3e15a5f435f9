// libFuzzer target: the zip reader (input/zip_archive.cpp over libzip) and the Bonn archive
// listing that reads entry names from it. Every input is a .zip; opening it, listing it and
// reading each entry must succeed or throw btfkit::Error. libzip is Debian's build, not
// instrumented (docs/fuzzing.md).
#include <cstdint>
#include <cstdio>
#include <cstdlib>

#include "input/bonn_btf.hpp"
#include "input/zip_archive.hpp"
#include "tests/fuzz/fuzz_support.hpp"

using namespace btfkit;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, size_t size) {
  fuzz::clear_scratch();
  const auto path = fuzz::write_scratch("input.zip", {reinterpret_cast<const char*>(data), size});
  fuzz::expect_clean("input::ZipArchive", [&] {
    const input::ZipArchive zip(path);
    for (const std::string& name : zip.names()) {
      input::parse_bonn_name(std::filesystem::path(name).filename().string());
      fuzz::expect_clean("input::ZipArchive::read", [&] {
        const std::string bytes = zip.read(name);
        if (bytes.size() > input::kMaxZipEntryBytes) {
          std::fprintf(stderr, "btfkit fuzz: an entry of %zu bytes was read past the limit\n", bytes.size());
          std::abort();
        }
      });
    }
    fuzz::expect_clean("input::read_bonn_zip", [&] { input::read_bonn_zip(path, zip.names()); });
  });
  return 0;
}
