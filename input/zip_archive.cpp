#include "input/zip_archive.hpp"

#include <algorithm>

#include <zip.h>

#include "core/error.hpp"

namespace btfkit::input {

ZipArchive::ZipArchive(const std::filesystem::path& path) : path_(path) {
  int code = 0;
  archive_ = zip_open(path.c_str(), ZIP_RDONLY, &code);
  if (!archive_) {
    zip_error_t error;
    zip_error_init_with_code(&error, code);
    const std::string why = zip_error_strerror(&error);
    zip_error_fini(&error);
    throw FileError(path, "cannot open as a zip archive: " + why);
  }
  const zip_int64_t n = zip_get_num_entries(archive_, 0);
  for (zip_int64_t i = 0; i < n; ++i) {
    const char* name = zip_get_name(archive_, zip_uint64_t(i), 0);
    if (name && *name && std::string_view(name).back() != '/') names_.emplace_back(name);
  }
}

ZipArchive::~ZipArchive() {
  if (archive_) zip_discard(archive_);  // read-only: nothing to write back
}

std::string ZipArchive::read(const std::string& name) const {
  std::lock_guard lock(mutex_);
  auto fail = [&](const std::string& why) { return FileError(path_, name + ": " + why); };
  zip_stat_t st;
  zip_stat_init(&st);
  if (zip_stat(archive_, name.c_str(), 0, &st) != 0) throw fail("no such entry in the archive");
  if (!(st.valid & ZIP_STAT_SIZE)) throw fail("the archive does not record the entry's size");
  // Checked before anything is allocated: what the directory claims, and how much it inflates.
  if (st.size > kMaxZipEntryBytes)
    throw fail("claims " + std::to_string(st.size) + " bytes, more than the " + std::to_string(kMaxZipEntryBytes) +
               " an entry may have");
  if ((st.valid & ZIP_STAT_COMP_SIZE) && st.size > (1u << 20) && st.size / std::max<zip_uint64_t>(st.comp_size, 1) > kMaxZipRatio)
    throw fail("inflates " + std::to_string(st.size / std::max<zip_uint64_t>(st.comp_size, 1)) +
               "-fold, more than " + std::to_string(kMaxZipRatio) + ": not an image (a zip bomb?)");
  zip_file_t* file = zip_fopen(archive_, name.c_str(), 0);
  if (!file) throw fail(std::string("cannot open the entry: ") + zip_strerror(archive_));
  // One byte more than the size, so the read reaches the end of the entry: libzip checks the
  // CRC only there.
  std::string bytes(size_t(st.size) + 1, '\0');
  zip_uint64_t total = 0;
  zip_int64_t got = 0;
  while (total < bytes.size() && (got = zip_fread(file, bytes.data() + total, bytes.size() - total)) > 0) total += zip_uint64_t(got);
  const std::string why = got < 0 ? zip_file_strerror(file) : "";
  zip_fclose(file);
  if (got < 0) throw fail("cannot read the entry: " + why);
  if (total != st.size) throw fail("the entry's size differs from the archive's directory");
  bytes.resize(size_t(total));
  return bytes;
}

}  // namespace btfkit::input
