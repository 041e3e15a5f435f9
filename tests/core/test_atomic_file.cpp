#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/atomic_file.hpp"
#include "core/error.hpp"
#include "support/temp_dir.hpp"

namespace fs = std::filesystem;

using btfkit::test::TempDir;

namespace {

void write_plain(const fs::path& path, const std::string& contents) {
  std::ofstream(path, std::ios::binary) << contents;
}

}  // namespace

TEST_CASE("temporary_sibling keeps directory and extension", "[atomic_file]") {
  const std::string pid = std::to_string(::getpid());
  auto check = [&](const fs::path& final_path, const std::string& dir, const std::string& stem,
                   const std::string& ext) {
    const fs::path tmp = btfkit::temporary_sibling(final_path);
    CHECK(tmp.parent_path() == fs::path(dir));
    const std::string name = tmp.filename().string();
    INFO(name);
    CHECK(name.rfind("." + stem + ".tmp-" + pid + "-", 0) == 0);
    if (!ext.empty()) CHECK(tmp.extension() == ext);
  };
  check("dir/name.png", "dir", "name", ".png");
  check("/a/b/model.tar.gz", "/a/b", "model.tar", ".gz");
  check("journal", "", "journal", "");
  // Two writers of one path in one process never share a temporary.
  CHECK(btfkit::temporary_sibling("dir/x.png") != btfkit::temporary_sibling("dir/x.png"));
}

TEST_CASE("write_file_atomically writes the whole file and leaves no temporary", "[atomic_file]") {
  TempDir dir;
  const fs::path target = dir / "session.json";
  btfkit::write_file_atomically(target, "{\"version\": 1}\n");
  CHECK(btfkit::read_file(target) == "{\"version\": 1}\n");
  CHECK(dir.entries() == std::vector<std::string>{"session.json"});

  SECTION("replaces an existing file") {
    const std::string big(3 << 20, 'x');  // several write() calls' worth
    btfkit::write_file_atomically(target, big);
    CHECK(btfkit::read_file(target) == big);
    CHECK(dir.entries() == std::vector<std::string>{"session.json"});
  }
  SECTION("an empty file is still a file") {
    btfkit::write_file_atomically(target, "");
    CHECK(fs::exists(target));
    CHECK(fs::file_size(target) == 0);
  }
}

TEST_CASE("write_atomically hands the writer a sibling with the same extension", "[atomic_file]") {
  TempDir dir;
  const fs::path target = dir / "image.png";
  fs::path seen;
  btfkit::write_atomically(target, [&](const fs::path& tmp) {
    seen = tmp;
    CHECK_FALSE(fs::exists(target));  // nothing visible under the final name yet
    write_plain(tmp, "pixels");
  });
  CHECK(seen.parent_path() == target.parent_path());
  CHECK(seen.extension() == ".png");
  CHECK(btfkit::read_file(target) == "pixels");
  CHECK(dir.entries() == std::vector<std::string>{"image.png"});
}

TEST_CASE("a failing writer leaves the previous file and no temporary", "[atomic_file]") {
  TempDir dir;
  const fs::path target = dir / "model.bin";
  write_plain(target, "previous");

  SECTION("writer throws after writing part of the file") {
    CHECK_THROWS_WITH(btfkit::write_atomically(target,
                                               [](const fs::path& tmp) {
                                                 write_plain(tmp, "half-writ");
                                                 throw std::runtime_error("disk on fire");
                                               }),
                      "disk on fire");
  }
  SECTION("writer throws before creating anything") {
    CHECK_THROWS_AS(btfkit::write_atomically(target, [](const fs::path&) { throw std::logic_error("nope"); }),
                    std::logic_error);
  }
  SECTION("writer returns without producing the file") {
    CHECK_THROWS_AS(btfkit::write_atomically(target, [](const fs::path&) {}), btfkit::FileError);
  }
  CHECK(btfkit::read_file(target) == "previous");
  CHECK(dir.entries() == std::vector<std::string>{"model.bin"});
}

TEST_CASE("atomic writing reports file errors with the path", "[atomic_file][errors]") {
  TempDir dir;
  const fs::path target = dir / "no-such-dir" / "out.txt";
  try {
    btfkit::write_file_atomically(target, "x");
    FAIL("expected btfkit::FileError");
  } catch (const btfkit::FileError& e) {
    CHECK_THAT(std::string(e.what()), Catch::Matchers::Contains("no-such-dir"));
    CHECK_THAT(std::string(e.what()), Catch::Matchers::Contains("No such file or directory"));
  }
  CHECK_THROWS_AS(btfkit::fsync_path(dir / "missing"), btfkit::FileError);
  CHECK_NOTHROW(btfkit::fsync_path(dir.path));  // directories can be fsynced too

  const fs::path missing = dir / "missing.txt";
  try {
    btfkit::read_file(missing);
    FAIL("expected btfkit::FileError");
  } catch (const btfkit::FileError& e) {
    CHECK(e.file() == missing);
    CHECK_THAT(std::string(e.what()), Catch::Matchers::Contains(missing.string()));
  }
  CHECK_THROWS_AS(btfkit::read_file(dir.path), btfkit::FileError);  // a directory is not a file
}
