// The model file round trip, its errors, and synthesis at sampled directions.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <fstream>

#include <catch2/catch.hpp>

#include "core/checksum.hpp"
#include "core/direction.hpp"
#include "core/json_io.hpp"
#include "model/btf_data.hpp"
#include "model/model_file.hpp"
#include "model/synthesis.hpp"
#include "sim/hemisphere.hpp"
#include "sim/random.hpp"
#include "support/temp_dir.hpp"

using namespace btfkit;
using namespace btfkit::model;
using Catch::Matchers::Contains;

namespace {

// texel_rank 0: the texel mode whole (file version 1); otherwise truncated (version 2).
Model small_model(Index texel_rank = 0) {
  Model m;
  m.width = 5;
  m.height = 4;
  m.channels = 3;
  m.light_dirs = sim::ring_directions(sim::auto_rings(7, 60));
  m.view_dirs = sim::ring_directions(sim::auto_rings(5, 50));
  Tensor D({60, 7, 5});
  for (Index k = 0; k < D.size(); ++k) D.data()[k] = float(0.5 + 0.2 * sim::standard_normal(std::uint64_t(k)));
  DecompositionOptions o;
  o.illum_rank = 4;
  o.view_rank = 3;
  o.texel_rank = texel_rank;
  m.tt = decompose(D, o);
  m.metadata = {{"source", "test"}};
  return m;
}

std::uint64_t header_length(const std::string& bytes) {
  std::uint64_t n = 0;
  std::memcpy(&n, bytes.data() + 8, 8);  // little-endian, as this machine
  return n;
}

// The file with its header changed by `edit`, the arrays where they were (the header must still
// fit before data_offset). `recheck` recomputes the checksum, for edits of the array data.
std::string with_header(const std::string& bytes, const std::function<void(nlohmann::json&)>& edit) {
  nlohmann::json h = nlohmann::json::parse(bytes.substr(16, header_length(bytes)));
  const size_t data_start = h["data_offset"];
  edit(h);
  const std::string text = h.dump();
  REQUIRE(16 + text.size() <= data_start);
  std::string out = bytes.substr(0, 16) + text + std::string(data_start - 16 - text.size(), '\0') + bytes.substr(data_start);
  const std::uint64_t n = text.size();
  std::memcpy(out.data() + 8, &n, 8);
  return out;
}

}  // namespace

TEST_CASE("model file round trip, with the texel mode whole or truncated", "[model][file]") {
  test::TempDir dir("model");
  const Index texel_rank = GENERATE(0, 6);
  const Model m = small_model(texel_rank);
  save_model(dir / "m.btfm", m);
  const std::string bytes = test::slurp(dir / "m.btfm");
  std::uint64_t header_bytes = 0;
  std::memcpy(&header_bytes, bytes.data() + 8, 8);  // little-endian, as this machine
  CHECK(nlohmann::json::parse(bytes.substr(16, header_bytes))["version"] == (texel_rank ? 2 : 1));
  const Model r = load_model(dir / "m.btfm");
  CHECK(r.tt.texels_truncated() == (texel_rank > 0));
  CHECK(r.tt.U_texel == m.tt.U_texel);
  CHECK(r.tt.texel_singular_values == m.tt.texel_singular_values);
  CHECK(r.width == 5);
  CHECK(r.channels == 3);
  CHECK(r.tt.basis.shape() == m.tt.basis.shape());
  CHECK(r.tt.basis.values() == m.tt.basis.values());
  CHECK(r.tt.U_illum == m.tt.U_illum);
  CHECK(r.tt.U_view == m.tt.U_view);
  CHECK(r.tt.illum_singular_values == m.tt.illum_singular_values);
  CHECK(r.light_dirs == m.light_dirs);
  CHECK(r.metadata["source"] == "test");
  CHECK(r.tt.relative_error == m.tt.relative_error);
}

