#include "core/image.hpp"

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <mutex>
#include <string_view>
#include <system_error>

#include "core/atomic_file.hpp"
#include "core/error.hpp"
#include "core/exr_decode.hpp"
#include "core/png_chunks.hpp"

namespace btfkit {

namespace {

// The caller parallelises over files, so OIIO must not fan out inside one file as well: "threads"
// = 1 keeps OIIO's own conversions on the calling thread, and "exr_threads" = -1 gives OpenEXR a
// pool of zero workers (OIIO maps -1 to Imf::setGlobalThreadCount(0)), so each EXR is decoded by
// the thread that asked for it instead of queueing on one shared pool.
void configure_oiio_once() {
  static std::once_flag once;
  std::call_once(once, [] {
    OIIO::attribute("threads", 1);
    OIIO::attribute("exr_threads", -1);
  });
}

// OIIO error text can span lines; FileError is printed on one.
std::string one_line(std::string text, std::string_view fallback) {
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  if (text.empty()) return std::string(fallback);
  std::replace(text.begin(), text.end(), '\n', ';');
  return text;
}

std::string lowercase(std::string_view s) {
  std::string out(s);
  for (char& ch : out) ch = char(std::tolower(static_cast<unsigned char>(ch)));
  return out;
}

// --- decoding ------------------------------------------------------------------------------------

// A declared power-law curve (value = light^(1/g)): linear within 1 %, else gamma:g if in range.
std::optional<TransferCurve> curve_of_gamma(double g) {
  if (std::abs(g - 1) < 0.01) return Transfer::Linear;
  if (g >= 0.2 && g <= 5) return TransferCurve::power(g);
  return std::nullopt;
}

// What OpenImageIO says of a file's transfer curve, in any common spelling ("sRGB",
// "srgb_texture"; "Linear", "lin_srgb", "scene_linear"; "Gamma1.8").
std::optional<TransferCurve> declared_transfer(const OIIO::ImageSpec& spec) {
  const std::string cs = lowercase(spec.get_string_attribute("oiio:ColorSpace"));
  if (cs.starts_with("srgb")) return Transfer::SRGB;
  if (cs.starts_with("lin") || cs == "scene_linear") return Transfer::Linear;
  if (cs.starts_with("gamma")) {
    char* end = nullptr;
    const double g = std::strtod(cs.c_str() + 5, &end);
    if (end != cs.c_str() + 5 && *end == '\0') return curve_of_gamma(g);
  }
  return std::nullopt;
}

// What a PNG's own chunks say (PNG: sRGB and iCCP take precedence over gAMA).
std::optional<TransferCurve> declared_transfer(const PngColourChunks& png) {
  if (png.srgb || png.icc) return Transfer::SRGB;
  if (png.gamma) return curve_of_gamma(1 / *png.gamma);
  return std::nullopt;
}

struct Decoding {
  TransferCurve curve;
  TransferSource source;
};

// `png`: the chunks of a PNG file (OpenImageIO's word on a PNG is not taken; image.hpp).
Decoding decode_transfer(const OIIO::ImageSpec& spec, const TransferCurve& requested,
                         const std::optional<PngColourChunks>& png) {
  if (spec.format.is_floating_point()) return {Transfer::Linear, TransferSource::Declared};
  if (requested.kind != Transfer::Auto) return {requested, TransferSource::Asked};
  if (const auto declared = png ? declared_transfer(*png) : declared_transfer(spec))
    return {*declared, TransferSource::Declared};
  return {spec.format.basetype == OIIO::TypeDesc::UINT8 ? Transfer::SRGB : Transfer::Linear, TransferSource::ByDepth};
}

float decode_value(float v, const TransferCurve& curve) {
  switch (curve.kind) {
    case Transfer::SRGB: return srgb_to_linear(v);
    case Transfer::Gamma: return float(std::pow(double(v), curve.gamma));
    default: return v;
  }
}

// 8- and 16-bit decoding: one exact value per code (a table, instead of one pow() per sample);
// the sRGB tables are built once (thread-safe static initialisation).
template <int Bits>
std::vector<float> decode_table(const TransferCurve& curve) {
  constexpr int max_code = (1 << Bits) - 1;
  std::vector<float> t(size_t(max_code) + 1);
  for (int code = 0; code <= max_code; ++code) t[size_t(code)] = decode_value(float(code) / float(max_code), curve);
  return t;
}

template <int Bits>
const std::vector<float>& srgb_decode_table() {
  static const std::vector<float> table = decode_table<Bits>(Transfer::SRGB);
  return table;
}

template <typename Code>
void decode_integer(const std::vector<Code>& codes, Image& image, const TransferCurve& curve, int alpha) {
  constexpr int bits = 8 * int(sizeof(Code));
  constexpr float max_code = float(std::numeric_limits<Code>::max());
  std::vector<float> own;
  const float* table = nullptr;
  if (curve.kind == Transfer::SRGB) table = srgb_decode_table<bits>().data();
  if (curve.kind == Transfer::Gamma) table = (own = decode_table<bits>(curve)).data();
  const int channels = image.channels;
  for (size_t i = 0; i < codes.size(); ++i) {
    const bool colour = int(i % size_t(channels)) != alpha;  // alpha is never transfer-encoded
    image.pixels[i] = (table && colour) ? table[codes[i]] : float(codes[i]) / max_code;
  }
}

// Reads a numeric attribute; PNG keeps ours as text chunks, so a string is parsed too.
std::optional<double> numeric_attribute(const OIIO::ImageSpec& spec, const char* name) {
  const OIIO::ParamValue* p = spec.find_attribute(name);
  if (!p) return std::nullopt;
  if (p->type() == OIIO::TypeString) {
    const std::string text = p->get_string();
    char* end = nullptr;
    const double value = std::strtod(text.c_str(), &end);
    if (end == text.c_str() || *end != '\0') return std::nullopt;
    return value;
  }
  if (p->type().basetype == OIIO::TypeDesc::DOUBLE && p->type().aggregate == OIIO::TypeDesc::SCALAR)
    return *static_cast<const double*>(p->data());
  const float value = p->get_float(std::numeric_limits<float>::quiet_NaN());
  if (std::isnan(value)) return std::nullopt;
  return double(value);
}

// --- encoding ------------------------------------------------------------------------------------

const char* depth_name(PixelDepth depth) {
  switch (depth) {
    case PixelDepth::U8: return "8-bit";
    case PixelDepth::U16: return "16-bit";
    case PixelDepth::Half: return "half-float";
    case PixelDepth::Float: return "float";
    case PixelDepth::Auto: break;
  }
  return "auto";
}

OIIO::TypeDesc oiio_type(PixelDepth depth) {
  switch (depth) {
    case PixelDepth::U8: return OIIO::TypeDesc::UINT8;
    case PixelDepth::U16: return OIIO::TypeDesc::UINT16;
    case PixelDepth::Half: return OIIO::TypeDesc::HALF;
    case PixelDepth::Float:
    case PixelDepth::Auto: break;
  }
  return OIIO::TypeDesc::FLOAT;
}

// Keyed by OIIO's format name (chosen from the extension).
PixelDepth default_depth(std::string_view format) {
  if (format == "png" || format == "tiff" || format == "pnm") return PixelDepth::U16;
  if (format == "openexr") return PixelDepth::Half;
  if (format == "hdr") return PixelDepth::Float;
  return PixelDepth::U8;  // jpeg and the other 8-bit formats
}

// Checked before the file is opened, so an impossible request never truncates an existing file.
// Formats not listed are checked after opening, against what OIIO's writer agreed to store.
bool format_supports(std::string_view format, PixelDepth depth, int channels) {
  if (format == "jpeg") return depth == PixelDepth::U8 && (channels == 1 || channels == 3);
  if (format == "png") return (depth == PixelDepth::U8 || depth == PixelDepth::U16) && channels <= 4;
  if (format == "openexr") return depth == PixelDepth::Half || depth == PixelDepth::Float;
  return true;
}

int alpha_channel_for(int channels) { return channels == 4 ? 3 : channels == 2 ? 1 : -1; }

// Clamps to [0, 1] (NaN to 0), applies the transfer curve, rounds to the nearest code.
template <typename Code>
std::vector<Code> encode_integer(const Image& image, Transfer transfer, int alpha) {
  constexpr float max_code = float(std::numeric_limits<Code>::max());
  std::vector<Code> codes(image.pixels.size());
  const int channels = image.channels;
  for (size_t i = 0; i < codes.size(); ++i) {
    float v = image.pixels[i];
    v = v > 0.0f ? (v < 1.0f ? v : 1.0f) : 0.0f;
    if (transfer == Transfer::SRGB && int(i % size_t(channels)) != alpha) v = linear_to_srgb(v);
    codes[i] = Code(v * max_code + 0.5f);
  }
  return codes;
}

std::string format_decimal(double value) {
  std::array<char, 32> text{};
  std::snprintf(text.data(), text.size(), "%.17g", value);  // round-trips a double exactly
  return text.data();
}

void set_metadata(OIIO::ImageSpec& spec, const ImageMetadata& meta, std::string_view format) {
  // OIIO 2.4's PNG writer drops numeric attributes but keeps strings as tEXt chunks, so PNG gets
  // decimal text; everywhere else a float attribute (EXIF ExposureTime, EXR header attributes).
  const bool as_text = format == "png";
  auto put = [&](const char* name, double value) {
    if (as_text)
      spec.attribute(name, format_decimal(value));
    else
      spec.attribute(name, float(value));
  };
  if (meta.exposure_s) put("ExposureTime", *meta.exposure_s);
  if (meta.gain) put("btfkit:gain", *meta.gain);
}

void remove_quietly(const std::filesystem::path& path) {
  std::error_code ignored;
  std::filesystem::remove(path, ignored);
}

}  // namespace

// --- transfer functions --------------------------------------------------------------------------

TransferCurve TransferCurve::power(double gamma) {
  if (!(gamma >= 0.2 && gamma <= 5)) {
    std::array<char, 64> text{};
    std::snprintf(text.data(), text.size(), "transfer curve gamma:%g is outside 0.2..5", gamma);
    throw Error(text.data());
  }
  TransferCurve c(Transfer::Gamma);
  c.gamma = gamma;
  return c;
}

std::string TransferCurve::name() const {
  switch (kind) {
    case Transfer::Auto: return "auto";
    case Transfer::Linear: return "linear";
    case Transfer::SRGB: return "srgb";
    case Transfer::Gamma: break;
  }
  std::array<char, 32> text{};
  std::snprintf(text.data(), text.size(), "gamma:%g", gamma);
  return text.data();
}

TransferCurve parse_transfer(const std::string& name) {
  if (name == "auto") return Transfer::Auto;
  if (name == "srgb") return Transfer::SRGB;
  if (name == "linear") return Transfer::Linear;
  if (name.starts_with("gamma:")) {
    const std::string value = name.substr(6);
    char* end = nullptr;
    const double g = std::strtod(value.c_str(), &end);
    if (!value.empty() && *end == '\0') return TransferCurve::power(g);
  }
  throw Error("unknown transfer curve '" + name + "' (auto, srgb, linear or gamma:G, e.g. gamma:1.8)");
}

std::string describe_decoding(const ImageMetadata& meta) {
  const TransferCurve& c = meta.decoded_with;
  std::string curve = c.kind == Transfer::SRGB ? "sRGB" : c.kind == Transfer::Gamma ? "gamma " + c.name().substr(6) : "linear";
  switch (meta.decoded_because) {
    case TransferSource::Asked: return curve + " (asked)";
    case TransferSource::Declared: return curve + " (the file says so)";
    case TransferSource::ByDepth: return curve + (c.kind == Transfer::SRGB ? " (8-bit, nothing declared)" : " (more than 8 bits, nothing declared)");
  }
  return curve;
}

// IEC 61966-2-1, evaluated in double. The standard's two pieces do not quite meet: the encoding
// steps down by about 3e-8 at 0.0031308, far below one 16-bit code (1.5e-5).
float srgb_to_linear(float v) {
  const double x = v;
  return float(x <= 0.04045 ? x / 12.92 : std::pow((x + 0.055) / 1.055, 2.4));
}

float linear_to_srgb(float v) {
  const double x = v;
  return float(x <= 0.0031308 ? x * 12.92 : 1.055 * std::pow(x, 1.0 / 2.4) - 0.055);
}

// --- load ----------------------------------------------------------------------------------------

std::uint64_t max_image_pixels() {
  static const std::uint64_t limit = [] {
    const char* text = std::getenv("BTFKIT_MAX_IMAGE_PIXELS");
    if (!text || !*text) return std::uint64_t(150'000'000);
    char* end = nullptr;
    const unsigned long long v = std::strtoull(text, &end, 10);
    if (*end != '\0' || v == 0 || text[0] == '-')
      throw Error(std::string("BTFKIT_MAX_IMAGE_PIXELS must be a positive whole number, not '") + text + "'");
    return std::uint64_t(v);
  }();
  return limit;
}

namespace {

// Decodes an opened image into linear float (what load_image and decode_image share).
Image read_opened(OIIO::ImageInput& in, const std::filesystem::path& name, const ImageLoadOptions& options,
                  const std::optional<PngColourChunks>& png) {
  in.threads(1);
  const OIIO::ImageSpec spec = in.spec();
  if (spec.deep) throw FileError(name, "deep images are not supported");
  if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0) throw FileError(name, "image has no pixels");
  const std::uint64_t pixels = std::uint64_t(spec.width) * std::uint64_t(spec.height);
  const std::uint64_t limit = options.max_pixels ? options.max_pixels : max_image_pixels();
  if (pixels > limit)
    throw FileError(name, "is " + std::to_string(spec.width) + "x" + std::to_string(spec.height) + " pixels, more than the " +
                              std::to_string(limit) + " an image may have (BTFKIT_MAX_IMAGE_PIXELS raises the limit)");
  if (spec.nchannels > kMaxImageChannels)
    throw FileError(name, "has " + std::to_string(spec.nchannels) + " channels; at most " +
                              std::to_string(kMaxImageChannels) + " are read");

