// Transfer curves on load: PNG's own colour chunks (OpenImageIO calls every PNG sRGB), the rule
// when a file declares nothing (8-bit sRGB, deeper linear), gamma curves, and the chunk reader on
// hostile input.
#include <catch2/catch.hpp>

#include <cfloat>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "core/error.hpp"
#include "core/image.hpp"
#include "core/png_chunks.hpp"
#include "support/temp_dir.hpp"

using namespace btfkit;
using Catch::Matchers::Contains;
using Catch::Matchers::StartsWith;
using test::TempDir;
namespace fs = std::filesystem;

namespace {

void write_file(const fs::path& p, const std::string& bytes) { std::ofstream(p, std::ios::binary) << bytes; }

// PNG's CRC-32 (ISO 3309), bit by bit: the reference definition.
std::uint32_t crc32(std::string_view bytes) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (unsigned char b : bytes) {
    c ^= b;
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return c ^ 0xFFFFFFFFu;
}

std::string be32(std::uint32_t v) { return {char(v >> 24), char(v >> 16), char(v >> 8), char(v)}; }

std::string chunk(const std::string& type, const std::string& data) {
  return be32(std::uint32_t(data.size())) + type + data + be32(crc32(type + data));
}

// `png` with `extra` inserted right after IHDR (8-byte signature, then IHDR's 25 bytes).
std::string with_chunk(const std::string& png, const std::string& extra) { return png.substr(0, 33) + extra + png.substr(33); }

// A ramp over every code of the depth (values k / max_code), one channel.
Image ramp(int codes) {
  Image img(codes, 1, 1);
  for (int k = 0; k < codes; ++k) img.pixels[size_t(k)] = float(k) / float(codes - 1);
  return img;
}

// The largest |loaded - f(stored code value)| over the ramp.
template <typename F>
double worst_against(const Image& loaded, const Image& codes, F f) {
  double worst = 0;
  for (size_t i = 0; i < codes.pixels.size(); ++i) worst = std::max(worst, std::abs(double(loaded.pixels[i]) - f(double(codes.pixels[i]))));
  return worst;
}

}  // namespace

TEST_CASE("transfer curves: names, gamma:G and errors", "[image][transfer]") {
  CHECK(parse_transfer("auto").kind == Transfer::Auto);
  CHECK(parse_transfer("srgb").kind == Transfer::SRGB);
  CHECK(parse_transfer("linear").kind == Transfer::Linear);
  const TransferCurve g = parse_transfer("gamma:1.8");
  CHECK(g.kind == Transfer::Gamma);
  CHECK(g.gamma == 1.8);
  CHECK(g.name() == "gamma:1.8");
  CHECK(parse_transfer(g.name()) == g);
  CHECK_FALSE(parse_transfer("gamma:2.2") == g);
  for (const char* bad : {"gamma:", "gamma:x", "gamma:1.8x", "sRGB", "log"})
    CHECK_THROWS_WITH(parse_transfer(bad), Contains("unknown transfer curve") && Contains("gamma:G"));
  CHECK_THROWS_WITH(parse_transfer("gamma:0"), Contains("outside 0.2..5"));
  CHECK_THROWS_WITH(parse_transfer("gamma:9"), Contains("outside 0.2..5"));
  TempDir dir;
  CHECK_THROWS_WITH(save_image(ramp(4), dir / "g.png", {.transfer = Transfer::Gamma}), Contains("not with a gamma curve"));
  CHECK_FALSE(fs::exists(dir / "g.png"));
}