TEST_CASE("model file errors: not a model, truncated, corrupt", "[model][file]") {
  test::TempDir dir("model-bad");
  save_model(dir / "m.btfm", small_model());
  std::string bytes = test::slurp(dir / "m.btfm");
  std::ofstream(dir / "text.btfm") << "hello";
  CHECK_THROWS_WITH(load_model(dir / "text.btfm"), Contains("text.btfm") && Contains("not a btfkit model"));
  std::ofstream(dir / "short.btfm", std::ios::binary) << bytes.substr(0, bytes.size() - 10);
  CHECK_THROWS_WITH(load_model(dir / "short.btfm"), Contains("short.btfm") && Contains("checksum mismatch"));
  std::string flipped = bytes;
  flipped[flipped.size() - 3] ^= 0x20;
  std::ofstream(dir / "flip.btfm", std::ios::binary) << flipped;
  CHECK_THROWS_WITH(load_model(dir / "flip.btfm"), Contains("checksum mismatch"));
  std::ofstream(dir / "head.btfm", std::ios::binary) << bytes.substr(0, 40);
  CHECK_THROWS_WITH(load_model(dir / "head.btfm"), Contains("truncated"));
  CHECK_THROWS_WITH(load_model(dir / "none.btfm"), Contains("none.btfm"));
}

TEST_CASE("model file: hostile headers are refused before any array is read", "[model][file][hostile]") {
  test::TempDir dir("model-hostile");
  save_model(dir / "m.btfm", small_model(6));
  const std::string good = test::slurp(dir / "m.btfm");
  auto refused = [&](const std::string& bytes, const std::string& message) {
    std::ofstream(dir / "bad.btfm", std::ios::binary | std::ios::trunc) << bytes;
    CHECK_THROWS_WITH(load_model(dir / "bad.btfm"), Contains("bad.btfm") && Contains(message));
  };
  auto blob = [](nlohmann::json& h, const char* name) -> nlohmann::json& {
    for (auto& b : h["blobs"])
      if (b["name"] == name) return b;
    throw std::logic_error("no blob");
  };
  SECTION("a header length near 2^64 does not wrap") {
    std::string b = good;
    const std::uint64_t n = ~std::uint64_t(0) - 7;
    std::memcpy(b.data() + 8, &n, 8);
    refused(b, "header runs past the end");
  }
  SECTION("offsets that wrap, point before the arrays or into the header") {
    refused(with_header(good, [&](nlohmann::json& h) { blob(h, "core")["offset"] = ~std::uint64_t(0) - 7; }), "field 'offset' must be a whole number");
    refused(with_header(good, [&](nlohmann::json& h) { blob(h, "core")["offset"] = -8; }), "field 'offset' must be a whole number");
    refused(with_header(good, [&](nlohmann::json& h) { blob(h, "core")["offset"] = 16; }), "lies outside the file's array data");
    refused(with_header(good, [&](nlohmann::json& h) { blob(h, "U_view")["offset"] = good.size() - 4; }), "lies outside the file's array data");
    refused(with_header(good, [&](nlohmann::json& h) { h["data_offset"] = 16; }), "lies inside the header");
  }
  SECTION("sizes: negative, zero, and products that would wrap") {
    refused(with_header(good, [&](nlohmann::json& h) { h["texture"]["width"] = -5; }), "field 'width' must be a whole number");
    refused(with_header(good, [&](nlohmann::json& h) { blob(h, "core")["shape"] = {-1, -3, 6}; }), "a dimension must be a whole number");
    refused(with_header(good, [&](nlohmann::json& h) { blob(h, "core")["shape"] = {1000, 1000, 1000}; }), "larger than the file");
    refused(with_header(good, [&](nlohmann::json& h) { blob(h, "core")["shape"] = {3, 0, 6}; }), "a dimension is 0");
    refused(with_header(good, [&](nlohmann::json& h) { blob(h, "core")["bytes"] = 8; }), "bytes do not hold its shape");
  }
  SECTION("dtype is checked and the array list must be a list") {
    for (const char* dtype : {"<f8", ">f4"})
      refused(with_header(good, [&](nlohmann::json& h) { blob(h, "U_illum")["dtype"] = dtype; }), "array 'U_illum': dtype must be");
    refused(with_header(good, [&](nlohmann::json& h) { blob(h, "U_illum").erase("dtype"); }), "dtype must be");
    refused(with_header(good, [&](nlohmann::json& h) {
              nlohmann::json o = nlohmann::json::object();
              for (auto& b : h["blobs"]) o[b["name"].get<std::string>()] = b;
              h["blobs"] = o;
            }),
            "'blobs' must be an array");
  }
  SECTION("NaN or Inf in an array, with a checksum that matches") {
    for (float bad : {std::nanf(""), INFINITY}) {
      std::string b = good;
      const nlohmann::json h = nlohmann::json::parse(b.substr(16, header_length(b)));
      size_t offset = 0;
      for (const auto& x : h["blobs"])
        if (x["name"] == "U_texel") offset = x["offset"].get<size_t>() + 4 * 7;
      std::memcpy(b.data() + offset, &bad, 4);
      const size_t data_start = h["data_offset"];
      const std::string sum = sha256_hex(std::string_view(b).substr(data_start));
      refused(with_header(b, [&](nlohmann::json& j) { j["sha256"] = sum; }), "array 'U_texel' holds a value that is not finite (element 7)");
    }
  }
  SECTION("metadata nested a million deep") {
    const std::string deep = "{\"format\":\"btfkit-model\",\"metadata\":" + std::string(1000000, '[') + std::string(1000000, ']') + "}";
    std::string b = good.substr(0, 16) + deep;
    const std::uint64_t n = deep.size();
    std::memcpy(b.data() + 8, &n, 8);
    refused(b, "nested deeper than 256 levels");
  }
  // The unedited file still loads: the helper itself breaks nothing.
  std::ofstream(dir / "same.btfm", std::ios::binary) << with_header(good, [](nlohmann::json&) {});
  CHECK(load_model(dir / "same.btfm").tt.U_texel == load_model(dir / "m.btfm").tt.U_texel);
}