  Image image(spec.width, spec.height, spec.nchannels);
  const Decoding decoding = decode_transfer(spec, options.transfer, png);
  const TransferCurve& transfer = decoding.curve;
  const int channels = spec.nchannels;
  const auto basetype = OIIO::TypeDesc::BASETYPE(spec.format.basetype);

  bool ok = false;
  if (basetype == OIIO::TypeDesc::UINT8) {
    std::vector<uint8_t> codes(image.pixels.size());
    ok = in.read_image(0, 0, 0, channels, OIIO::TypeDesc::UINT8, codes.data());
    if (ok) decode_integer(codes, image, transfer, spec.alpha_channel);
  } else if (basetype == OIIO::TypeDesc::UINT16) {
    std::vector<uint16_t> codes(image.pixels.size());
    ok = in.read_image(0, 0, 0, channels, OIIO::TypeDesc::UINT16, codes.data());
    if (ok) decode_integer(codes, image, transfer, spec.alpha_channel);
  } else {
    // Float data is linear whatever is asked; other integer types come back normalised to [0, 1].
    ok = in.read_image(0, 0, 0, channels, OIIO::TypeDesc::FLOAT, image.pixels.data());
    const bool integer = !spec.format.is_floating_point();
    if (ok && integer && transfer.kind != Transfer::Linear) {
      for (size_t i = 0; i < image.pixels.size(); ++i)
        if (int(i % size_t(channels)) != spec.alpha_channel) image.pixels[i] = decode_value(image.pixels[i], transfer);
    }
  }
  if (!ok) throw FileError(name, one_line(in.geterror(), "cannot read pixels"));
  // libjpeg decodes a truncated or corrupt file to the end, grey where the data stopped, and only
  // warns ("Premature end of JPEG file"): that is a damaged photo, not one to measure.
  if (const std::string warning = in.geterror(); !warning.empty() && std::string_view(in.format_name()) == "jpeg")
    throw FileError(name, one_line(warning, "damaged JPEG") + " (the file is damaged or truncated)");

