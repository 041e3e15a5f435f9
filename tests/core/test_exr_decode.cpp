// The fast EXR path (core/exr_decode, OpenEXRCore from memory) against OpenImageIO's own reading of
// the same files (OpenEXR's C++ library underneath): the same pixels to the bit, the same
// metadata, and no answer, so that OpenImageIO decides, for every layout it does not take.
#include <OpenImageIO/imageio.h>

#include <catch2/catch.hpp>
#include <cstring>
#include <fstream>
#include <iterator>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "core/atomic_file.hpp"
#include "core/error.hpp"
#include "core/exr_decode.hpp"
#include "core/image.hpp"
#include "support/temp_dir.hpp"

using namespace btfkit;
namespace fs = std::filesystem;

namespace {

struct Layout {
  std::vector<std::string> channels;
  OIIO::TypeDesc type;
  std::string compression;
  int x = 0, y = 0;      // the data window's origin
  int tile = 0;          // > 0: a tiled file
};

// Writes w x h random values with OpenImageIO, reads them back with it, and returns both the file
// and OpenImageIO's floats.
std::pair<std::string, std::vector<float>> write_exr(const fs::path& path, const Layout& l, int w, int h, unsigned seed) {
  OIIO::ImageSpec spec(w, h, int(l.channels.size()), l.type);
  spec.x = l.x;
  spec.y = l.y;
  spec.full_x = 0;
  spec.full_y = 0;
  spec.channelnames = l.channels;
  spec.alpha_channel = -1;
  for (size_t c = 0; c < l.channels.size(); ++c)
    if (l.channels[c] == "A") spec.alpha_channel = int(c);
  spec.attribute("compression", l.compression);
  spec.attribute("ExposureTime", 1.0f / 60);
  spec.attribute("btfkit:gain", 2.5f);
  if (l.tile > 0) spec.tile_width = spec.tile_height = l.tile;
  std::vector<float> values(size_t(w) * size_t(h) * l.channels.size());
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-2.0f, 60000.0f);
  for (float& v : values) v = u(rng);
  auto out = OIIO::ImageOutput::create(path.string());
  REQUIRE(out);
  REQUIRE(out->open(path.string(), spec));
  REQUIRE(out->write_image(OIIO::TypeDesc::FLOAT, values.data()));
  REQUIRE(out->close());
  auto in = OIIO::ImageInput::open(path.string());
  REQUIRE(in);
  std::vector<float> back(values.size());
  REQUIRE(in->read_image(0, 0, 0, int(l.channels.size()), OIIO::TypeDesc::FLOAT, back.data()));
  return {read_file(path), back};
}

bool same_bits(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

}  // namespace

TEST_CASE("the fast EXR path decodes what OpenImageIO decodes, to the bit, with the metadata", "[core][exr]") {
  test::TempDir dir;
  const std::vector<std::vector<std::string>> channel_sets = {{"R", "G", "B"}, {"R", "G", "B", "A"}, {"Y"}, {"Y", "A"}};
  unsigned seed = 1;
  for (const auto& channels : channel_sets)
    for (const OIIO::TypeDesc type : {OIIO::TypeDesc::HALF, OIIO::TypeDesc::FLOAT})
      for (const char* compression : {"none", "rle", "zips", "zip", "pxr24"})
        for (const bool offset : {false, true}) {
          if (channels.size() == 4 && type == OIIO::TypeDesc::HALF) continue;  // left to OpenImageIO (below)
          const Layout l{channels, type, compression, offset ? 5 : 0, offset ? -3 : 0};
          INFO(channels.size() << " channels, " << type.c_str() << ", " << compression << (offset ? ", data window at (5, -3)" : ""));
          const int w = 37, h = 45;  // not a multiple of any compression's lines per chunk
          const auto [bytes, oiio] = write_exr(dir.path / "a.exr", l, w, h, seed++);
          const std::optional<Image> image = decode_exr(bytes, "a.exr", 1000000);
          REQUIRE(image.has_value());
          CHECK(image->width == w);
          CHECK(image->height == h);
          CHECK(image->channels == int(channels.size()));
          CHECK(same_bits(image->pixels, oiio));
          REQUIRE(image->meta.exposure_s.has_value());
          CHECK(*image->meta.exposure_s == double(1.0f / 60));
          REQUIRE(image->meta.gain.has_value());
          CHECK(*image->meta.gain == 2.5);
          CHECK(image->meta.decoded_with == Transfer::Linear);
          // load_image takes the same path (and so gives the same answer).
          const Image loaded = load_image(dir.path / "a.exr");
          CHECK(same_bits(loaded.pixels, oiio));
        }
}