TEST_CASE("synthesis at a sampled pair of directions is the model's reconstruction of that image", "[model][synthesis]") {
  const Model m = small_model(GENERATE(0, 6));
  const Synthesizer s(m);
  const Tensor R = reconstruct(m.tt);
  for (int l = 0; l < 7; l += 3)
    for (int v = 0; v < 5; v += 2) {
      bool clamped = true;
      const Image img = s.render(m.view_dirs[size_t(v)], m.light_dirs[size_t(l)], &clamped);
      CHECK_FALSE(clamped);
      double worst = 0;
      for (Index t = 0; t < 60; ++t) worst = std::max(worst, std::abs(double(img.pixels[size_t(t)]) - R.at({t, l, v})));
      CHECK(worst < 1e-5);
    }
}

TEST_CASE("BTF assembly: images on the grid, holes filled with the texel's mean", "[model][data]") {
  test::TempDir dir("btf");
  std::vector<BtfImage> images;
  for (int v = 0; v < 2; ++v)
    for (int l = 0; l < 3; ++l) {
      if (v == 1 && l == 2) continue;  // a missing image
      Image tex(4, 3, 3);
      for (size_t k = 0; k < tex.pixels.size(); ++k) tex.pixels[k] = float(l + 10 * v) + float(k) / 100;
      Image mask(4, 3, 1, 1.0f);
      if (v == 0 && l == 1) mask.at(2, 1) = 0;  // one invalid texel
      const std::string name = std::to_string(v) + "_" + std::to_string(l);
      save_image(tex, dir / (name + ".exr"), {.depth = PixelDepth::Float});
      save_image(mask, dir / (name + ".png"), {.depth = PixelDepth::U8, .transfer = Transfer::Linear});
      images.push_back({l, v, Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitZ(), dir / (name + ".exr"), dir / (name + ".png"), Transfer::Auto, {}});
    }
  const BtfData b = assemble_btf(images, 3, 2, 2);
  CHECK(b.D.shape() == std::vector<Index>{36, 3, 2});
  CHECK(b.missing_images == 1);
  CHECK(b.filled_values == 36 + 3);
  CHECK(b.D.at({5, 2, 0}) == Approx(2 + 0.05));
  // Texel (2, 1) channel 0 is t = (1 * 4 + 2) * 3 = 18; its valid values: l + 10 v + 0.18 for
  // (0,0), (2,0), (0,1), (1,1).
  const double mean18 = ((0 + 2 + 10 + 11) / 4.0) + 0.18;
  CHECK(b.D.at({18, 1, 0}) == Approx(mean18));
  // The filled values of cells with an image are listed (cell 1: light 1, view 0; its 3 channels).
  CHECK(b.masked == std::vector<std::pair<size_t, Index>>{{1, 18}, {1, 19}, {1, 20}});
  // The missing image is the texel means.
  double mean0 = (0 + 1 + 2 + 10 + 11) / 5.0;
  CHECK(b.D.at({0, 2, 1}) == Approx(mean0));
}

