#include "model/btf_scratch.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <mutex>
#include <string>

#include "core/error.hpp"

namespace btfkit::model {
namespace fs = std::filesystem;

BtfScratch::BtfScratch(const std::vector<BtfImage>& images, int lights, int views, const fs::path& dir,
                       Index block_rows, int threads, const std::function<void(long)>& progress, RowRange slab) {
  if (block_rows < 1) throw Error("BTF scratch: a block needs at least one texel row");
  const Index cells = Index(lights) * views;
  // Per texel row: sum and count of the valid values, for the mean that fills holes. Only a grid
  // with masks or without an image in every cell has holes, and only then are the sums kept.
  const bool may_have_holes = Index(images.size()) < cells ||
                              std::any_of(images.begin(), images.end(), [](const BtfImage& im) { return !im.mask.empty(); });
  std::vector<double> sum;
  std::vector<int> count;
  long masked = 0;
  std::mutex mutex;
  std::atomic<long> done{0};
  Index first_row = 0;
  auto start = [&](const BtfData& b) {
    const Index all = Index(b.width) * b.height * b.channels;
    if (slab.first < 0 || slab.first > all || (slab.rows >= 0 && slab.first + slab.rows > all))
      throw Error("BTF scratch: the slab of rows " + std::to_string(slab.first) + " to " +
                  std::to_string(slab.first + slab.rows) + " is not in the tensor's " + std::to_string(all));
    first_row = slab.first;
    texels_ = slab.rows < 0 ? all - slab.first : slab.rows;
    block_rows_ = std::max<Index>(1, std::min(block_rows, texels_));
    file_ = std::make_unique<FloatScratchFile>(dir, texels_ * cells, "the build's scratch file");
    if (may_have_holes) {
      sum.assign(size_t(texels_), 0.0);
      count.assign(size_t(texels_), 0);
    }
  };
  auto sink = [&](size_t cell, const Image& tex, const Image& mask) {
    std::vector<float> marked;  // the slab's rows, masked texels as NaN
    const float* values = tex.pixels.data() + first_row;
    if (!mask.empty()) {
      marked.assign(values, values + texels_);
      for (Index t = 0; t < texels_; ++t)
        if (mask.pixels[size_t((first_row + t) / tex.channels)] < 0.5f)
          marked[size_t(t)] = std::numeric_limits<float>::quiet_NaN();
      values = marked.data();
    }
    for (Index k = 0, first = 0; first < texels_; ++k, first += block_rows_) {
      const Index rows = std::min(block_rows_, texels_ - first);
      file_->write(k * block_rows_ * cells + Index(cell) * rows, values + first, rows);
    }
    if (may_have_holes) {
      std::lock_guard lock(mutex);
      for (Index t = 0; t < texels_; ++t) {
        if (std::isnan(values[t])) {
          ++masked;
          continue;
        }
        sum[size_t(t)] += values[t];
        ++count[size_t(t)];
      }
    }
    if (progress) progress(++done);
  };
  data_ = scan_btf_images(images, lights, views, threads, start, sink);
  data_.filled_values = masked + data_.missing_images * long(texels_);
  if (data_.filled_values == 0) return;  // nothing to fill: read() copies the file's values only
  mean_.resize(size_t(texels_));
  for (Index t = 0; t < texels_; ++t) mean_[size_t(t)] = count[size_t(t)] ? float(sum[size_t(t)] / count[size_t(t)]) : 0.0f;
}

BtfScratch::~BtfScratch() = default;

void BtfScratch::read(Index first, Tensor& block) {
  const Index rows = block.dim(0), cells = lights() * views();
  if (first % block_rows_ != 0 || rows != std::min(block_rows_, texels_ - first) || block.dim(1) != lights() ||
      block.dim(2) != views())
    throw Error("BTF scratch: rows " + std::to_string(first) + " to " + std::to_string(first + rows) +
                " are not a block of the file");
  file_->read(first * cells, block.data(), rows * cells);
  if (mean_.empty()) return;  // no holes
  for (Index c = 0; c < cells; ++c) {
    float* v = block.data() + c * rows;
    if (!data_.present[size_t(c)]) {
      std::copy_n(mean_.data() + first, rows, v);
      continue;
    }
    for (Index i = 0; i < rows; ++i)
      if (std::isnan(v[i])) v[i] = mean_[size_t(first + i)];
  }
}

}  // namespace btfkit::model