TEST_CASE("an EXR header attribute claiming more bytes than the file has is refused before any decoder reads it", "[core][exr][hostile]") {
  // The fuzzer's input (tests/fuzz/corpus/image_decode): a 1936-byte EXR whose string attribute
  // btfkit:gain claims 0x6e000001 bytes; OpenEXR allocated that much (2.2 GB of RSS).
  const fs::path seed = fs::path(BTFKIT_SOURCE_DIR) / "tests/fuzz/corpus/image_decode/exr-huge-attribute";
  std::ifstream in(seed, std::ios::binary);
  const std::string input((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  REQUIRE(input.size() == 1937);
  const std::string bytes = input.substr(1);  // the fuzz target's first byte chooses the format
  CHECK_THROWS_WITH(check_exr_header(bytes, "x.exr"),
                    Catch::Matchers::Contains("x.exr: is not a valid EXR file: its header attribute 'btfkit:gain' claims 1845493761 bytes"));
  CHECK_THROWS_WITH(decode_image(bytes, "x.exr"), Catch::Matchers::Contains("claims 1845493761 bytes"));
  // A file OpenImageIO wrote passes, whole; cut inside its header it does not.
  test::TempDir dir;
  const auto [good, oiio] = write_exr(dir.path / "g.exr", {{"R", "G", "B"}, OIIO::TypeDesc::HALF, "zip"}, 8, 8, 1);
  CHECK_NOTHROW(check_exr_header(good, "g.exr"));
  CHECK_THROWS_WITH(check_exr_header(good.substr(0, 40), "g.exr"), Catch::Matchers::Contains("g.exr: is not a valid EXR file: its header ends"));
}

TEST_CASE("the fast EXR path leaves other layouts and damaged files to OpenImageIO", "[core][exr]") {
  test::TempDir dir;
  const fs::path file = dir.path / "b.exr";
  SECTION("tiled") {
    const auto [bytes, oiio] = write_exr(file, {{"R", "G", "B"}, OIIO::TypeDesc::HALF, "zip", 0, 0, 16}, 40, 33, 7);
    CHECK_FALSE(decode_exr(bytes, file, 1000000).has_value());
    CHECK(same_bits(load_image(file).pixels, oiio));  // OpenImageIO reads it
  }
  SECTION("channels that are not R, G, B (A) or Y (A)") {
    for (const auto& channels : std::vector<std::vector<std::string>>{{"Z"}, {"R", "G"}, {"R", "G", "B", "A", "Z"}, {"diffuse.R"}}) {
      const auto [bytes, oiio] = write_exr(file, {channels, OIIO::TypeDesc::FLOAT, "zip"}, 9, 8, 3);
      CHECK_FALSE(decode_exr(bytes, file, 1000000).has_value());
      CHECK(same_bits(load_image(file).pixels, oiio));
    }
  }
  SECTION("half R, G, B, A, lossy compressions (OpenEXRCore 3.1.5 decodes them otherwise) and PIZ (slower there)") {
    for (const Layout& l : {Layout{{"R", "G", "B", "A"}, OIIO::TypeDesc::HALF, "zip"}, Layout{{"R", "G", "B"}, OIIO::TypeDesc::FLOAT, "b44"},
                            Layout{{"R", "G", "B"}, OIIO::TypeDesc::HALF, "piz"}, Layout{{"R", "G", "B"}, OIIO::TypeDesc::FLOAT, "piz"},
                            Layout{{"R", "G", "B"}, OIIO::TypeDesc::HALF, "b44a"}, Layout{{"R", "G", "B"}, OIIO::TypeDesc::HALF, "dwaa"}}) {
      INFO(l.channels.size() << " channels, " << l.type.c_str() << ", " << l.compression);
      const auto [bytes, oiio] = write_exr(file, l, 37, 45, 11);
      CHECK_FALSE(decode_exr(bytes, file, 1000000).has_value());
      CHECK(same_bits(load_image(file).pixels, oiio));
    }
  }
  SECTION("integer channels") {
    const auto [bytes, oiio] = write_exr(file, {{"R", "G", "B"}, OIIO::TypeDesc::UINT, "zip"}, 9, 8, 3);
    CHECK_FALSE(decode_exr(bytes, file, 1000000).has_value());
  }
  SECTION("truncated: no answer here, and load_image still refuses it by name") {
    const auto [bytes, oiio] = write_exr(file, {{"R", "G", "B"}, OIIO::TypeDesc::HALF, "zip"}, 64, 64, 5);
    for (const size_t keep : {size_t(3), size_t(100), bytes.size() / 2, bytes.size() - 1}) {
      INFO("first " << keep << " of " << bytes.size() << " bytes");
      std::optional<Image> got;
      try {  // a header cut short is refused here already (check_exr_header), later cuts fall through
        got = decode_exr(bytes.substr(0, keep), file, 1000000);
      } catch (const FileError& e) {
        CHECK_THAT(e.what(), Catch::Matchers::Contains("b.exr: is not a valid EXR file"));
      }
      CHECK_FALSE(got.has_value());
      write_file_atomically(file, bytes.substr(0, keep));
      CHECK_THROWS_AS(load_image(file), FileError);
    }
  }
  SECTION("not an EXR") {
    CHECK_FALSE(looks_like_exr("\x89PNG\r\n\x1a\n"));
    CHECK_FALSE(decode_exr("\x89PNG\r\n\x1a\n", file, 1000000).has_value());
    CHECK_FALSE(decode_exr("", file, 1000000).has_value());
  }
  SECTION("more pixels than the limit: refused before the image is allocated") {
    const auto [bytes, oiio] = write_exr(file, {{"R", "G", "B"}, OIIO::TypeDesc::HALF, "zip"}, 30, 20, 5);
    CHECK_THROWS_WITH(decode_exr(bytes, file, 599), Catch::Contains("b.exr") && Catch::Contains("30x20 pixels, more than the 599"));
    CHECK(decode_exr(bytes, file, 600).has_value());
  }
}
