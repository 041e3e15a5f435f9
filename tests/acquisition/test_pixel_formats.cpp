#include <linux/videodev2.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <functional>
#include <vector>

#include "acquisition/pixel_formats.hpp"
#include "core/error.hpp"
#include "support/temp_dir.hpp"

using namespace btfkit;
using namespace btfkit::acquisition;
using Catch::Matchers::Contains;

namespace {

Image convert(const std::vector<std::uint8_t>& bytes, std::uint32_t fourcc, int w, int h,
              TransferCurve transfer = Transfer::Auto, std::uint32_t bytes_per_line = 0) {
  return convert_frame(bytes, PixelLayout{fourcc, w, h, bytes_per_line}, PixelConversionOptions{transfer});
}

// A Bayer mosaic of `rgb` with the 2 x 2 colour tile `tile` (0 R, 1 G, 2 B), as 16-bit LE codes
// of full scale `max_code`, or 8-bit codes when `max_code` is 255.
std::vector<std::uint8_t> mosaic(const Image& rgb, const int (&tile)[4], int max_code) {
  const bool wide = max_code > 255;
  std::vector<std::uint8_t> bytes(static_cast<size_t>(rgb.width * rgb.height * (wide ? 2 : 1)));
  for (int y = 0; y < rgb.height; ++y)
    for (int x = 0; x < rgb.width; ++x) {
      const int colour = tile[(y & 1) * 2 + (x & 1)];
      const auto code = unsigned(std::lround(rgb.at(x, y, colour) * max_code));
      const size_t i = size_t(y * rgb.width + x);
      if (wide) {
        bytes[2 * i] = std::uint8_t(code & 0xff);
        bytes[2 * i + 1] = std::uint8_t(code >> 8);
      } else {
        bytes[i] = std::uint8_t(code);
      }
    }
  return bytes;
}

Image smooth_rgb(int w, int h, const std::function<float(int, int, int)>& f) {
  Image image(w, h, 3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < 3; ++c) image.at(x, y, c) = f(x, y, c);
  return image;
}

// Largest |a - b| over pixels at least `border` pixels from the edge.
float max_interior_error(const Image& a, const Image& b, int border) {
  float worst = 0;
  for (int y = border; y < a.height - border; ++y)
    for (int x = border; x < a.width - border; ++x)
      for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(a.at(x, y, c) - b.at(x, y, c)));
  return worst;
}

struct BayerCase {
  std::uint32_t fourcc;
  int tile[4];
  int max_code;
};
const BayerCase kBayerCases[] = {
    {V4L2_PIX_FMT_SRGGB8, {0, 1, 1, 2}, 255},     {V4L2_PIX_FMT_SBGGR8, {2, 1, 1, 0}, 255},
    {V4L2_PIX_FMT_SGRBG8, {1, 0, 2, 1}, 255},     {V4L2_PIX_FMT_SGBRG8, {1, 2, 0, 1}, 255},
    {V4L2_PIX_FMT_SRGGB16, {0, 1, 1, 2}, 65535},  {V4L2_PIX_FMT_SBGGR16, {2, 1, 1, 0}, 65535},
    {V4L2_PIX_FMT_SGRBG16, {1, 0, 2, 1}, 65535},  {V4L2_PIX_FMT_SGBRG16, {1, 2, 0, 1}, 65535},
    {V4L2_PIX_FMT_SRGGB10, {0, 1, 1, 2}, 1023},   {V4L2_PIX_FMT_SGBRG12, {1, 2, 0, 1}, 4095},
};

}  // namespace

TEST_CASE("fourcc names convert both ways and reject bad names", "[v4l2]") {
  CHECK(fourcc_from_string("YUYV") == V4L2_PIX_FMT_YUYV);
  CHECK(fourcc_from_string("Y16") == V4L2_PIX_FMT_Y16);  // padded with a space
  CHECK(fourcc_to_string(V4L2_PIX_FMT_MJPEG) == "MJPG");
  CHECK(fourcc_to_string(V4L2_PIX_FMT_SRGGB16) == "RG16");
  CHECK_THROWS_WITH(fourcc_from_string("YUYV2"), Contains("not a fourcc"));
  CHECK_THROWS_AS(fourcc_from_string(""), Error);
}

TEST_CASE("each format states its transfer curve: video formats sRGB, raw formats linear", "[v4l2]") {
  for (auto f : {V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_MJPEG, V4L2_PIX_FMT_RGB24, V4L2_PIX_FMT_GREY})
    CHECK(native_transfer(f) == Transfer::SRGB);
  for (auto f : {V4L2_PIX_FMT_Y16, V4L2_PIX_FMT_Y10, V4L2_PIX_FMT_SRGGB8, V4L2_PIX_FMT_SBGGR16, V4L2_PIX_FMT_SGRBG12})
    CHECK(native_transfer(f) == Transfer::Linear);
  CHECK_FALSE(is_supported_pixel_format(V4L2_PIX_FMT_H264));
  CHECK_THROWS_WITH(convert({0, 0}, V4L2_PIX_FMT_H264, 1, 1), Contains("H264") && Contains("not supported"));
}