  image.meta.exposure_s = numeric_attribute(spec, "ExposureTime");
  image.meta.gain = numeric_attribute(spec, "btfkit:gain");
  image.meta.decoded_with = transfer;
  image.meta.decoded_because = decoding.source;
  in.close();
  return image;
}

// A PNG's colour chunks, once its structure and CRCs are checked: libpng would print its own
// error for a truncated or damaged file on stderr before OpenImageIO's reached btfkit.
PngColourChunks checked_png_chunks(std::string_view bytes, const std::filesystem::path& name) {
  try {
    check_png_chunks(bytes);
  } catch (const Error& e) {
    throw FileError(name, e.what());
  }
  return read_png_colour_chunks(bytes).value_or(PngColourChunks{});
}

// Keep alpha as stored: by default OIIO premultiplies PNG/TIFF colour by alpha on read.
OIIO::ImageSpec read_config() {
  OIIO::ImageSpec config;
  config.attribute("oiio:UnassociatedAlpha", 1);
  return config;
}

// Decodes `bytes` with the reader for `format` (an extension without its dot).
Image decode_as(std::string_view bytes, const std::filesystem::path& name, const std::string& format,
                const ImageLoadOptions& options) {
  // A PNG's chunks are checked before libpng sees them: it would allocate what a chunk's length
  // claims (1.7 GB for a 10 KB file, found by the fuzzer) before finding the file too short.
  std::optional<PngColourChunks> png;
  if (read_png_colour_chunks(bytes.substr(0, 8)).has_value()) png = checked_png_chunks(bytes, name);
  OIIO::Filesystem::IOMemReader reader(bytes.data(), bytes.size());
  const OIIO::ImageSpec config = read_config();
  // The reader reads through the proxy only. (OIIO 2.4's open(name, config, proxy) still looks
  // for a file of that name; set_ioproxy does not.)
  auto in = OIIO::ImageInput::create(format);
  if (!in) throw FileError(name, one_line(OIIO::geterror(), "no image reader for this extension"));
  OIIO::ImageSpec spec;
  if (!in->set_ioproxy(&reader) || !in->open(name.string(), spec, config))
    throw FileError(name, one_line(in->geterror(), "cannot decode image"));
  if (std::string_view(in->format_name()) != "png") png.reset();
  return read_opened(*in, name, options, png);
}

// The first 8 bytes of a file (fewer if it is shorter): enough to tell PNG and EXR.
std::string file_head(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::string head(8, '\0');
  in.read(head.data(), std::streamsize(head.size()));
  head.resize(size_t(std::max<std::streamsize>(0, in.gcount())));
  return head;
}

}  // namespace

