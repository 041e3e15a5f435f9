#pragma once
// From a V4L2 buffer to btfkit's linear float Image (core/image.hpp).
//
// Supported formats, and the transfer curve each is assumed to carry when the option says
// Transfer::Auto (native_transfer):
//
//   format                          channels  assumed curve  why
//   YUYV, UYVY (BT.601 limited)     3         sRGB           UVC cameras output gamma-encoded video
//   MJPG, JPEG                      3 (or 1)  sRGB           as above; decoded by core decode_image
//   RGB3 (RGB24), BGR3 (BGR24)      3         sRGB           as above
//   GREY (8-bit luma)               1         sRGB           UVC-style luma is gamma-encoded video;
//                                                            raw machine-vision mono: set Linear
//   Y16 (16-bit LE), Y10, Y12       1         linear         raw sensor values
//   Bayer 8-bit RGGB BA81 GRBG GBRG 3         linear         raw sensor values
//   Bayer 16-bit RG16 BYR2 GR16 GB16,
//   10/12-bit in 16 (RG10 ... GB12) 3         linear         raw sensor values
//
// 10- and 12-bit formats are little-endian 16-bit words with the value in the low bits; they are
// normalised by 1023 and 4095, the 16-bit ones by 65535, 8-bit ones by 255. Bayer mosaics are
// demosaiced bilinearly after decoding the transfer curve (interpolation in linear light): each
// missing colour is the mean of that colour's samples in the 3 x 3 neighbourhood (the 2 or 4
// nearest, fewer at the image border). No white balance, colour matrix or black level is applied.
#include <cstdint>
#include <span>
#include <string>
#include <string_view>

#include "core/image.hpp"

namespace btfkit::acquisition {

struct PixelConversionOptions {
  // Auto: the curve in the table above. Linear, SRGB or a gamma override it for every format.
  TransferCurve transfer = Transfer::Auto;
};

// Where the pixels are in a mapped buffer (from VIDIOC_G_FMT / S_FMT).
struct PixelLayout {
  std::uint32_t fourcc = 0;          // V4L2_PIX_FMT_*
  int width = 0, height = 0;
  std::uint32_t bytes_per_line = 0;  // 0: tightly packed; ignored for compressed formats
};

bool is_supported_pixel_format(std::uint32_t fourcc);
// The curve assumed for Transfer::Auto (Linear or SRGB). Throws btfkit::Error for an unsupported format.
Transfer native_transfer(std::uint32_t fourcc);
// "YUYV", "MJPG", "RG16": the four characters of a V4L2 fourcc (trailing spaces kept: "Y16 ").
std::string fourcc_to_string(std::uint32_t fourcc);
// The inverse; a name of 1 to 4 characters is padded with spaces ("Y16" -> "Y16 "). Throws btfkit::Error otherwise.
std::uint32_t fourcc_from_string(std::string_view name);

// Converts `bytes` (bytesused of the buffer) laid out as `layout`. Throws btfkit::Error naming the
// format for an unsupported format, a short buffer or an undecodable JPEG.
Image convert_frame(std::span<const std::uint8_t> bytes, const PixelLayout& layout,
                    const PixelConversionOptions& options = {});

}  // namespace btfkit::acquisition
