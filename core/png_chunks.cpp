#include "core/png_chunks.hpp"

#include <array>
#include <cstdint>
#include <streambuf>
#include <string>

#include <zlib.h>

#include "core/error.hpp"

namespace btfkit {

namespace {

constexpr std::string_view kSignature("\x89PNG\r\n\x1a\n", 8);
constexpr std::uint32_t kMaxLength = 0x7FFFFFFFu;  // PNG: chunk lengths are below 2^31

std::uint32_t big_endian(const unsigned char* p) {
  return std::uint32_t(p[0]) << 24 | std::uint32_t(p[1]) << 16 | std::uint32_t(p[2]) << 8 | std::uint32_t(p[3]);
}

bool is_colour_chunk(std::string_view type) {
  return type == "sRGB" || type == "iCCP" || type == "gAMA" || type == "cHRM";
}

// A read-only stream over bytes held elsewhere (no copy).
struct ViewBuffer : std::streambuf {
  explicit ViewBuffer(std::string_view bytes) {
    char* p = const_cast<char*>(bytes.data());  // only ever read
    setg(p, p, p + bytes.size());
  }
};

// Calls chunk(type, whole chunk) for each chunk up to and including IEND. Throws Error if the
// input is not a PNG signature followed by whole chunks up to IEND.
template <class F>
void for_each_chunk(std::string_view png, F&& chunk) {
  if (!png.starts_with(kSignature)) throw Error("not a PNG: no PNG signature");
  size_t at = kSignature.size();
  while (true) {
    if (png.size() - at < 12)
      throw Error("truncated: the file ends at byte " + std::to_string(png.size()) + ", before the PNG's IEND chunk");
    const std::uint32_t length = big_endian(reinterpret_cast<const unsigned char*>(png.data() + at));
    const std::string_view type = png.substr(at + 4, 4);
    if (length > kMaxLength) throw Error("damaged: the chunk at byte " + std::to_string(at) + " claims a length beyond PNG's");
    if (png.size() - at - 12 < length)
      throw Error("truncated: the file ends inside its " + std::string(type) + " chunk at byte " + std::to_string(at) +
                  " (" + std::to_string(size_t(length) + 12 - (png.size() - at)) + " bytes of it are missing)");
    chunk(type, png.substr(at, size_t(length) + 12), at);
    at += size_t(length) + 12;
    if (type == "IEND") return;
  }
}

}  // namespace

void check_png_chunks(std::string_view png) {
  for_each_chunk(png, [](std::string_view type, std::string_view chunk, size_t at) {
    const auto* p = reinterpret_cast<const unsigned char*>(chunk.data());
    const uLong crc = crc32_z(crc32_z(0, nullptr, 0), p + 4, chunk.size() - 8);
    if (crc != big_endian(p + chunk.size() - 4))
      throw Error("damaged: its " + std::string(type) + " chunk at byte " + std::to_string(at) + " fails its CRC check");
  });
}

std::optional<PngColourChunks> read_png_colour_chunks(std::istream& in) {
  std::array<char, 8> signature{};
  if (!in.read(signature.data(), 8) || std::string_view(signature.data(), 8) != kSignature) return std::nullopt;
  PngColourChunks found;
  std::array<unsigned char, 8> header{};
  while (in.read(reinterpret_cast<char*>(header.data()), 8)) {
    const std::uint32_t length = big_endian(header.data());
    const std::string_view type(reinterpret_cast<const char*>(header.data() + 4), 4);
    if (length > kMaxLength || type == "IDAT" || type == "IEND") break;
    if (type == "gAMA" && length == 4) {
      std::array<unsigned char, 4> v{};
      if (!in.read(reinterpret_cast<char*>(v.data()), 4)) break;
      if (const std::uint32_t g = big_endian(v.data()); g > 0) found.gamma = g / 100000.0;
      in.ignore(4);  // CRC
    } else {
      found.srgb |= type == "sRGB";
      found.icc |= type == "iCCP";
      in.ignore(std::streamsize(length) + 4);
    }
  }
  return found;
}

std::optional<PngColourChunks> read_png_colour_chunks(std::string_view bytes) {
  ViewBuffer buffer(bytes);
  std::istream in(&buffer);
  return read_png_colour_chunks(in);
}

std::string strip_png_colour_chunks(std::string_view png) {
  std::string out(kSignature);
  for_each_chunk(png, [&](std::string_view type, std::string_view chunk, size_t) {
    if (!is_colour_chunk(type)) out += chunk;
  });
  return out;
}

}  // namespace btfkit