Image load_image(const std::filesystem::path& path, const ImageLoadOptions& options) {
  configure_oiio_once();
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw FileError(path, "no such file");
  // A PNG is read once, checked whole (see checked_png_chunks), and decoded from memory.
  const std::string head = file_head(path);
  if (head.size() == 8 && read_png_colour_chunks(head).has_value()) return decode_as(read_file(path), path, "png", options);
  if (looks_like_exr(head))
    if (auto image = decode_exr(read_file(path), path, options.max_pixels ? options.max_pixels : max_image_pixels()))
      return std::move(*image);
  const OIIO::ImageSpec config = read_config();
  auto in = OIIO::ImageInput::open(path.string(), &config);
  if (!in) throw FileError(path, one_line(OIIO::geterror(), "cannot open image"));
  return read_opened(*in, path, options, std::nullopt);
}

Image decode_image(std::string_view bytes, const std::filesystem::path& name, const ImageLoadOptions& options) {
  configure_oiio_once();
  if (auto image = decode_exr(bytes, name, options.max_pixels ? options.max_pixels : max_image_pixels()))
    return std::move(*image);
  const std::string ext = name.extension().string();
  return decode_as(bytes, name, ext.empty() ? ext : ext.substr(1), options);
}

// --- save ----------------------------------------------------------------------------------------

