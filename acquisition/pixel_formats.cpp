#include "acquisition/pixel_formats.hpp"

#include <linux/videodev2.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <optional>
#include <vector>

#include "core/error.hpp"

namespace btfkit::acquisition {
namespace {

enum class Kind { Yuv422, Jpeg, Rgb24, Bgr24, Mono8, Mono16, Bayer8, Bayer16 };

// A Bayer pattern as the colour (0 R, 1 G, 2 B) of the 2 x 2 tile, row-major from the top left.
using BayerTile = std::array<int, 4>;
constexpr BayerTile kRGGB{0, 1, 1, 2}, kBGGR{2, 1, 1, 0}, kGRBG{1, 0, 2, 1}, kGBRG{1, 2, 0, 1};

struct FormatTraits {
  Kind kind;
  Transfer transfer;    // assumed for Transfer::Auto
  int max_code = 255;   // full scale of one sample
  BayerTile tile{};     // Bayer formats only
  int y_offset = 0;     // 4:2:2 formats: byte offset of the first luma sample in a 4-byte group
};

std::optional<FormatTraits> traits_of(std::uint32_t fourcc) {
  using T = Transfer;
  switch (fourcc) {
    case V4L2_PIX_FMT_YUYV: return FormatTraits{Kind::Yuv422, T::SRGB, 255, {}, 0};
    case V4L2_PIX_FMT_UYVY: return FormatTraits{Kind::Yuv422, T::SRGB, 255, {}, 1};
    case V4L2_PIX_FMT_MJPEG:
    case V4L2_PIX_FMT_JPEG: return FormatTraits{Kind::Jpeg, T::SRGB};
    case V4L2_PIX_FMT_RGB24: return FormatTraits{Kind::Rgb24, T::SRGB};
    case V4L2_PIX_FMT_BGR24: return FormatTraits{Kind::Bgr24, T::SRGB};
    case V4L2_PIX_FMT_GREY: return FormatTraits{Kind::Mono8, T::SRGB};
    case V4L2_PIX_FMT_Y16: return FormatTraits{Kind::Mono16, T::Linear, 65535};
    case V4L2_PIX_FMT_Y10: return FormatTraits{Kind::Mono16, T::Linear, 1023};
    case V4L2_PIX_FMT_Y12: return FormatTraits{Kind::Mono16, T::Linear, 4095};
    case V4L2_PIX_FMT_SRGGB8: return FormatTraits{Kind::Bayer8, T::Linear, 255, kRGGB};
    case V4L2_PIX_FMT_SBGGR8: return FormatTraits{Kind::Bayer8, T::Linear, 255, kBGGR};
    case V4L2_PIX_FMT_SGRBG8: return FormatTraits{Kind::Bayer8, T::Linear, 255, kGRBG};
    case V4L2_PIX_FMT_SGBRG8: return FormatTraits{Kind::Bayer8, T::Linear, 255, kGBRG};
    case V4L2_PIX_FMT_SRGGB16: return FormatTraits{Kind::Bayer16, T::Linear, 65535, kRGGB};
    case V4L2_PIX_FMT_SBGGR16: return FormatTraits{Kind::Bayer16, T::Linear, 65535, kBGGR};
    case V4L2_PIX_FMT_SGRBG16: return FormatTraits{Kind::Bayer16, T::Linear, 65535, kGRBG};
    case V4L2_PIX_FMT_SGBRG16: return FormatTraits{Kind::Bayer16, T::Linear, 65535, kGBRG};
    case V4L2_PIX_FMT_SRGGB12: return FormatTraits{Kind::Bayer16, T::Linear, 4095, kRGGB};
    case V4L2_PIX_FMT_SBGGR12: return FormatTraits{Kind::Bayer16, T::Linear, 4095, kBGGR};
    case V4L2_PIX_FMT_SGRBG12: return FormatTraits{Kind::Bayer16, T::Linear, 4095, kGRBG};
    case V4L2_PIX_FMT_SGBRG12: return FormatTraits{Kind::Bayer16, T::Linear, 4095, kGBRG};
    case V4L2_PIX_FMT_SRGGB10: return FormatTraits{Kind::Bayer16, T::Linear, 1023, kRGGB};
    case V4L2_PIX_FMT_SBGGR10: return FormatTraits{Kind::Bayer16, T::Linear, 1023, kBGGR};
    case V4L2_PIX_FMT_SGRBG10: return FormatTraits{Kind::Bayer16, T::Linear, 1023, kGRBG};
    case V4L2_PIX_FMT_SGBRG10: return FormatTraits{Kind::Bayer16, T::Linear, 1023, kGBRG};
    default: return std::nullopt;
  }
}

FormatTraits require_traits(std::uint32_t fourcc) {
  const auto traits = traits_of(fourcc);
  if (!traits) throw Error("pixel format '" + fourcc_to_string(fourcc) + "' is not supported");
  return *traits;
}

int bytes_per_pixel(Kind kind) {
  switch (kind) {
    case Kind::Yuv422: case Kind::Mono16: case Kind::Bayer16: return 2;
    case Kind::Rgb24: case Kind::Bgr24: return 3;
    default: return 1;
  }
}

float decode(float encoded, const TransferCurve& transfer) {
  switch (transfer.kind) {
    case Transfer::SRGB: return srgb_to_linear(encoded);
    case Transfer::Gamma: return float(std::pow(double(encoded), transfer.gamma));
    default: return encoded;
  }
}

// A lookup table from integer codes to linear values (codes above full scale saturate).
std::vector<float> code_table(int max_code, int table_size, const TransferCurve& transfer) {
  std::vector<float> table(static_cast<size_t>(table_size));
  for (int code = 0; code < table_size; ++code)
    table[size_t(code)] = decode(float(std::min(code, max_code)) / float(max_code), transfer);
  return table;
}

// One sample plane (mono or Bayer raw) as linear float.
Image sample_plane(std::span<const std::uint8_t> bytes, const PixelLayout& layout, size_t stride,
                   bool sixteen_bit, int max_code, const TransferCurve& transfer) {
  const std::vector<float> table = code_table(max_code, sixteen_bit ? 65536 : 256, transfer);
  Image plane(layout.width, layout.height, 1);
  for (int y = 0; y < layout.height; ++y) {
    const std::uint8_t* row = bytes.data() + size_t(y) * stride;
    for (int x = 0; x < layout.width; ++x) {
      const unsigned code = sixteen_bit ? unsigned(row[2 * x]) | (unsigned(row[2 * x + 1]) << 8) : row[x];
      plane.at(x, y) = table[code];
    }
  }
  return plane;
}

Image demosaic_bilinear(const Image& raw, const BayerTile& tile) {
  auto colour_at = [&](int x, int y) { return tile[size_t((y & 1) * 2 + (x & 1))]; };
  Image rgb(raw.width, raw.height, 3);
  for (int y = 0; y < raw.height; ++y) {
    for (int x = 0; x < raw.width; ++x) {
      std::array<float, 3> sum{0, 0, 0};
      std::array<int, 3> count{0, 0, 0};
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const int xx = x + dx, yy = y + dy;
          if (xx < 0 || yy < 0 || xx >= raw.width || yy >= raw.height) continue;
          const int c = colour_at(xx, yy);
          sum[size_t(c)] += raw.at(xx, yy);
          ++count[size_t(c)];
        }
      }
      const int own = colour_at(x, y);
      for (int c = 0; c < 3; ++c)
        rgb.at(x, y, c) = c == own ? raw.at(x, y) : sum[size_t(c)] / float(count[size_t(c)]);
    }
  }
  return rgb;
}

