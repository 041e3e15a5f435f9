#include <unistd.h>

#include <atomic>
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "core/checksum.hpp"
#include "core/error.hpp"
#include "support/temp_dir.hpp"

namespace fs = std::filesystem;

using btfkit::test::TempDir;

TEST_CASE("sha256_hex matches the FIPS 180-2 test vectors", "[checksum]") {
  CHECK(btfkit::sha256_hex("abc") == "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  CHECK(btfkit::sha256_hex("") == "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  CHECK(btfkit::sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq") ==
        "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  CHECK(btfkit::sha256_hex(std::string(1000000, 'a')) ==
        "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
  CHECK(btfkit::sha256_hex(std::string("a\0b", 3)) != btfkit::sha256_hex("a"));  // bytes, not C strings
}

TEST_CASE("sha256_file streams the file and equals the digest of its bytes", "[checksum]") {
  TempDir dir;
  // 3.25 MiB + 7 bytes: several whole 1 MiB chunks and a ragged tail.
  std::string contents((13u << 18) + 7, '\0');
  std::mt19937 rng(11);
  for (char& ch : contents) ch = char(rng() & 0xFF);
  const fs::path path = dir / "capture.bin";
  std::ofstream(path, std::ios::binary).write(contents.data(), std::streamsize(contents.size()));

  CHECK(btfkit::sha256_file(path) == btfkit::sha256_hex(contents));

  const fs::path empty = dir / "empty";
  std::ofstream{empty};
  CHECK(btfkit::sha256_file(empty) == "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
}

TEST_CASE("sha256_file throws FileError naming the file", "[checksum][errors]") {
  TempDir dir;
  const fs::path missing = dir / "missing.bin";
  try {
    btfkit::sha256_file(missing);
    FAIL("expected btfkit::FileError");
  } catch (const btfkit::FileError& e) {
    CHECK(e.file() == missing);
    CHECK_THAT(std::string(e.what()), Catch::Matchers::Contains(missing.string()));
  }
  CHECK_THROWS_AS(btfkit::sha256_file(dir.path), btfkit::FileError);  // reading a directory fails
}