void save_image(const Image& image, const std::filesystem::path& path, const ImageWriteOptions& options) {
  configure_oiio_once();
  if (image.width <= 0 || image.height <= 0 || image.channels <= 0 ||
      image.pixels.size() != size_t(image.width) * size_t(image.height) * size_t(image.channels))
    throw FileError(path, "cannot save an image whose pixel buffer is not width x height x channels");

  auto out = OIIO::ImageOutput::create(path.string());
  if (!out) throw FileError(path, one_line(OIIO::geterror(), "no image writer for this extension"));
  out->threads(1);
  const std::string format = out->format_name();

  const PixelDepth depth = options.depth == PixelDepth::Auto ? default_depth(format) : options.depth;
  if (!format_supports(format, depth, image.channels))
    throw FileError(path, format + " cannot store " + std::to_string(image.channels) + "-channel " +
                              depth_name(depth) + " pixels");
  const bool integer = depth == PixelDepth::U8 || depth == PixelDepth::U16;
  const Transfer transfer =
      options.transfer != Transfer::Auto ? options.transfer : depth == PixelDepth::U8 ? Transfer::SRGB : Transfer::Linear;
  if (transfer == Transfer::Gamma) throw FileError(path, "images are saved linear or sRGB, not with a gamma curve");
  // load_image treats float files as linear, so sRGB-encoded floats would not round-trip.
  if (transfer == Transfer::SRGB && !integer)
    throw FileError(path, std::string("sRGB encoding needs an integer depth, not ") + depth_name(depth));

  OIIO::ImageSpec spec(image.width, image.height, image.channels, oiio_type(depth));
  const int alpha = alpha_channel_for(image.channels);
  if (image.channels == 2) spec.channelnames = {"Y", "A"};
  spec.alpha_channel = alpha;
  spec.attribute("oiio:UnassociatedAlpha", 1);  // our colour is not premultiplied; store it as is
  spec.attribute("oiio:ColorSpace", transfer == Transfer::SRGB ? "sRGB" : "Linear");
  // OIIO 2.4's TIFF reader reports sRGB for any EXIF block without a ColorSpace tag (e.g. when
  // ExposureTime is written); EXIF's "uncalibrated" (0xFFFF) is the honest tag for linear data.
  if (transfer == Transfer::Linear && integer) spec.attribute("Exif:ColorSpace", 0xFFFF);
  if (format == "png") spec.attribute("png:compressionLevel", std::clamp(options.png_compression, 0, 9));
  if (format == "jpeg") spec.attribute("CompressionQuality", std::clamp(options.jpeg_quality, 1, 100));
  // EXR: PIZ, lossless and made for grainy photographic data. Measured on 640x480 half RGB with
  // 1% noise (camera-like): 12% smaller than ZIP and faster both ways (write 19 vs 32 ms, read 9.5
  // vs 12 ms); ZIP only wins on noise-free synthetic renders. TIFF: lossless deflate.
  if (format == "openexr") spec.attribute("compression", "piz");
  if (format == "tiff") spec.attribute("compression", "zip");
  set_metadata(spec, image.meta, format);

  std::vector<uint8_t> codes8;
  std::vector<uint16_t> codes16;
  const void* data = image.pixels.data();
  OIIO::TypeDesc data_type = OIIO::TypeDesc::FLOAT;  // half: OIIO rounds float to half
  if (depth == PixelDepth::U8) {
    codes8 = encode_integer<uint8_t>(image, transfer, alpha);
    data = codes8.data();
    data_type = OIIO::TypeDesc::UINT8;
  } else if (depth == PixelDepth::U16) {
    codes16 = encode_integer<uint16_t>(image, transfer, alpha);
    data = codes16.data();
    data_type = OIIO::TypeDesc::UINT16;
  }

  if (!out->open(path.string(), spec)) throw FileError(path, one_line(out->geterror(), "cannot create image file"));
  auto fail = [&](const std::string& message) {
    out->close();
    remove_quietly(path);  // a partial image must not look like a finished one
    throw FileError(path, message);
  };
  // Writers silently adjust what they cannot store; refuse rather than store something else.
  if (out->spec().format != spec.format || out->spec().nchannels != spec.nchannels)
    fail(format + " cannot store " + std::to_string(image.channels) + "-channel " + depth_name(depth) + " pixels");
  if (!out->write_image(data_type, data)) fail(one_line(out->geterror(), "cannot write pixels"));
  if (!out->close()) {
    const std::string message = one_line(out->geterror(), "cannot finish image file");
    remove_quietly(path);
    throw FileError(path, message);
  }
}

}  // namespace btfkit
