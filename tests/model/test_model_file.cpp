// The model file round trip, its errors, and synthesis at sampled directions.
#include <cstring>
#include <fstream>

#include <catch2/catch.hpp>

#include "core/direction.hpp"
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
  // The missing image is the texel means.
  double mean0 = (0 + 1 + 2 + 10 + 11) / 5.0;
  CHECK(b.D.at({0, 2, 1}) == Approx(mean0));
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
