#pragma once
// The data tensor D (texels x lights x views) read a block of texel rows at a time, for building
// a model without holding D in memory (decompose_streamed, model/tensortextures.hpp). Sources: a
// tensor in memory (TensorBlockSource, for tests), the scratch file of a set of images
// (model/btf_scratch.hpp) and a UBO2014 .btf file's factors (input/ubo_btf_data.hpp).
#include "model/tensor.hpp"

namespace btfkit::model {

// Texel rows [first, first + rows) of a tensor; rows -1: to the end.
struct RowRange {
  Index first = 0, rows = -1;
};

class TexelBlockSource {
 public:
  virtual ~TexelBlockSource() = default;
  virtual Index texels() const = 0;  // rows of D
  virtual Index lights() const = 0;
  virtual Index views() const = 0;
  // Rows [first, first + block.dim(0)) of D into `block`, a rows x lights x views tensor (D's
  // layout restricted to those rows). Called from one thread at a time, blocks in any order.
  virtual void read(Index first, Tensor& block) = 0;
};

// A source over a tensor in memory (copies its rows).
class TensorBlockSource : public TexelBlockSource {
 public:
  explicit TensorBlockSource(const Tensor& D) : D_(D) {}
  Index texels() const override { return D_.dim(0); }
  Index lights() const override { return D_.dim(1); }
  Index views() const override { return D_.dim(2); }
  void read(Index first, Tensor& block) override;

 private:
  const Tensor& D_;
};

// Rows [first, first + rows) of another source, as a source of their own: a process's slab of
// an MPI build. Reads go to the whole source at the slab's offset.
class SlabBlockSource : public TexelBlockSource {
 public:
  SlabBlockSource(TexelBlockSource& whole, Index first, Index rows) : whole_(whole), first_(first), rows_(rows) {}
  Index texels() const override { return rows_; }
  Index lights() const override { return whole_.lights(); }
  Index views() const override { return whole_.views(); }
  void read(Index first, Tensor& block) override;

 private:
  TexelBlockSource& whole_;
  Index first_, rows_;
};

}  // namespace btfkit::model