TEST_CASE("YUYV decodes BT.601 limited range to RGB", "[v4l2]") {
  // Pixel pairs Y0 U Y1 V: white and black sharing neutral chroma, then a coloured pair.
  const std::vector<std::uint8_t> bytes = {235, 128, 16, 128, 100, 150, 126, 100};
  const Image linear = convert(bytes, V4L2_PIX_FMT_YUYV, 4, 1, Transfer::Linear);
  REQUIRE(linear.channels == 3);
  for (int c = 0; c < 3; ++c) {
    CHECK(linear.at(0, 0, c) == Approx(1.0f).margin(1e-6));
    CHECK(linear.at(1, 0, c) == Approx(0.0f).margin(1e-6));
  }
  // By hand: Y' = 84/219, Pb = 22/224, Pr = -28/224; R = Y' + 1.402 Pr, G = Y' - 0.344136 Pb - 0.714136 Pr,
  // B = Y' + 1.772 Pb.
  CHECK(linear.at(2, 0, 0) == Approx(0.208312).margin(1e-5));
  CHECK(linear.at(2, 0, 1) == Approx(0.439030).margin(1e-5));
  CHECK(linear.at(2, 0, 2) == Approx(0.557597).margin(1e-5));
  // The second pixel of the pair shares the chroma: Y' = 110/219 shifts all three equally.
  const float shift = float((126 - 100) / 219.0);
  for (int c = 0; c < 3; ++c) CHECK(linear.at(3, 0, c) - linear.at(2, 0, c) == Approx(shift).margin(1e-5));

  // Pure red (Y 81, Cb 90, Cr 240) comes back red within rounding of the 8-bit codes.
  const Image red = convert({81, 90, 81, 240}, V4L2_PIX_FMT_YUYV, 2, 1, Transfer::Linear);
  CHECK(red.at(0, 0, 0) == Approx(1.0f).margin(0.005));
  CHECK(red.at(0, 0, 1) == Approx(0.0f).margin(0.005));
  CHECK(red.at(0, 0, 2) == Approx(0.0f).margin(0.005));

  // By default the result is decoded with the sRGB curve; UYVY is the same data reordered.
  const Image srgb = convert(bytes, V4L2_PIX_FMT_YUYV, 4, 1);
  CHECK(srgb.at(2, 0, 1) == Approx(srgb_to_linear(0.439030f)).margin(1e-5));
  const Image uyvy = convert({128, 235, 128, 16, 150, 100, 100, 126}, V4L2_PIX_FMT_UYVY, 4, 1, Transfer::Linear);
  CHECK(uyvy.pixels == linear.pixels);

  CHECK_THROWS_WITH(convert({16, 128, 16, 128, 16, 128}, V4L2_PIX_FMT_YUYV, 3, 1), Contains("even width"));
}

TEST_CASE("RGB24, BGR24 and GREY honour the row stride and the transfer option", "[v4l2]") {
  // 2 x 2 GREY with 3 bytes per line: the third byte of each row is padding.
  const std::vector<std::uint8_t> grey = {0, 51, 99, 204, 255, 99};
  const Image linear = convert(grey, V4L2_PIX_FMT_GREY, 2, 2, Transfer::Linear, 3);
  CHECK(linear.pixels == std::vector<float>{0.0f, 0.2f, 0.8f, 1.0f});
  const Image decoded = convert(grey, V4L2_PIX_FMT_GREY, 2, 2, Transfer::Auto, 3);
  CHECK(decoded.at(1, 0) == Approx(srgb_to_linear(0.2f)).margin(1e-6));
  // A rig file's "transfer": "gamma:1.8": code / 255, to the power 1.8.
  const Image gamma = convert(grey, V4L2_PIX_FMT_GREY, 2, 2, parse_transfer("gamma:1.8"), 3);
  CHECK(gamma.at(1, 0) == Approx(std::pow(0.2, 1.8)).margin(1e-6));
  CHECK(gamma.at(0, 1) == Approx(std::pow(0.8, 1.8)).margin(1e-6));
  const Image y16 = convert({0x34, 0x12}, V4L2_PIX_FMT_Y16, 1, 1, parse_transfer("gamma:2.5"));
  CHECK(y16.at(0, 0) == Approx(std::pow(0x1234 / 65535.0, 2.5)).margin(1e-7));

  const std::vector<std::uint8_t> rgb = {255, 51, 0};
  CHECK(convert(rgb, V4L2_PIX_FMT_RGB24, 1, 1, Transfer::Linear).pixels == std::vector<float>{1.0f, 0.2f, 0.0f});
  CHECK(convert(rgb, V4L2_PIX_FMT_BGR24, 1, 1, Transfer::Linear).pixels == std::vector<float>{0.0f, 0.2f, 1.0f});
  CHECK(convert(rgb, V4L2_PIX_FMT_RGB24, 1, 1).at(0, 0, 1) == Approx(srgb_to_linear(0.2f)).margin(1e-6));

  CHECK_THROWS_WITH(convert(grey, V4L2_PIX_FMT_GREY, 2, 3, Transfer::Auto, 3), Contains("needs 8"));
}