TEST_CASE("PNG colour chunks: what btfkit writes, read back without decoding", "[image][transfer][png]") {
  TempDir dir;
  save_image(ramp(16), dir / "linear16.png", {.depth = PixelDepth::U16});
  save_image(ramp(16), dir / "srgb8.png", {.depth = PixelDepth::U8});
  const auto linear = read_png_colour_chunks(test::slurp(dir / "linear16.png"));
  REQUIRE(linear);
  CHECK_FALSE(linear->srgb);
  CHECK_FALSE(linear->icc);
  REQUIRE(linear->gamma);
  CHECK(*linear->gamma == 1.0);
  const auto srgb = read_png_colour_chunks(test::slurp(dir / "srgb8.png"));
  REQUIRE(srgb);
  CHECK(srgb->srgb);
  // From a file, the same.
  std::ifstream file(dir / "srgb8.png", std::ios::binary);
  CHECK(read_png_colour_chunks(file)->srgb);
  // Stripped: none left, and the image is the same.
  const std::string stripped = strip_png_colour_chunks(test::slurp(dir / "srgb8.png"));
  const auto none = read_png_colour_chunks(stripped);
  REQUIRE(none);
  CHECK_FALSE(none->srgb);
  CHECK_FALSE(none->icc);
  CHECK_FALSE(none->gamma);
  const Image a = load_image(dir / "srgb8.png", {.transfer = Transfer::Linear});
  write_file(dir / "stripped.png", stripped);
  const Image b = load_image(dir / "stripped.png", {.transfer = Transfer::Linear});
  CHECK(a.pixels == b.pixels);
  // An ICC profile counts as sRGB (image.hpp); a gAMA chunk gives its power.
  const auto icc = read_png_colour_chunks(with_chunk(stripped, chunk("iCCP", std::string("icc\0\0", 5))));
  CHECK(icc->icc);
  const auto gama = read_png_colour_chunks(with_chunk(stripped, chunk("gAMA", be32(55556))));
  CHECK(*gama->gamma == Approx(0.55556).epsilon(1e-12));
}

TEST_CASE("PNG colour chunks: hostile input is refused or read no further", "[image][transfer][png][errors]") {
  TempDir dir;
  save_image(ramp(16), dir / "a.png", {.depth = PixelDepth::U8});
  const std::string png = test::slurp(dir / "a.png");
  CHECK_FALSE(read_png_colour_chunks(std::string("GIF89a")));
  CHECK_FALSE(read_png_colour_chunks(std::string()));
  CHECK_THROWS_WITH(strip_png_colour_chunks("GIF89a"), Contains("no PNG signature"));
  // Cut inside a chunk: the reader keeps what it saw, the stripper refuses.
  const std::string cut = png.substr(0, png.size() - 20);
  CHECK(read_png_colour_chunks(cut));
  CHECK_THROWS_WITH(strip_png_colour_chunks(cut), Contains("truncated: the file ends inside its IDAT chunk"));
  // A length of 2^32 - 1 (beyond PNG's 2^31 - 1), which a naive skip would seek past: reading
  // stops there, before the sRGB chunk behind it.
  const std::string huge = with_chunk(png.substr(0, 33) + png.substr(33), be32(0xFFFFFFFFu) + "tEXt");
  const auto seen = read_png_colour_chunks(huge);
  REQUIRE(seen);
  CHECK_FALSE(seen->srgb);
  CHECK_THROWS_WITH(strip_png_colour_chunks(huge), Contains("damaged: the chunk at byte 33 claims a length beyond PNG's"));
  // The check before decoding: whole chunks to IEND, each with its CRC (this file's own crc32).
  CHECK_NOTHROW(check_png_chunks(png));
  CHECK_NOTHROW(check_png_chunks(with_chunk(png, chunk("tEXt", "key"))));
  CHECK_THROWS_WITH(check_png_chunks(cut), Contains("truncated: the file ends inside its IDAT chunk"));
  CHECK_THROWS_WITH(check_png_chunks(png.substr(0, png.size() - 12)), Contains("before the PNG's IEND chunk"));
  std::string bad_crc = png;
  bad_crc[png.size() - 13] = char(bad_crc[png.size() - 13] ^ 1);  // the IDAT chunk's CRC, just before IEND
  CHECK_THROWS_WITH(check_png_chunks(bad_crc), Contains("damaged: its IDAT chunk at byte") && Contains("fails its CRC check"));
  CHECK_THROWS_WITH(decode_image(bad_crc, "z/a.png"), StartsWith("z/a.png: damaged: its IDAT chunk"));
  // A chunk claiming more than the file holds is refused before libpng sees it: libpng would
  // first allocate what it claims (1.7 GB for a 10 KB file, found by the fuzzer).
  const std::string claims = with_chunk(png, be32(0x69696969u) + "tEXt");
  CHECK_THROWS_WITH(decode_image(claims, "z/claims.png"),
                    StartsWith("z/claims.png: truncated: the file ends inside its tEXt chunk at byte 33"));
  // gAMA of 0 is no gamma.
  CHECK_FALSE(read_png_colour_chunks(with_chunk(strip_png_colour_chunks(png), chunk("gAMA", be32(0))))->gamma);
}

