#pragma once
// The data tensor of images on a grid (as assemble_btf) kept in a scratch file instead of in
// memory, for out-of-core builds (btfkit build --out-of-core, docs/model-performance.md). Each
// image is decoded once and its texel rows are written into each block of the file: block k
// holds rows [k B, (k + 1) B) x lights x views, laid out as a tensor block, so a pass over the
// tensor reads each block in one piece. Masked texels are stored as NaN; they, and the cells
// without an image, read back as the texel's mean over its valid values, as assemble_btf fills
// them.
//
// The file (model/float_scratch_file) is created in `dir` and unlinked at once.
#include <filesystem>
#include <functional>
#include <memory>
#include <vector>

#include "model/btf_data.hpp"
#include "model/float_scratch_file.hpp"
#include "model/texel_block_source.hpp"

namespace btfkit::model {

class BtfScratch : public TexelBlockSource {
 public:
  // Decodes every image (in parallel) into a new scratch file in `dir`. Throws btfkit::Error as
  // assemble_btf does, and when `dir` has less free space than the tensor needs. `progress` is
  // called after each image with the number done (from worker threads).
  // With `slab`, only those texel rows of the tensor are kept (a process's share of an MPI build;
  // every image is still decoded whole): the source's rows are then the slab's.
  BtfScratch(const std::vector<BtfImage>& images, int lights, int views, const std::filesystem::path& dir,
             Index block_rows, int threads, const std::function<void(long images_done)>& progress = {}, RowRange slab = {});
  ~BtfScratch() override;
  BtfScratch(const BtfScratch&) = delete;
  BtfScratch& operator=(const BtfScratch&) = delete;

  // Everything assemble_btf returns but the tensor (D is empty); filled_values counts the slab's.
  const BtfData& data() const { return data_; }
  Index block_rows() const { return block_rows_; }
  Index texels() const override { return texels_; }
  Index lights() const override { return data_.light_dirs.size(); }
  Index views() const override { return data_.view_dirs.size(); }
  // `first` must start a block of the file and `block` have that block's rows.
  void read(Index first, Tensor& block) override;

 private:
  BtfData data_;
  Index texels_ = 0, block_rows_ = 0;
  std::vector<float> mean_;  // per texel row, over its valid values; empty when there are no holes
  std::unique_ptr<FloatScratchFile> file_;
};

}  // namespace btfkit::model
