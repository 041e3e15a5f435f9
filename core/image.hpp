#pragma once
// Images inside btfkit are float32 linear radiance, interleaved channels, row-major, row 0 at the
// top. Bit depth and transfer curve (sRGB) exist only at the edges: load_image decodes into linear
// float, save_image encodes. All file I/O goes through OpenImageIO.
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace btfkit {

enum class Transfer {
  Auto,    // load: what the file says (OpenImageIO's oiio:ColorSpace), else sRGB for 8-bit
           // integer files and linear for everything else. save: sRGB for 8-bit, else linear.
  Linear,  // values are linear radiance
  SRGB,    // IEC 61966-2-1 curve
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

struct ImageLoadOptions {
  Transfer transfer = Transfer::Auto;  // how to decode integer pixel values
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
// extension and names the image in errors. Throws btfkit::FileError.
Image decode_image(std::string_view bytes, const std::filesystem::path& name, const ImageLoadOptions& options = {});
// Writes the file in the format given by its extension. Not atomic: see core/atomic_file.hpp for
// crash-safe writing. Values outside [0, 1] are clamped for integer formats.
void save_image(const Image& image, const std::filesystem::path& path,
                const ImageWriteOptions& options = {});

// "auto", "srgb" or "linear" (option and JSON spelling); throws Error naming the choices.
Transfer parse_transfer(const std::string& name);

// The sRGB transfer functions, exact piecewise form.
float srgb_to_linear(float v);
float linear_to_srgb(float v);

}  // namespace btfkit
