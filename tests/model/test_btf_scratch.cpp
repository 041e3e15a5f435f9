// The out-of-core scratch file of a grid of images (model/btf_scratch) reads back, block by
// block, exactly the tensor assemble_btf makes in memory, holes and missing images filled alike.
#include <catch2/catch.hpp>

#include <cmath>

#include "core/image.hpp"
#include "model/btf_scratch.hpp"
#include "model/tensortextures.hpp"
#include "support/temp_dir.hpp"

using namespace btfkit;
using namespace btfkit::model;

namespace {

// 3 lights x 2 views of 4x3 RGB textures, one image missing and one texel masked out.
std::vector<BtfImage> grid_images(const test::TempDir& dir) {
  std::vector<BtfImage> images;
  for (int v = 0; v < 2; ++v)
    for (int l = 0; l < 3; ++l) {
      if (v == 1 && l == 2) continue;  // a missing image
      Image tex(4, 3, 3);
      for (size_t k = 0; k < tex.pixels.size(); ++k) tex.pixels[k] = float(l + 10 * v) + float(k * k % 17) / 10;
      Image mask(4, 3, 1, 1.0f);
      if (v == 0 && l == 1) mask.at(2, 1) = 0;
      const std::string name = std::to_string(v) + "_" + std::to_string(l);
      save_image(tex, dir / (name + ".exr"), {.depth = PixelDepth::Float});
      save_image(mask, dir / (name + ".png"), {.depth = PixelDepth::U8, .transfer = Transfer::Linear});
      images.push_back({l, v, Eigen::Vector3d::UnitZ(), Eigen::Vector3d(0, 0.6 * v, 1).normalized(),
                        dir / (name + ".exr"), dir / (name + ".png"), Transfer::Auto, {}});
    }
  return images;
}

}  // namespace

TEST_CASE("out of core: the scratch file of a grid of images reads back the in-memory tensor", "[model][data][streamed]") {
  test::TempDir dir("scratch"), work("scratch-work");
  const auto images = grid_images(dir);
  const BtfData mem = assemble_btf(images, 3, 2, 2);
  for (Index block_rows : {Index(36), Index(5), Index(1), Index(100)}) {
    INFO("blocks of " << block_rows << " rows");
    long progress_calls = 0;
    BtfScratch scratch(images, 3, 2, work.path, block_rows, 2, [&](long) { ++progress_calls; });
    CHECK(progress_calls == 5);
    // The file was unlinked as soon as it was made: nothing is left in the folder.
    CHECK(work.entries().empty());
    CHECK(scratch.texels() == 36);
    CHECK(scratch.data().D.size() == 0);
    CHECK(scratch.data().missing_images == mem.missing_images);
    CHECK(scratch.data().filled_values == mem.filled_values);
    CHECK(scratch.data().present == mem.present);
    CHECK(scratch.data().view_dirs == mem.view_dirs);
    const Index rows = scratch.block_rows();
    for (Index first = 0; first < 36; first += rows) {
      Tensor block({std::min(rows, 36 - first), 3, 2});
      scratch.read(first, block);
      for (Index c = 0; c < 6; ++c)
        for (Index i = 0; i < block.dim(0); ++i) REQUIRE(block.data()[c * block.dim(0) + i] == mem.D.data()[c * 36 + first + i]);
    }
    Tensor wrong({2, 3, 2});
    if (rows > 2) CHECK_THROWS_WITH(scratch.read(1, wrong), Catch::Contains("are not a block of the file"));
  }
  SECTION("the model built from it is the in-memory model") {
    BtfScratch scratch(images, 3, 2, work.path, 7, 1);
    DecompositionOptions o;
    o.illum_rank = 2;
    o.view_rank = 1;
    StreamingOptions s;
    s.block_rows = 7;
    const TensorTextures a = decompose_streamed(scratch, o, s), b = decompose(mem.D, o);
    CHECK(relative_error(reconstruct(a), reconstruct(b)) < 1e-5);
    CHECK(a.relative_error == Approx(b.relative_error).epsilon(1e-5));
  }
  SECTION("a scratch folder that cannot take the file, and a texture that is not finite, are errors") {
    CHECK_THROWS_WITH(BtfScratch(images, 3, 2, work.path / "missing", 8, 1),
                      Catch::Contains("cannot create the build's scratch file"));
    Image bad(4, 3, 3, 0.5f);
    bad.at(3, 2, 1) = NAN;
    save_image(bad, dir / "0_0.exr", {.depth = PixelDepth::Float});
    CHECK_THROWS_WITH(BtfScratch(images, 3, 2, work.path, 8, 1),
                      Catch::Contains("0_0.exr: texel (3, 2) is not finite: a texture must hold finite values"));
    CHECK_THROWS_WITH(assemble_btf(images, 3, 2, 1), Catch::Contains("0_0.exr: texel (3, 2) is not finite"));
    CHECK(work.entries().empty());
  }
}
