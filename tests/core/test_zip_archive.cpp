#include <fstream>

#include <catch2/catch.hpp>

#include "core/error.hpp"
#include "core/image.hpp"
#include "core/zip_archive.hpp"
#include "support/temp_dir.hpp"
#include "support/zip_writer.hpp"

using namespace btfkit;

TEST_CASE("zip archive: entry names and bytes round trip", "[core][zip]") {
  test::TempDir dir("zip");
  std::string big(200000, '\0');
  for (size_t i = 0; i < big.size(); ++i) big[i] = char((i * 7919) % 251);
  test::write_zip(dir / "a.zip", {{"wool/tl000 pl000 tv000 pv000.jpg", "hello"}, {"wool/big.bin", big}, {"empty", ""}});
  const ZipArchive z(dir / "a.zip");
  CHECK(z.names() == std::vector<std::string>{"wool/tl000 pl000 tv000 pv000.jpg", "wool/big.bin", "empty"});
  CHECK(z.read("wool/tl000 pl000 tv000 pv000.jpg") == "hello");
  CHECK(z.read("wool/big.bin") == big);
  CHECK(z.read("empty").empty());
  CHECK_THROWS_WITH(z.read("nope.jpg"), Catch::Matchers::Contains("a.zip: nope.jpg: no such entry"));
}

TEST_CASE("zip archive: not a zip, missing, and a damaged entry are errors naming the file", "[core][zip]") {
  test::TempDir dir("zip-bad");
  std::ofstream(dir / "text.zip") << "this is not a zip archive, only text that is long enough";
  CHECK_THROWS_WITH(ZipArchive(dir / "text.zip"), Catch::Matchers::Contains("text.zip: cannot open as a zip archive"));
  CHECK_THROWS_WITH(ZipArchive(dir / "missing.zip"), Catch::Matchers::Contains("missing.zip: cannot open as a zip archive"));

  // A stored (uncompressed) entry with one byte flipped: libzip's CRC check must catch it.
  const std::string payload(5000, 'q');
  test::write_zip(dir / "d.zip", {{"x.bin", payload}}, true);
  std::string bytes = test::slurp(dir / "d.zip");
  const size_t at = bytes.find(payload);
  REQUIRE(at != std::string::npos);
  bytes[at + 100] = 'Q';
  std::ofstream(dir / "d.zip", std::ios::binary | std::ios::trunc) << bytes;
  const ZipArchive z(dir / "d.zip");
  CHECK_THROWS_WITH(z.read("x.bin"), Catch::Matchers::Contains("d.zip: x.bin: cannot read the entry") &&
                                         Catch::Matchers::Contains("CRC"));
}

TEST_CASE("decode_image from memory equals load_image from the file", "[core][zip][image]") {
  test::TempDir dir("decode");
  Image img(9, 5, 3);
  for (size_t i = 0; i < img.pixels.size(); ++i) img.pixels[i] = float(i % 17) / 16.0f;
  for (const char* name : {"a.jpg", "a.png", "a.exr"}) {
    save_image(img, dir / name);
    const Image from_file = load_image(dir / name, {Transfer::SRGB});
    const Image from_memory = decode_image(test::slurp(dir / name), name, {Transfer::SRGB});
    CHECK(from_memory.width == 9);
    CHECK(from_memory.channels == 3);
    CHECK(from_memory.pixels == from_file.pixels);
  }
  CHECK_THROWS_WITH(decode_image("garbage bytes", "x.jpg"), Catch::Matchers::Contains("x.jpg"));
}
