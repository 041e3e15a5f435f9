#pragma once
// An N-mode tensor: one contiguous float32 buffer with its shape beside it, the first index
// fastest (element (i0, i1, ..., iN-1) at i0 + I0 (i1 + I1 (i2 + ...))). For BTF data the modes
// are texels x illuminations x views, so a view's texel x light slice is a column-major matrix
// over the buffer and the texel-mode unfolding is the buffer itself: no unfolding is ever copied
// for the real data (docs/architecture.md).
#include <cstddef>
#include <vector>

#include <Eigen/Core>

#include "core/large_page_allocator.hpp"

namespace btfkit::model {

using Index = Eigen::Index;
using MatrixXf = Eigen::MatrixXf;
using MatrixXd = Eigen::MatrixXd;

class Tensor {
 public:
  Tensor() = default;
  explicit Tensor(std::vector<Index> shape, float fill = 0.0f);
  // A tensor whose values are not set: for outputs that are written whole (in parallel) next.
  static Tensor uninitialized(std::vector<Index> shape);

  const std::vector<Index>& shape() const { return shape_; }
  Index dim(size_t mode) const { return shape_.at(mode); }
  size_t modes() const { return shape_.size(); }
  Index size() const { return Index(data_.size()); }
  float* data() { return data_.data(); }
  const float* data() const { return data_.data(); }
  using Buffer = std::vector<float, LargePageAllocator<float>>;
  Buffer& values() { return data_; }
  const Buffer& values() const { return data_; }

  // The same buffer under another shape with as many elements (no data moves). Throws Error.
  void reshape(std::vector<Index> shape);

  // Linear offset of a multi-index (checked in debug builds only: this is an inner loop).
  Index offset(const std::vector<Index>& index) const;
  float& at(const std::vector<Index>& index) { return data_[size_t(offset(index))]; }
  float at(const std::vector<Index>& index) const { return data_[size_t(offset(index))]; }

  // Product of the dimensions before / after `mode`: the buffer is a (before x I_mode x after)
  // array, which is how mode-n products are computed without reordering.
  Index before(size_t mode) const;
  Index after(size_t mode) const;

 private:
  std::vector<Index> shape_;
  Buffer data_;
};

// B = A x_n M, M of size J x I_n: (A x_n M)(..., j, ...) = sum_i A(..., i, ...) M(j, i).
// Computed block by block as GEMMs over the buffer (each block a before x I_n column-major
// matrix), never forming the unfolding.
// Parallel over row chunks (threads 0 = all cores).
Tensor mode_product(const Tensor& A, const MatrixXf& M, size_t mode, int threads = 0);

// The mode-n unfolding A_(n): I_n x (product of the other dimensions), the other indices in
// increasing mode order, the first fastest, so that (A x_n M)_(n) = M A_(n). A copy: for small
// tensors (the textbook N-mode SVD and tests), never for a BTF's texel mode.
MatrixXf unfold(const Tensor& A, size_t mode);

// A_(n) A_(n)^T accumulated in double, without forming A_(n): the Gram matrix of mode n.
MatrixXd mode_gram(const Tensor& A, size_t mode, int threads = 0);
// The same Gram with every product and sum in double (Eigen, about a tenth of the speed). Where
// the float block sums' ~1e-7 of the largest eigenvalue would move the small eigenvectors that
// decide the error: HOOI's sweeps, at errors where its gain is that small.
MatrixXd mode_gram_double(const Tensor& A, size_t mode, int threads = 0);

// The Gram matrices of modes 1 and 2 of a 3-mode tensor in one pass over its buffer (blocks of
// mode-0 rows read once for both); equal to mode_gram(A, 1) and mode_gram(A, 2). The trace of
// either is ||A||^2, summed in double. `which` leaves one out (returned empty, 0 x 0): the other
// is then summed over the same blocks of mode-0 rows, so a tensor split into slabs of whole
// blocks gives the same sums slab by slab.
struct ModeGrams12 {
  MatrixXd mode1, mode2;
};
struct WhichGrams {
  bool mode1 = true, mode2 = true;
};
ModeGrams12 mode_grams_12(const Tensor& A, int threads = 0, WhichGrams which = {});

}  // namespace btfkit::model