// BT.601, limited range (Y' 16-235, Cb Cr 16-240), to gamma-encoded R'G'B' in [0, 1].
std::array<float, 3> bt601_limited_to_rgb(int y, int cb, int cr) {
  constexpr double kr = 0.299, kb = 0.114, kg = 1 - kr - kb;
  const double luma = (y - 16) / 219.0;
  const double pb = (cb - 128) / 224.0, pr = (cr - 128) / 224.0;
  const double r = luma + 2 * (1 - kr) * pr;
  const double g = luma - 2 * kb * (1 - kb) / kg * pb - 2 * kr * (1 - kr) / kg * pr;
  const double b = luma + 2 * (1 - kb) * pb;
  auto unit = [](double v) { return float(std::clamp(v, 0.0, 1.0)); };
  return {unit(r), unit(g), unit(b)};
}

Image convert_yuv422(std::span<const std::uint8_t> bytes, const PixelLayout& layout, size_t stride,
                     int y_offset, const TransferCurve& transfer) {
  if (layout.width % 2 != 0)
    throw Error("pixel format '" + fourcc_to_string(layout.fourcc) + "' needs an even width, got " +
                std::to_string(layout.width));
  // YUYV: Y0 U Y1 V; UYVY: U Y0 V Y1.
  const int u_offset = y_offset == 0 ? 1 : 0;
  Image image(layout.width, layout.height, 3);
  for (int y = 0; y < layout.height; ++y) {
    const std::uint8_t* row = bytes.data() + size_t(y) * stride;
    for (int x = 0; x < layout.width; x += 2) {
      const std::uint8_t* group = row + 2 * x;
      const int cb = group[u_offset], cr = group[u_offset + 2];
      for (int k = 0; k < 2; ++k) {
        const auto rgb = bt601_limited_to_rgb(group[y_offset + 2 * k], cb, cr);
        for (int c = 0; c < 3; ++c) image.at(x + k, y, c) = decode(rgb[size_t(c)], transfer);
      }
    }
  }
  return image;
}