TEST_CASE("BTF assembly in parallel: every cell copied once, a second image of a cell refused", "[model][data][threads]") {
  // Run under ThreadSanitizer (scripts/sanitize.sh thread): four workers copy images into their
  // cells while the duplicate check and the texel sums run under the lock.
  test::TempDir dir("btf-parallel");
  constexpr int lights = 6, views = 4;
  std::vector<BtfImage> images;
  for (int v = 0; v < views; ++v)
    for (int l = 0; l < lights; ++l) {
      Image tex(8, 6, 3);
      for (size_t k = 0; k < tex.pixels.size(); ++k) tex.pixels[k] = float(l + 10 * v) + float(k) / 1000;
      Image mask(8, 6, 1, 1.0f);
      mask.at(size_t(l), size_t(v)) = 0;
      const std::string name = std::to_string(v) + "_" + std::to_string(l);
      save_image(tex, dir / (name + ".exr"), {.depth = PixelDepth::Float});
      save_image(mask, dir / (name + ".png"), {.depth = PixelDepth::U8, .transfer = Transfer::Linear});
      images.push_back({l, v, Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitZ(), dir / (name + ".exr"), dir / (name + ".png"), Transfer::Auto, {}});
    }
  const BtfData b = assemble_btf(images, lights, views, 4);
  REQUIRE(b.missing_images == 0);
  CHECK(b.filled_values == lights * views * 3);
  CHECK(b.masked.size() == size_t(lights * views * 3));
  CHECK(std::is_sorted(b.masked.begin(), b.masked.end()));
  for (int v = 0; v < views; ++v)
    for (int l = 0; l < lights; ++l)
      for (Index t : {Index(0), Index(143)})  // unmasked texels (the masked ones are (l, v))
        if (t / 3 != Index(l + 8 * v)) CHECK(b.D.at({t, l, v}) == Approx(float(l + 10 * v) + float(t) / 1000));
  // One image twice: refused, whichever worker sees it second.
  std::vector<BtfImage> twice = images;
  twice.push_back(images[7]);
  CHECK_THROWS_WITH(assemble_btf(twice, lights, views, 4), Catch::Matchers::Contains("a second image for the same light and view"));
}