TEST_CASE("auto decoding: a PNG that declares nothing is sRGB at 8 bits and linear at 16", "[image][transfer]") {
  // Machine-vision cameras write linear PNGs without colour chunks; OpenImageIO reports sRGB for
  // them, which decoded every 16-bit linear photo through the sRGB curve.
  TempDir dir;
  for (const int bits : {8, 16}) {
    INFO(bits << "-bit");
    const Image codes = ramp(bits == 8 ? 256 : 4096);
    const fs::path tagged = dir / ("tagged" + std::to_string(bits) + ".png"), bare = dir / ("bare" + std::to_string(bits) + ".png");
    save_image(codes, tagged, {.depth = bits == 8 ? PixelDepth::U8 : PixelDepth::U16, .transfer = Transfer::Linear});
    write_file(bare, strip_png_colour_chunks(test::slurp(tagged)));
    // Stored codes are the ramp's values (linear encoding, exact at 8 bits; 16-bit codes round).
    const double code_step = bits == 8 ? 0.5 / 255 : 0.5 / 65535;
    const Image declared = load_image(tagged);
    CHECK(declared.meta.decoded_with == Transfer::Linear);
    CHECK(declared.meta.decoded_because == TransferSource::Declared);
    CHECK(worst_against(declared, codes, [](double v) { return v; }) <= code_step + FLT_EPSILON);
    const Image rule = load_image(bare);
    CHECK(rule.meta.decoded_because == TransferSource::ByDepth);
    if (bits == 16) {
      CHECK(rule.meta.decoded_with == Transfer::Linear);
      CHECK(worst_against(rule, codes, [](double v) { return v; }) <= code_step + FLT_EPSILON);
      CHECK(describe_decoding(rule.meta) == "linear (more than 8 bits, nothing declared)");
    } else {
      CHECK(rule.meta.decoded_with == Transfer::SRGB);
      CHECK(worst_against(rule, codes, [](double v) { return double(srgb_to_linear(float(v))); }) <= 1e-6);
      CHECK(describe_decoding(rule.meta) == "sRGB (8-bit, nothing declared)");
    }
    // Asked: linear, and a gamma, whatever the file says.
    const Image asked = load_image(bare, {.transfer = Transfer::Linear});
    CHECK(asked.meta.decoded_because == TransferSource::Asked);
    CHECK(worst_against(asked, codes, [](double v) { return v; }) <= code_step + FLT_EPSILON);
    const Image g = load_image(tagged, {.transfer = TransferCurve::power(1.8)});
    CHECK(describe_decoding(g.meta) == "gamma 1.8 (asked)");
    // Against pow of the stored code values (code / max_code: what decoding as linear gives).
    CHECK(worst_against(g, asked, [](double v) { return std::pow(v, 1.8); }) <= 1e-6);
  }
}

TEST_CASE("auto decoding: a PNG's sRGB chunk or gAMA is its word, at any depth", "[image][transfer]") {
  TempDir dir;
  const Image codes = ramp(4096);
  save_image(codes, dir / "l.png", {.depth = PixelDepth::U16, .transfer = Transfer::Linear});
  const std::string bare = strip_png_colour_chunks(test::slurp(dir / "l.png"));
  const Image stored = load_image(dir / "l.png", {.transfer = Transfer::Linear});  // code / 65535
  // 16-bit with an sRGB chunk: sRGB, although the rule alone would say linear.
  write_file(dir / "srgb16.png", with_chunk(bare, chunk("sRGB", std::string(1, '\0'))));
  const Image s = load_image(dir / "srgb16.png");
  CHECK(s.meta.decoded_with == Transfer::SRGB);
  CHECK(s.meta.decoded_because == TransferSource::Declared);
  CHECK(worst_against(s, stored, [](double v) { return double(srgb_to_linear(float(v))); }) <= 1e-6);
  // gAMA 0.55556: the file's values are light^(1/1.8), so light = value^1.8.
  write_file(dir / "g18.png", with_chunk(bare, chunk("gAMA", be32(55556))));
  const Image g = load_image(dir / "g18.png");
  REQUIRE(g.meta.decoded_with.kind == Transfer::Gamma);
  CHECK(g.meta.decoded_with.gamma == Approx(1.8).epsilon(1e-4));
  CHECK(worst_against(g, stored, [](double v) { return std::pow(v, 1 / 0.55556); }) <= 1e-6);
  // From memory (a zip entry) the same as from the file.
  const Image m = decode_image(test::slurp(dir / "g18.png"), "g18.png");
  CHECK(m.pixels == g.pixels);
  CHECK(m.meta.decoded_with == g.meta.decoded_with);
}
