// libFuzzer target: image decoding as btfkit does it (core/image.cpp through OpenImageIO, EXR
// files first through OpenEXRCore (core/exr_decode), and btfkit's own PNG colour-chunk reader).
// The first byte chooses the format the bytes are decoded as; decode_image must return an image
// of the size it claims or throw btfkit::Error. OpenImageIO, OpenEXRCore and the codecs are
// Debian's builds, not instrumented: the fuzzer is guided by btfkit's code only and finds
// crashes in theirs, not their silent reads (docs/fuzzing.md).
#include <array>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string_view>

#include "core/image.hpp"
#include "core/png_chunks.hpp"
#include "tests/fuzz/fuzz_support.hpp"

using namespace btfkit;

namespace {
constexpr std::array<const char*, 7> kNames = {"in.png", "in.jpg", "in.exr", "in.tif", "in.hdr", "in.ppm", "in.bmp"};
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const char* name = kNames[data[0] % kNames.size()];
  const std::string_view bytes(reinterpret_cast<const char*>(data) + 1, size - 1);
  fuzz::expect_clean("PNG chunks", [&] {
    read_png_colour_chunks(bytes);
    check_png_chunks(bytes);
    strip_png_colour_chunks(bytes);
  });
  fuzz::expect_clean("decode_image", [&] {
    ImageLoadOptions options;
    options.max_pixels = 1 << 22;  // 4 MP: the fuzzer's memory, not a format's limit
    const Image image = decode_image(bytes, name, options);
    if (image.width <= 0 || image.height <= 0 || image.channels <= 0 ||
        image.pixels.size() != size_t(image.width) * size_t(image.height) * size_t(image.channels)) {
      std::fprintf(stderr, "btfkit fuzz: decode_image returned a %dx%dx%d image of %zu values\n", image.width,
                   image.height, image.channels, image.pixels.size());
      std::abort();
    }
  });
  return 0;
}