TEST_CASE("Y16 is little-endian full 16-bit, Y10 and Y12 sit in the low bits, all linear", "[v4l2]") {
  const Image y16 = convert({0x34, 0x12, 0xff, 0xff}, V4L2_PIX_FMT_Y16, 2, 1);
  CHECK(y16.at(0, 0) == Approx(0x1234 / 65535.0).epsilon(1e-6));
  CHECK(y16.at(1, 0) == 1.0f);
  const Image y10 = convert({0xff, 0x03, 0x00, 0x02}, V4L2_PIX_FMT_Y10, 2, 1);
  CHECK(y10.at(0, 0) == 1.0f);
  CHECK(y10.at(1, 0) == Approx(512 / 1023.0).epsilon(1e-6));
  CHECK(convert({0xff, 0x0f}, V4L2_PIX_FMT_Y12, 1, 1).at(0, 0) == 1.0f);
  // Override: treat the values as sRGB-encoded.
  CHECK(convert({0x34, 0x12}, V4L2_PIX_FMT_Y16, 1, 1, Transfer::SRGB).at(0, 0) ==
        Approx(srgb_to_linear(0x1234 / 65535.0f)).epsilon(1e-5));
}

TEST_CASE("Bayer mosaics of a flat colour demosaic to exactly that colour, borders included", "[v4l2]") {
  for (const auto& bayer : kBayerCases) {
    INFO("format " << fourcc_to_string(bayer.fourcc));
    const float r = 60.0f / 255, g = 153.0f / 255, b = 204.0f / 255;  // exact in every bit depth used
    const Image flat = smooth_rgb(6, 4, [&](int, int, int c) { return c == 0 ? r : c == 1 ? g : b; });
    const Image out = convert(mosaic(flat, bayer.tile, bayer.max_code), bayer.fourcc, 6, 4);
    REQUIRE(out.channels == 3);
    for (int y = 0; y < 4; ++y)
      for (int x = 0; x < 6; ++x)
        for (int c = 0; c < 3; ++c) REQUIRE(out.at(x, y, c) == Approx(flat.at(x, y, c)).margin(1.0 / bayer.max_code));
  }
}

TEST_CASE("bilinear demosaicing reproduces a linear ramp in the interior and bounds the error of a smooth image", "[v4l2]") {
  // A ramp: bilinear interpolation of a plane is exact, up to 16-bit quantisation.
  const Image ramp = smooth_rgb(32, 24, [](int x, int y, int c) { return 0.05f + 0.01f * x + 0.01f * y + 0.05f * c; });  // at most 0.69
  // A smooth image: the interpolation error is bounded by the second derivatives (0.4 / 36 here)
  // times the squared sample spacing (at most 1 for greens, 2 for diagonal reds and blues) / 2.
  const Image wave = smooth_rgb(32, 24, [](int x, int y, int c) {
    return 0.5f + 0.4f * std::sin(x / 6.0f + c) * std::cos(y / 6.0f);
  });
  for (const auto& bayer : kBayerCases) {
    if (bayer.max_code == 255) continue;
    INFO("format " << fourcc_to_string(bayer.fourcc));
    CHECK(max_interior_error(convert(mosaic(ramp, bayer.tile, bayer.max_code), bayer.fourcc, 32, 24), ramp, 1) <
          2.0f / bayer.max_code);
    CHECK(max_interior_error(convert(mosaic(wave, bayer.tile, bayer.max_code), bayer.fourcc, 32, 24), wave, 1) <
          0.4f / 36 * 2 + 2.0f / bayer.max_code);
  }
  // The pattern matters: an RGGB mosaic read as BGGR swaps red and blue.
  const int rggb[4] = {0, 1, 1, 2};
  const Image swapped = convert(mosaic(ramp, rggb, 65535), V4L2_PIX_FMT_SBGGR16, 32, 24);
  CHECK(max_interior_error(swapped, ramp, 1) > 0.05f);
}

TEST_CASE("MJPEG frames decode through decode_image with the sRGB curve unless overridden", "[v4l2]") {
  test::TempDir dir("mjpeg");
  const Image source(16, 8, 3, srgb_to_linear(0.5f));
  save_image(source, dir / "f.jpg");
  const std::string jpeg = test::slurp(dir / "f.jpg");
  const std::vector<std::uint8_t> bytes(jpeg.begin(), jpeg.end());

  const Image image = convert(bytes, V4L2_PIX_FMT_MJPEG, 16, 8);
  REQUIRE(image.channels == 3);
  CHECK(image.at(7, 3, 1) == Approx(srgb_to_linear(0.5f)).margin(0.01));
  CHECK(convert(bytes, V4L2_PIX_FMT_MJPEG, 16, 8, Transfer::Linear).at(7, 3, 1) == Approx(0.5f).margin(0.01));
  CHECK_THROWS_WITH(convert(bytes, V4L2_PIX_FMT_MJPEG, 32, 8), Contains("the JPEG is 16 x 8"));
  CHECK_THROWS_AS(convert({0xff, 0xd8, 0x00}, V4L2_PIX_FMT_MJPEG, 16, 8), Error);
}
