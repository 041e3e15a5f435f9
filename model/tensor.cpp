#include "model/tensor.hpp"

#include <cassert>
#include <numeric>

#include "core/error.hpp"

namespace btfkit::model {

Tensor::Tensor(std::vector<Index> shape, float fill) : shape_(std::move(shape)) {
  Index n = 1;
  for (Index d : shape_) {
    if (d < 1) throw Error("tensor: every dimension must be at least 1");
    n *= d;
  }
  data_.assign(size_t(n), fill);
}

Index Tensor::offset(const std::vector<Index>& index) const {
  assert(index.size() == shape_.size());
  Index off = 0;
  for (size_t m = shape_.size(); m-- > 0;) {
    assert(index[m] >= 0 && index[m] < shape_[m]);
    off = off * shape_[m] + index[m];
  }
  return off;
}

Index Tensor::before(size_t mode) const {
  return std::accumulate(shape_.begin(), shape_.begin() + long(mode), Index(1), std::multiplies<>());
}

Index Tensor::after(size_t mode) const {
  return std::accumulate(shape_.begin() + long(mode) + 1, shape_.end(), Index(1), std::multiplies<>());
}

Tensor mode_product(const Tensor& A, const MatrixXf& M, size_t mode) {
  if (mode >= A.modes()) throw Error("mode_product: mode " + std::to_string(mode) + " out of range");
  if (M.cols() != A.dim(mode))
    throw Error("mode_product: matrix has " + std::to_string(M.cols()) + " columns, mode " +
                std::to_string(mode) + " has dimension " + std::to_string(A.dim(mode)));
  std::vector<Index> shape = A.shape();
  shape[mode] = M.rows();
  Tensor B(shape);
  const Index lo = A.before(mode), hi = A.after(mode), I = A.dim(mode), J = M.rows();
  for (Index k = 0; k < hi; ++k) {
    const Eigen::Map<const MatrixXf> a(A.data() + k * lo * I, lo, I);
    Eigen::Map<MatrixXf> b(B.data() + k * lo * J, lo, J);
    b.noalias() = a * M.transpose();
  }
  return B;
}

MatrixXf unfold(const Tensor& A, size_t mode) {
  const Index lo = A.before(mode), hi = A.after(mode), I = A.dim(mode);
  MatrixXf out(I, lo * hi);
  for (Index k = 0; k < hi; ++k) {
    const Eigen::Map<const MatrixXf> a(A.data() + k * lo * I, lo, I);
    out.middleCols(k * lo, lo) = a.transpose();
  }
  return out;
}

MatrixXd mode_gram(const Tensor& A, size_t mode) {
  const Index lo = A.before(mode), hi = A.after(mode), I = A.dim(mode);
  MatrixXd G = MatrixXd::Zero(I, I);
  // Each block is a lo x I matrix whose columns are pieces of mode-n fibres: G += a^T a. The
  // products run in float at GEMM speed over chunks of rows short enough that float sums stay
  // exact to ~1e-6; chunks and blocks are summed in double (Grams square the condition number).
  constexpr Index kChunk = 1024;
  for (Index k = 0; k < hi; ++k) {
    const Eigen::Map<const MatrixXf> a(A.data() + k * lo * I, lo, I);
    for (Index r = 0; r < lo; r += kChunk) {
      const auto rows = a.middleRows(r, std::min(kChunk, lo - r));
      G += (rows.transpose() * rows).cast<double>();
    }
  }
  return G;
}

}  // namespace btfkit::model
