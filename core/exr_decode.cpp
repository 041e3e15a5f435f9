#include "core/exr_decode.hpp"

#include <openexr.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>
#include <string>

#include "core/error.hpp"

namespace btfkit {
namespace {

// The bytes OpenEXRCore reads from (it asks for ranges, pread-like, from any thread).
struct Source {
  std::string_view bytes;
};

int64_t read_range(exr_const_context_t, void* user, void* buffer, uint64_t size, uint64_t offset,
                   exr_stream_error_func_ptr_t) {
  const auto* src = static_cast<const Source*>(user);
  if (offset >= src->bytes.size()) return 0;
  const uint64_t n = std::min<uint64_t>(size, src->bytes.size() - offset);
  std::memcpy(buffer, src->bytes.data() + offset, n);
  return int64_t(n);
}

int64_t source_size(exr_const_context_t, void* user) {
  return int64_t(static_cast<const Source*>(user)->bytes.size());
}

// OpenEXRCore prints its errors to stderr unless given a handler: the fall-back reports them.
void no_print(exr_const_context_t, exr_result_t, const char*) {}

// Closes the context and frees the decoder on every path out.
struct Reading {
  exr_context_t ctx = nullptr;
  exr_decode_pipeline_t decoder{};  // EXR_DECODE_PIPELINE_INITIALIZER is {0}, which clang warns of
  bool decoding = false;
  ~Reading() {
    if (decoding) exr_decoding_destroy(ctx, &decoder);
    if (ctx) exr_finish(&ctx);
  }
};

// Where each stored channel goes in OpenImageIO's order (R, G, B, A or Y, A), or -1 when the
// names are not one of those sets.
std::array<int, 4> output_order(const exr_attr_chlist_t& list) {
  std::array<int, 4> where{-1, -1, -1, -1};
  std::string names;  // the stored names (alphabetical, as EXR keeps them), one letter each
  for (int c = 0; c < list.num_channels; ++c) {
    const exr_attr_string_t& n = list.entries[c].name;
    if (n.length != 1) return {-1, -1, -1, -1};
    names += n.str[0];
  }
  const std::string order = names == "BGR" || names == "ABGR" ? "RGBA" : names == "Y" || names == "AY" ? "YA" : "";
  if (order.empty()) return where;
  for (size_t c = 0; c < names.size(); ++c) where[c] = int(order.find(names[c]));
  return where;
}

std::optional<double> float_attribute(exr_const_context_t ctx, const char* name) {
  const exr_attribute_t* a = nullptr;
  if (exr_get_attribute_by_name(ctx, 0, name, &a) != EXR_ERR_SUCCESS || !a) return std::nullopt;
  if (a->type == EXR_ATTR_FLOAT) return double(a->f);
  if (a->type == EXR_ATTR_DOUBLE) return a->d;
  return std::nullopt;
}

}  // namespace

bool looks_like_exr(std::string_view bytes) {
  return bytes.size() >= 4 && bytes.substr(0, 4) == std::string_view("\x76\x2f\x31\x01", 4);
}

void check_exr_header(std::string_view bytes, const std::filesystem::path& name) {
  // After the magic number and the version field, each part's header is a list of attributes
  // (name\0 type\0 int32 size, then size bytes) ended by an empty name; a multi-part file's list
  // of headers ends with an empty header.
  auto bad = [&](const std::string& why) { return FileError(name, "is not a valid EXR file: " + why); };
  if (bytes.size() < 8) throw bad("it ends inside its version field");
  std::uint32_t version = 0;
  std::memcpy(&version, bytes.data() + 4, 4);
  const bool multipart = (version & 0x1000u) != 0;
  size_t at = 8;
  auto text = [&](const char* what) {
    const size_t end = bytes.find('\0', at);
    if (end == std::string_view::npos) throw bad(std::string("its header ends inside an attribute's ") + what);
    std::string s(bytes.substr(at, end - at));
    at = end + 1;
    return s;
  };
  for (int header = 0;; ++header) {
    for (int attributes = 0;; ++attributes) {
      const std::string attribute = text("name");
      if (attribute.empty()) break;
      text("type");
      if (bytes.size() - at < 4) throw bad("its header ends inside the size of attribute '" + attribute + "'");
      std::int32_t size = 0;
      std::memcpy(&size, bytes.data() + at, 4);
      at += 4;
      if (size < 0 || std::uint64_t(size) > bytes.size() - at)
        throw bad("its header attribute '" + attribute + "' claims " + std::to_string(size) + " bytes, more than the " +
                  std::to_string(bytes.size() - at) + " left in the file");
      at += size_t(size);
    }
    if (!multipart) return;
    if (at >= bytes.size()) throw bad("it ends inside its list of headers");
    if (bytes[at] == '\0') return;  // the empty header that ends the list
  }
}

std::optional<Image> decode_exr(std::string_view bytes, const std::filesystem::path& name, std::uint64_t max_pixels) {
  if (!looks_like_exr(bytes)) return std::nullopt;
  // Before OpenEXRCore or OpenImageIO see it: both allocate what an attribute claims before they
  // find the file too short (the fuzzer's 1.9 KB EXR with a 1.8 GB string attribute took 2.2 GB).
  check_exr_header(bytes, name);
  Source src{bytes};
  exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
  init.user_data = &src;
  init.read_fn = read_range;
  init.size_fn = source_size;
  init.error_handler_fn = no_print;
  Reading r;
  int parts = 0;
  exr_storage_t storage{};
  if (exr_start_read(&r.ctx, name.c_str(), &init) != EXR_ERR_SUCCESS || exr_get_count(r.ctx, &parts) != EXR_ERR_SUCCESS ||
      parts != 1 || exr_get_storage(r.ctx, 0, &storage) != EXR_ERR_SUCCESS || storage != EXR_STORAGE_SCANLINE)
    return std::nullopt;
  const exr_attr_chlist_t* list = nullptr;
  exr_attr_box2i_t dw{};
  int32_t lines_per_chunk = 0;
  if (exr_get_channels(r.ctx, 0, &list) != EXR_ERR_SUCCESS || !list || exr_get_data_window(r.ctx, 0, &dw) != EXR_ERR_SUCCESS ||
      exr_get_scanlines_per_chunk(r.ctx, 0, &lines_per_chunk) != EXR_ERR_SUCCESS || lines_per_chunk <= 0)
    return std::nullopt;
  const std::array<int, 4> where = output_order(*list);
  if (where[0] < 0) return std::nullopt;
  // Lossless compressions but PIZ: OpenEXRCore 3.1.5 decodes B44 files with float channels
  // differently from OpenEXR's C++ library (found by the test beside this file), and DWA is left
  // out with B44; its PIZ is slower than the C++ library's (4.7 against 3.7 ms for a 256x256 half
  // RGB file, bench/bench_image), so PIZ files go to OpenImageIO too.
  exr_compression_t compression{};
  if (exr_get_compression(r.ctx, 0, &compression) != EXR_ERR_SUCCESS || compression > EXR_COMPRESSION_PXR24 ||
      compression == EXR_COMPRESSION_PIZ)
    return std::nullopt;
  bool half = false;
  for (int c = 0; c < list->num_channels; ++c) {
    const exr_attr_chlist_entry_t& e = list->entries[c];
    if ((e.pixel_type != EXR_PIXEL_HALF && e.pixel_type != EXR_PIXEL_FLOAT) || e.x_sampling != 1 || e.y_sampling != 1)
      return std::nullopt;
    half = half || e.pixel_type == EXR_PIXEL_HALF;
  }
  // OpenEXRCore 3.1.5's own routine for four interleaved half channels writes them in the file's
  // order (A, B, G, R), whatever the pointers say (found by the same test): RGBA half goes to
  // OpenImageIO.
  if (half && list->num_channels == 4) return std::nullopt;
  const int64_t w = int64_t(dw.max.x) - dw.min.x + 1, h = int64_t(dw.max.y) - dw.min.y + 1;
  if (w <= 0 || h <= 0 || w > (int64_t(1) << 30) || h > (int64_t(1) << 30)) return std::nullopt;
  if (uint64_t(w) * uint64_t(h) > max_pixels)
    throw FileError(name, "is " + std::to_string(w) + "x" + std::to_string(h) + " pixels, more than the " +
                              std::to_string(max_pixels) + " an image may have (BTFKIT_MAX_IMAGE_PIXELS raises the limit)");

  const int channels = list->num_channels;
  const int32_t pixel_stride = int32_t(sizeof(float)) * channels;
  if (int64_t(pixel_stride) * w > INT32_MAX) return std::nullopt;  // a line the decoder's stride cannot span
  Image image(int(w), int(h), channels);
  for (int64_t y = dw.min.y; y <= dw.max.y; y += lines_per_chunk) {
    exr_chunk_info_t chunk{};
    if (exr_read_scanline_chunk_info(r.ctx, 0, int(y), &chunk) != EXR_ERR_SUCCESS) return std::nullopt;
    if (chunk.start_y < dw.min.y || chunk.height <= 0 || int64_t(chunk.start_y) + chunk.height - 1 > dw.max.y)
      return std::nullopt;
    const exr_result_t set = r.decoding ? exr_decoding_update(r.ctx, 0, &chunk, &r.decoder)
                                        : exr_decoding_initialize(r.ctx, 0, &chunk, &r.decoder);
    if (set != EXR_ERR_SUCCESS) return std::nullopt;
    const bool first = !r.decoding;
    r.decoding = true;
    if (r.decoder.channel_count != channels) return std::nullopt;
    for (int c = 0; c < channels; ++c) {
      exr_coding_channel_info_t& ch = r.decoder.channels[c];
      if (ch.width != w || ch.height != chunk.height) return std::nullopt;
      const int out = where[size_t(c)];
      ch.decode_to_ptr = reinterpret_cast<uint8_t*>(image.pixels.data() + (size_t(chunk.start_y - dw.min.y) * size_t(w)) * channels + out);
      ch.user_pixel_stride = pixel_stride;
      ch.user_line_stride = int32_t(pixel_stride * w);
      ch.user_bytes_per_element = int16_t(sizeof(float));
      ch.user_data_type = EXR_PIXEL_FLOAT;
    }
    if (first && exr_decoding_choose_default_routines(r.ctx, 0, &r.decoder) != EXR_ERR_SUCCESS) return std::nullopt;
    if (exr_decoding_run(r.ctx, 0, &r.decoder) != EXR_ERR_SUCCESS) return std::nullopt;
  }
  image.meta.exposure_s = float_attribute(r.ctx, "expTime");
  image.meta.gain = float_attribute(r.ctx, "btfkit:gain");
  image.meta.decoded_with = Transfer::Linear;
  image.meta.decoded_because = TransferSource::Declared;
  return image;
}

}  // namespace btfkit