Image convert_rgb24(std::span<const std::uint8_t> bytes, const PixelLayout& layout, size_t stride,
                    bool bgr, const TransferCurve& transfer) {
  const std::vector<float> table = code_table(255, 256, transfer);
  Image image(layout.width, layout.height, 3);
  for (int y = 0; y < layout.height; ++y) {
    const std::uint8_t* row = bytes.data() + size_t(y) * stride;
    for (int x = 0; x < layout.width; ++x)
      for (int c = 0; c < 3; ++c) image.at(x, y, c) = table[row[3 * x + (bgr ? 2 - c : c)]];
  }
  return image;
}

}  // namespace

bool is_supported_pixel_format(std::uint32_t fourcc) { return traits_of(fourcc).has_value(); }

Transfer native_transfer(std::uint32_t fourcc) { return require_traits(fourcc).transfer; }

std::string fourcc_to_string(std::uint32_t fourcc) {
  std::string name(4, ' ');
  for (int i = 0; i < 4; ++i) {
    const char c = char((fourcc >> (8 * i)) & 0xff);
    name[size_t(i)] = (c >= 32 && c < 127) ? c : '?';
  }
  return name;
}

std::uint32_t fourcc_from_string(std::string_view name) {
  if (name.empty() || name.size() > 4)
    throw Error("pixel format '" + std::string(name) + "' is not a fourcc (1 to 4 characters, e.g. YUYV, MJPG)");
  std::uint32_t fourcc = 0;
  for (size_t i = 0; i < 4; ++i)
    fourcc |= std::uint32_t(std::uint8_t(i < name.size() ? name[i] : ' ')) << (8 * i);
  return fourcc;
}

Image convert_frame(std::span<const std::uint8_t> bytes, const PixelLayout& layout,
                    const PixelConversionOptions& options) {
  const FormatTraits traits = require_traits(layout.fourcc);
  const std::string name = fourcc_to_string(layout.fourcc);
  const TransferCurve transfer = options.transfer.kind == Transfer::Auto ? TransferCurve(traits.transfer) : options.transfer;
  if (layout.width <= 0 || layout.height <= 0)
    throw Error("pixel format '" + name + "': no pixels (" + std::to_string(layout.width) + " x " +
                std::to_string(layout.height) + ")");

  if (traits.kind == Kind::Jpeg) {
    const std::string_view data(reinterpret_cast<const char*>(bytes.data()), bytes.size());
    Image image = decode_image(data, "frame.jpg", ImageLoadOptions{transfer});
    if (image.width != layout.width || image.height != layout.height)
      throw Error("pixel format '" + name + "': the JPEG is " + std::to_string(image.width) + " x " +
                  std::to_string(image.height) + ", the format says " + std::to_string(layout.width) +
                  " x " + std::to_string(layout.height));
    return image;
  }

  const size_t row_bytes = size_t(layout.width) * size_t(bytes_per_pixel(traits.kind));
  const size_t stride = layout.bytes_per_line == 0 ? row_bytes : size_t(layout.bytes_per_line);
  if (stride < row_bytes)
    throw Error("pixel format '" + name + "': bytes per line " + std::to_string(stride) + " < " +
                std::to_string(row_bytes) + " needed for width " + std::to_string(layout.width));
  const size_t needed = stride * size_t(layout.height - 1) + row_bytes;
  if (bytes.size() < needed)
    throw Error("pixel format '" + name + "' " + std::to_string(layout.width) + " x " +
                std::to_string(layout.height) + ": buffer holds " + std::to_string(bytes.size()) +
                " bytes, needs " + std::to_string(needed));

  switch (traits.kind) {
    case Kind::Yuv422: return convert_yuv422(bytes, layout, stride, traits.y_offset, transfer);
    case Kind::Rgb24: return convert_rgb24(bytes, layout, stride, false, transfer);
    case Kind::Bgr24: return convert_rgb24(bytes, layout, stride, true, transfer);
    case Kind::Mono8: return sample_plane(bytes, layout, stride, false, traits.max_code, transfer);
    case Kind::Mono16: return sample_plane(bytes, layout, stride, true, traits.max_code, transfer);
    case Kind::Bayer8:
    case Kind::Bayer16: {
      if (layout.width < 2 || layout.height < 2)
        throw Error("pixel format '" + name + "': a Bayer mosaic needs at least 2 x 2 pixels");
      const Image raw = sample_plane(bytes, layout, stride, traits.kind == Kind::Bayer16, traits.max_code, transfer);
      return demosaic_bilinear(raw, traits.tile);
    }
    case Kind::Jpeg: break;
  }
  throw Error("pixel format '" + name + "' is not supported");
}

}  // namespace btfkit::acquisition
