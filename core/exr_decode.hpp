#pragma once
// A fast path for the EXR files btfkit reads most: single-part scanline images of half or float
// R, G, B (and A), or Y (and A), any compression. It decodes a file held in memory with OpenEXR's
// own C library (OpenEXRCore), which reads its chunks from that memory: on this project's machine
// a 256x256 float RGB file took 0.17 ms, against 3.4 ms through OpenImageIO, whose OpenEXR
// reader asks the kernel for every chunk and converts every value through a call of its own
// (docs/model-performance.md). load_image and decode_image try it first; any other layout, and any
// file OpenEXRCore cannot decode, goes to OpenImageIO as before, which then reads or refuses it.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string_view>

#include "core/image.hpp"

namespace btfkit {

// True when `bytes` begin with the EXR magic number.
bool looks_like_exr(std::string_view bytes);

// Walks the header attributes of an EXR file (magic number already seen) and throws FileError
// naming `name` when one claims more bytes than the file has left, or the header is cut short.
void check_exr_header(std::string_view bytes, const std::filesystem::path& name);

// The image in `bytes` as OpenImageIO would return it (the data window, channels in R, G, B, A or
// Y, A order, float values, linear; ExposureTime from expTime, btfkit:gain), or nothing when the
// layout is not one of the above or OpenEXRCore reports any error. Throws FileError naming `name`
// for a header check_exr_header refuses and for an image of more than `max_pixels` pixels,
// before allocating it.
std::optional<Image> decode_exr(std::string_view bytes, const std::filesystem::path& name, std::uint64_t max_pixels);

}  // namespace btfkit