TEST_CASE("BTF assembly: one light is one direction, images that disagree are refused", "[model][data]") {
  // What a turntable session gave before its LEDs were told apart by angle: LED 0 seen at two
  // angles, its direction turned by 90 degrees in the sample frame, under one light index.
  test::TempDir dir("btf-dirs");
  save_image(Image(4, 3, 3, 0.5f), dir / "t.exr", {.depth = PixelDepth::Float});
  const Eigen::Vector3d a(0.5, 0, 0.866), b(0, 0.5, 0.866);
  std::vector<BtfImage> images = {{0, 0, a, Eigen::Vector3d::UnitZ(), dir / "t.exr", {}, Transfer::Auto, {}},
                                  {0, 1, b, Eigen::Vector3d(0.1, 0, 1).normalized(), dir / "t.exr", {}, Transfer::Auto, {}}};
  CHECK_THROWS_WITH(assemble_btf(images, 1, 2), Catch::Matchers::Contains("light direction differs by 41.4") &&
                                                      Catch::Matchers::Contains("a light per LED and angle"));
  images[1].light_dir = a;
  CHECK_NOTHROW(assemble_btf(images, 1, 2));
}

TEST_CASE("BTF assembly: a tensor larger than this machine's memory is refused before it is allocated", "[model][data][hostile]") {
  test::TempDir dir("btf-huge");
  save_image(Image(4, 3, 3, 0.5f), dir / "t.exr", {.depth = PixelDepth::Float});
  const Eigen::Vector3d z = Eigen::Vector3d::UnitZ();
  // 36 values x 65535 lights x 65535 views x 4 bytes: 576 GiB, from one image record.
  const std::vector<BtfImage> images = {{65534, 65534, z, z, dir / "t.exr", {}, Transfer::Auto, {}}};
  CHECK_THROWS_WITH(assemble_btf(images, 65535, 65535),
                    Contains("the data tensor (36 texel values x 65535 lights x 65535 views) would need 576.0 GiB") &&
                        Contains("more than this machine's") && Contains("model fewer images"));
}

TEST_CASE("BTF assembly: a mask must match its texture exactly, and a texture the others", "[model][data][hostile]") {
  test::TempDir dir("btf-masks");
  save_image(Image(6, 4, 3, 0.5f), dir / "t.exr", {.depth = PixelDepth::Float});
  save_image(Image(6, 4, 4, 0.5f), dir / "rgba.exr", {.depth = PixelDepth::Float});
  save_image(Image(6, 4, 1, 1.0f), dir / "mask.png", {.depth = PixelDepth::U8, .transfer = Transfer::Linear});
  save_image(Image(5, 4, 1, 1.0f), dir / "narrow.png", {.depth = PixelDepth::U8, .transfer = Transfer::Linear});
  save_image(Image(6, 5, 1, 1.0f), dir / "tall.png", {.depth = PixelDepth::U8, .transfer = Transfer::Linear});
  save_image(Image(6, 4, 3, 1.0f), dir / "rgb.png", {.depth = PixelDepth::U8, .transfer = Transfer::Linear});
  const Eigen::Vector3d z = Eigen::Vector3d::UnitZ();
  auto with_mask = [&](const char* mask) {
    return std::vector<BtfImage>{{0, 0, z, z, dir / "t.exr", dir / "mask.png", Transfer::Auto, {}},
                                 {0, 1, z, Eigen::Vector3d(0.1, 0, 1).normalized(), dir / "t.exr", dir / mask, Transfer::Auto, {}}};
  };
  CHECK(assemble_btf(with_mask("mask.png"), 1, 2).filled_values == 0);
  // A smaller mask was read out of bounds; larger or 3-channel ones were misread.
  for (const char* bad : {"narrow.png", "tall.png", "rgb.png"})
    CHECK_THROWS_WITH(assemble_btf(with_mask(bad), 1, 2),
                      Contains(bad) && Contains("the mask of a 6x4 texture must be 6x4, 1 channel"));
  // Channels differ, sizes agree: the message says both, and names the first texture.
  std::vector<BtfImage> images = with_mask("mask.png");
  images[1].texture = dir / "rgba.exr";
  CHECK_THROWS_WITH(assemble_btf(images, 1, 2), Contains("rgba.exr: is 6x4, 4 channels but") &&
                                                    Contains("t.exr is 6x4, 3 channels"));
}
