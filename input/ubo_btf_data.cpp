#include "input/ubo_btf_data.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/error.hpp"
#include "core/memory.hpp"
#include "core/parallel.hpp"
#include "model/blas.hpp"

namespace btfkit::input {

void decode_ubo_texels(const UboBtf& btf, long first, long count, float* out, model::Index ld) {
  const long angles = btf.angles();
  const size_t channels = btf.channels.size();
  if (first < 0 || count < 0 || first + count > btf.texels() || ld < count * long(channels))
    throw Error("UBO2014 BTF: texels " + std::to_string(first) + " to " + std::to_string(first + count) +
                " are not a block of the file's " + std::to_string(btf.texels()));
  if (count == 0) return;
  // Per channel the block's decorrelated values, count x angles (column-major):
  // the SxV rows of the block (nc x count, column-major) transposed, times U (nc x angles).
  std::vector<float> decorrelated(size_t(count) * size_t(angles) * channels);
  for (size_t c = 0; c < channels; ++c) {
    const UboBtfChannel& ch = btf.channels[c];
    const model::Index nc = ch.components;
    model::blas::gemm_tn(count, angles, nc, ch.SxV.data() + first * nc, nc, ch.U.data(), nc,
                  decorrelated.data() + c * size_t(count) * size_t(angles), count);
  }
  std::vector<const float*> d(channels);
  for (long a = 0; a < angles; ++a) {
    for (size_t c = 0; c < channels; ++c) d[c] = decorrelated.data() + (c * size_t(angles) + size_t(a)) * size_t(count);
    float* values = out + model::Index(a) * ld;
    ubo_undecorrelate(btf, d, count, values);
    // A log model of a damaged (or hostile) file can overflow: refused, never modelled.
    for (long i = 0; i < count * long(channels); ++i)
      if (!std::isfinite(values[i])) {
        const long texel = first + i / long(channels);
        throw FileError(btf.file, "decodes to a value that is not finite at texel (" +
                                      std::to_string(texel % btf.width) + ", " + std::to_string(texel / btf.width) +
                                      "), light " + std::to_string(a % btf.lights()) + ", view " +
                                      std::to_string(a / btf.lights()));
      }
  }
}

model::BtfData describe_ubo_btf(const UboBtf& btf) {
  model::BtfData b;
  b.width = btf.width;
  b.height = btf.height;
  b.channels = int(btf.channels.size());
  b.light_dirs = btf.light_dirs;
  b.view_dirs = btf.view_dirs;
  b.present.assign(size_t(btf.lights()) * size_t(btf.views()), 1);
  return b;
}

model::BtfData assemble_ubo_btf(const UboBtf& btf, int threads) {
  model::BtfData b = describe_ubo_btf(btf);
  const int lights = btf.lights(), views = btf.views();
  const model::Index T = model::Index(btf.texels()) * b.channels;
  check_fits_in_memory(double(T) * lights * views * sizeof(float),
                       "the data tensor of " + btf.file.string() + " (" + std::to_string(T) + " texel values x " +
                           std::to_string(lights) + " lights x " + std::to_string(views) + " views)",
                       " (btfkit build can run out of core: --memory-limit, --out-of-core)");
  b.D = model::Tensor::uninitialized({T, lights, views});
  // Blocks of texels whose decorrelated values (texels x angles x channels) take about 16 MiB.
  const long per_block =
      std::clamp<long>((long(4) << 20) / std::max<long>(1, btf.angles() * b.channels), 1, 4096);
  const long texels = btf.texels(), blocks = (texels + per_block - 1) / per_block;
  parallel_for(size_t(blocks), threads, [&](size_t k) {
    const long first = long(k) * per_block, count = std::min(per_block, texels - first);
    decode_ubo_texels(btf, first, count, b.D.data() + first * b.channels, T);
  });
  return b;
}

void UboBtfBlockSource::read(model::Index first, model::Tensor& block) {
  const model::Index channels = model::Index(btf_.channels.size()), rows = block.dim(0);
  if (first % channels != 0 || (rows % channels != 0 && first + rows != texels()) || first + rows > texels() ||
      block.dim(1) != lights() || block.dim(2) != views())
    throw Error("UBO2014 BTF: rows " + std::to_string(first) + " to " + std::to_string(first + rows) +
                " are not a block of whole texels");
  const long texel0 = long(first / channels), count = long(rows / channels);
  constexpr long kPiece = 64;  // texels decoded by one call (its scratch: 64 x angles x channels floats)
  const long pieces = (count + kPiece - 1) / kPiece;
  parallel_for(size_t(pieces), threads_, [&](size_t k) {
    const long at = long(k) * kPiece, n = std::min(kPiece, count - at);
    decode_ubo_texels(btf_, texel0 + at, n, block.data() + at * channels, rows);
  });
}

}  // namespace btfkit::input
