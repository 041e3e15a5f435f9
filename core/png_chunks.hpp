#pragma once
// PNG's colour chunks, read from the chunk headers without decoding the image (OpenImageIO 2.4
// reports every PNG as sRGB, so load_image asks the file itself), and removed (a camera that
// writes none, for the simulator and the tests).
#include <istream>
#include <optional>
#include <string>
#include <string_view>

namespace btfkit {

struct PngColourChunks {
  bool srgb = false;            // an sRGB chunk
  bool icc = false;             // an iCCP chunk (an embedded ICC profile)
  std::optional<double> gamma;  // gAMA: the file gamma, value = light^gamma (0.45455 for 2.2); > 0
};

// nullopt: no PNG signature. Reads chunk headers up to the first IDAT, skipping their data; stops
// early, keeping what it saw, at a length beyond PNG's 2^31 - 1 or where the input ends.
std::optional<PngColourChunks> read_png_colour_chunks(std::istream& in);
std::optional<PngColourChunks> read_png_colour_chunks(std::string_view bytes);

// Throws btfkit::Error ("truncated: ...", "damaged: ...") unless `png` is a PNG signature followed
// by whole chunks up to IEND, each passing its CRC check: image loading checks a PNG before
// OpenImageIO decodes it (libpng prints its own errors to stderr, outside btfkit's one line).
void check_png_chunks(std::string_view png);

// The same PNG without its sRGB, iCCP, gAMA and cHRM chunks. Throws btfkit::Error if `png` is not
// a PNG signature followed by whole chunks up to IEND.
std::string strip_png_colour_chunks(std::string_view png);

}  // namespace btfkit
