#include <fstream>

#include <catch2/catch.hpp>

#include "core/error.hpp"
#include "core/image.hpp"
#include "input/zip_archive.hpp"
#include "support/temp_dir.hpp"
#include "support/zip_writer.hpp"

using namespace btfkit;

namespace {
// Overwrites the uncompressed size of every entry (local and central headers) with `claim`.
void claim_size(std::string& zip, std::uint32_t claim) {
  auto put_le = [&](size_t at) {
    for (int k = 0; k < 4; ++k) zip[at + size_t(k)] = char((claim >> (8 * k)) & 0xff);
  };
  for (size_t p = 0; (p = zip.find("PK\x03\x04", p)) != std::string::npos; p += 4) put_le(p + 22);
  for (size_t p = 0; (p = zip.find("PK\x01\x02", p)) != std::string::npos; p += 4) put_le(p + 24);
}
}  // namespace

TEST_CASE("zip archive: entry names and bytes round trip", "[input][zip]") {
  test::TempDir dir("zip");
  std::string big(200000, '\0');
  for (size_t i = 0; i < big.size(); ++i) big[i] = char((i * 7919) % 251);
  test::write_zip(dir / "a.zip", {{"wool/tl000 pl000 tv000 pv000.jpg", "hello"}, {"wool/big.bin", big}, {"empty", ""}});
  const input::ZipArchive z(dir / "a.zip");
  CHECK(z.names() == std::vector<std::string>{"wool/tl000 pl000 tv000 pv000.jpg", "wool/big.bin", "empty"});
  CHECK(z.read("wool/tl000 pl000 tv000 pv000.jpg") == "hello");
  CHECK(z.read("wool/big.bin") == big);
  CHECK(z.read("empty").empty());
  CHECK_THROWS_WITH(z.read("nope.jpg"), Catch::Matchers::Contains("a.zip: nope.jpg: no such entry"));
}

TEST_CASE("zip archive: not a zip, missing, and a damaged entry are errors naming the file", "[input][zip]") {
  test::TempDir dir("zip-bad");
  std::ofstream(dir / "text.zip") << "this is not a zip archive, only text that is long enough";
  CHECK_THROWS_WITH(input::ZipArchive(dir / "text.zip"), Catch::Matchers::Contains("text.zip: cannot open as a zip archive"));
  CHECK_THROWS_WITH(input::ZipArchive(dir / "missing.zip"), Catch::Matchers::Contains("missing.zip: cannot open as a zip archive"));

  // A stored (uncompressed) entry with one byte flipped: libzip's CRC check must catch it.
  const std::string payload(5000, 'q');
  test::write_zip(dir / "d.zip", {{"x.bin", payload}}, true);
  std::string bytes = test::slurp(dir / "d.zip");
  const size_t at = bytes.find(payload);
  REQUIRE(at != std::string::npos);
  bytes[at + 100] = 'Q';
  std::ofstream(dir / "d.zip", std::ios::binary | std::ios::trunc) << bytes;
  const input::ZipArchive z(dir / "d.zip");
  CHECK_THROWS_WITH(z.read("x.bin"), Catch::Matchers::Contains("d.zip: x.bin: cannot read the entry") &&
                                         Catch::Matchers::Contains("CRC"));
}

TEST_CASE("decode_image from memory equals load_image from the file", "[input][zip][image]") {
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

TEST_CASE("zip entries that claim gigabytes or inflate like a bomb are refused before reading", "[input][hostile][zip]") {
  test::TempDir dir("hostile-zip");
  test::write_zip(dir / "z.zip", {{"zeros.bin", std::string(1 << 16, '\0')}});
  std::string zip = test::slurp(dir / "z.zip");
  std::string claims_2g = zip, claims_500m = zip;
  claim_size(claims_2g, 1u << 31);
  claim_size(claims_500m, 500u << 20);
  std::ofstream(dir / "2g.zip", std::ios::binary) << claims_2g;
  std::ofstream(dir / "500m.zip", std::ios::binary) << claims_500m;
  CHECK_THROWS_WITH(input::ZipArchive(dir / "2g.zip").read("zeros.bin"),
                    Catch::Matchers::Contains("2g.zip: zeros.bin: claims 2147483648 bytes, more than the 1073741824"));
  CHECK_THROWS_WITH(input::ZipArchive(dir / "500m.zip").read("zeros.bin"), Catch::Matchers::Contains("500m.zip: zeros.bin: inflates") &&
                                                                         Catch::Matchers::Contains("-fold, more than 1000"));
  CHECK(input::ZipArchive(dir / "z.zip").read("zeros.bin").size() == 1 << 16);
}
