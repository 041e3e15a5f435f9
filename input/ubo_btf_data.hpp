#pragma once
// The data tensor of a Bonn UBO2014 .btf file (input/ubo_btf.hpp), decoded from its factors in
// blocks of texels: per channel a GEMM of the block's SxV rows with U, then the colour model
// undone. A block needs only its own SxV rows, so a build can stream the file's texels.
#include "input/ubo_btf.hpp"
#include "model/btf_data.hpp"
#include "model/texel_block_source.hpp"

namespace btfkit::input {

// Decodes texels [first, first + count) (texel = y * width + x) at every (light, view) into the
// data tensor's layout: value c of texel p at (light, view) goes to
// out[(p - first) * channels + c + ld * (light + lights * view)]; ld >= count * channels.
// Throws btfkit::FileError if a value decodes to infinity or NaN (a log model's exp overflowing).
void decode_ubo_texels(const UboBtf& btf, long first, long count, float* out, model::Index ld);

// All that assemble_ubo_btf returns but the tensor (D empty): sizes, directions, every cell present.
model::BtfData describe_ubo_btf(const UboBtf& btf);

// The whole tensor (texels x lights x views, as assemble_btf), decoded in parallel (threads 0 =
// all cores); directions from the file, every cell present. Refuses a tensor that does not fit
// in memory, before allocating it.
model::BtfData assemble_ubo_btf(const UboBtf& btf, int threads = 0);

// The tensor's texel rows decoded on demand, for out-of-core builds: no scratch file, the file's
// factors are the compact copy. Blocks must hold whole texels (first and rows multiples of the
// channels, or up to the end); each is decoded in parallel.
class UboBtfBlockSource : public model::TexelBlockSource {
 public:
  explicit UboBtfBlockSource(const UboBtf& btf, int threads = 0) : btf_(btf), threads_(threads) {}
  model::Index texels() const override { return model::Index(btf_.texels()) * model::Index(btf_.channels.size()); }
  model::Index lights() const override { return btf_.lights(); }
  model::Index views() const override { return btf_.views(); }
  void read(model::Index first, model::Tensor& block) override;

 private:
  const UboBtf& btf_;
  int threads_;
};

}  // namespace btfkit::input
