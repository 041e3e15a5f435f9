#pragma once
// Writes a .zip from (name, bytes) pairs with libzip, for tests of the zip readers. `store`
// keeps entries uncompressed, so a test can damage an entry's bytes in place.
#include <zip.h>

#include <filesystem>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace btfkit::test {

inline void write_zip(const std::filesystem::path& path, const std::vector<std::pair<std::string, std::string>>& entries,
                      bool store = false) {
  int code = 0;
  zip_t* z = zip_open(path.c_str(), ZIP_CREATE | ZIP_TRUNCATE, &code);
  if (!z) throw std::runtime_error("write_zip: cannot create " + path.string());
  for (const auto& [name, bytes] : entries) {
    // libzip reads the buffer at zip_close, so it must outlive the loop: the entries vector does.
    zip_source_t* src = zip_source_buffer(z, bytes.data(), bytes.size(), 0);
    const zip_int64_t index = src ? zip_file_add(z, name.c_str(), src, ZIP_FL_ENC_UTF_8) : -1;
    if (index < 0) {
      if (src) zip_source_free(src);
      zip_discard(z);
      throw std::runtime_error("write_zip: cannot add " + name);
    }
    if (store) zip_set_file_compression(z, zip_uint64_t(index), ZIP_CM_STORE, 0);
  }
  if (zip_close(z) != 0) throw std::runtime_error("write_zip: cannot write " + path.string());
}

}  // namespace btfkit::test
