#pragma once
// Images inside btfkit are float32 linear radiance, interleaved channels, row-major, row 0 at the
// top. Bit depth and transfer curve (sRGB) exist only at the edges: load_image decodes into linear
// float, save_image encodes. All file I/O goes through OpenImageIO, but for EXR files of the
// common layouts, which OpenEXRCore reads (core/exr_decode).
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace btfkit {

enum class Transfer {
  Auto,    // load: what the file says where it can be trusted, else by bit depth (load_image)
  Linear,  // values are linear radiance
  SRGB,    // IEC 61966-2-1 curve
  Gamma,   // a pure power: linear = value^gamma (TransferCurve::gamma); load only
};

// A transfer curve with its exponent: what --transfer and the rig files' "transfer" name, spelt
// "auto", "srgb", "linear" or "gamma:G" (G in [0.2, 5]). Converts from a plain Transfer.
struct TransferCurve {
  Transfer kind = Transfer::Auto;
  double gamma = 1;  // Transfer::Gamma only
  TransferCurve() = default;
  TransferCurve(Transfer k) : kind(k) {}  // NOLINT(google-explicit-constructor): a plain curve
  static TransferCurve power(double gamma);  // Transfer::Gamma; throws Error outside [0.2, 5]
  bool operator==(const TransferCurve& o) const { return kind == o.kind && (kind != Transfer::Gamma || gamma == o.gamma); }
  std::string name() const;  // the spelling above; "gamma:1.8"
};

// Where a loaded image's curve came from.
enum class TransferSource {
  Asked,     // ImageLoadOptions::transfer was not Auto
  Declared,  // the file says (PNG: an sRGB chunk, an ICC profile or gAMA; EXR and float: linear;
             // TIFF, JPEG: the colour space OpenImageIO reports)
  ByDepth,   // the file says nothing that can be trusted: 8-bit sRGB, deeper linear
};

enum class PixelDepth {
  Auto,  // save: from the extension (8-bit for .jpg, 16-bit for .png/.tif, half for .exr)
  U8,
  U16,
  Half,
  Float,
};

// Acquisition metadata carried through files where the format allows (OpenImageIO 2.4): EXR keeps
// both as header attributes, PNG both as text chunks; TIFF and JPEG keep only the exposure (EXIF).
struct ImageMetadata {
  std::optional<double> exposure_s;  // EXIF ExposureTime, seconds
  std::optional<double> gain;        // sensor gain, linear (btfkit:gain)
  // load: the curve the values were decoded with (Linear for float files), and why; not saved.
  TransferCurve decoded_with = Transfer::Linear;
  TransferSource decoded_because = TransferSource::Declared;
};

struct Image {
  int width = 0, height = 0, channels = 0;
  std::vector<float> pixels;  // width * height * channels
  ImageMetadata meta;

  Image() = default;
  Image(int w, int h, int c, float fill = 0.0f)
      : width(w), height(h), channels(c), pixels(size_t(w) * size_t(h) * size_t(c), fill) {}
  float& at(int x, int y, int c = 0) { return pixels[(size_t(y) * width + x) * channels + c]; }
  float at(int x, int y, int c = 0) const { return pixels[(size_t(y) * width + x) * channels + c]; }
  bool empty() const { return pixels.empty(); }
};

// Transfer::Auto decides per file (docs/formats.md, "Transfer curves"):
// - float data (EXR, float TIFF) is linear, whatever is asked;
// - PNG: an sRGB chunk or an ICC profile (iCCP) is sRGB; else a gAMA chunk is its power (gAMA 1.0
//   is linear: btfkit's own frames); else nothing is declared. OpenImageIO 2.4 calls every PNG
//   sRGB, so its word is not taken;
// - other formats: the colour space OpenImageIO reports (sRGB, linear, GammaG);
// - nothing declared: 8-bit is sRGB, 16-bit linear (machine-vision cameras write linear 16-bit
//   PNG and TIFF without colour information; 8-bit files are mostly sRGB).
// The largest image any reader decodes, in pixels: a file's header is checked against it before
// anything is allocated (a 100-byte PNG may claim 20000 x 20000). 150 megapixels, the largest
// camera sensors; the environment variable BTFKIT_MAX_IMAGE_PIXELS overrides it.
std::uint64_t max_image_pixels();
constexpr int kMaxImageChannels = 16;

struct ImageLoadOptions {
  TransferCurve transfer = Transfer::Auto;  // how to decode integer pixel values
  std::uint64_t max_pixels = 0;             // 0: max_image_pixels()
};

struct ImageWriteOptions {
  PixelDepth depth = PixelDepth::Auto;
  Transfer transfer = Transfer::Auto;
  int png_compression = 3;  // zlib level 0-9; 3 is 1.2-2x faster than 6 and <1% larger (measured)
  int jpeg_quality = 95;
};

// Throws btfkit::FileError naming the file on any failure (missing, corrupt, unsupported).
Image load_image(const std::filesystem::path& path, const ImageLoadOptions& options = {});
// The same from an encoded file held in memory (a zip entry, say); `name` picks the format by its
// extension (EXR bytes are known by their magic number first, as load_image knows PNG and EXR)
// and names the image in errors. Throws btfkit::FileError.
Image decode_image(std::string_view bytes, const std::filesystem::path& name, const ImageLoadOptions& options = {});
// Writes the file in the format given by its extension. Not atomic: see core/atomic_file.hpp for
// crash-safe writing. Values outside [0, 1] are clamped for integer formats.
void save_image(const Image& image, const std::filesystem::path& path,
                const ImageWriteOptions& options = {});

// "auto", "srgb", "linear" or "gamma:G" (option and JSON spelling); throws Error naming the choices.
TransferCurve parse_transfer(const std::string& name);
// For summaries: "sRGB (the file says so)", "linear (more than 8 bits, nothing declared)", "gamma 1.8 (asked)".
std::string describe_decoding(const ImageMetadata& meta);

// The sRGB transfer functions, exact piecewise form.
float srgb_to_linear(float v);
float linear_to_srgb(float v);

}  // namespace btfkit
