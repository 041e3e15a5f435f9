#include "model/tensor.hpp"

#include <cassert>
#include <numeric>

#include "core/error.hpp"
#include "core/parallel.hpp"

namespace btfkit::model {

Tensor::Tensor(std::vector<Index> shape, float fill) : shape_(std::move(shape)) {
  Index n = 1;
  for (Index d : shape_) {
    if (d < 1) throw Error("tensor: every dimension must be at least 1");
    n *= d;
  }
  data_.assign(size_t(n), fill);
}

void Tensor::reshape(std::vector<Index> shape) {
  Index n = 1;
  for (Index d : shape) n *= d;
  if (n != size()) throw Error("tensor: reshape to " + std::to_string(n) + " elements from " + std::to_string(size()));
  shape_ = std::move(shape);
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

namespace {
// The buffer seen as `blocks` column-major (rows x cols) matrices; work is split into row
// chunks of every block, so both many small blocks and one huge block parallelise.
struct Chunk {
  Index block, row, rows;
};
std::vector<Chunk> chunks(Index blocks, Index rows, Index chunk_rows) {
  std::vector<Chunk> out;
  for (Index k = 0; k < blocks; ++k)
    for (Index r = 0; r < rows; r += chunk_rows) out.push_back({k, r, std::min(chunk_rows, rows - r)});
  return out;
}
}  // namespace

Tensor mode_product(const Tensor& A, const MatrixXf& M, size_t mode, int threads) {
  if (mode >= A.modes()) throw Error("mode_product: mode " + std::to_string(mode) + " out of range");
  if (M.cols() != A.dim(mode))
    throw Error("mode_product: matrix has " + std::to_string(M.cols()) + " columns, mode " +
                std::to_string(mode) + " has dimension " + std::to_string(A.dim(mode)));
  std::vector<Index> shape = A.shape();
  shape[mode] = M.rows();
  Tensor B(shape);
  const Index lo = A.before(mode), hi = A.after(mode), I = A.dim(mode), J = M.rows();
  const MatrixXf Mt = M.transpose();
  const auto work = chunks(hi, lo, 32768);  // long row runs: each column of a chunk is one stream
  parallel_for(work.size(), threads, [&](size_t i) {
    const Chunk& c = work[i];
    const Eigen::Map<const MatrixXf> a(A.data() + c.block * lo * I, lo, I);
    Eigen::Map<MatrixXf> b(B.data() + c.block * lo * J, lo, J);
    b.middleRows(c.row, c.rows).noalias() = a.middleRows(c.row, c.rows) * Mt;
  });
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

MatrixXd mode_gram(const Tensor& A, size_t mode, int threads) {
  const Index lo = A.before(mode), hi = A.after(mode), I = A.dim(mode);
  // Each block is a lo x I matrix whose columns are pieces of mode-n fibres: G += a^T a. The
  // products run in float at GEMM speed over chunks of rows short enough that float sums stay
  // accurate to ~1e-6 (symmetric rank updates: half the flops); chunks are summed in double per
  // worker, then across workers (Grams square the condition number).
  constexpr Index kChunk = 4096;
  const auto work = chunks(hi, lo, kChunk);
  const int workers = std::max(1, std::min(resolve_thread_count(threads), int(work.size())));
  std::vector<MatrixXd> partial(size_t(workers), MatrixXd::Zero(I, I));
  parallel_for_workers(work.size(), workers, [&](size_t i, int w) {
    const Chunk& c = work[i];
    const Eigen::Map<const MatrixXf> a(A.data() + c.block * lo * I, lo, I);
    MatrixXf g = MatrixXf::Zero(I, I);
    g.selfadjointView<Eigen::Lower>().rankUpdate(a.middleRows(c.row, c.rows).transpose());
    partial[size_t(w)] += g.selfadjointView<Eigen::Lower>().toDenseMatrix().cast<double>();
  });
  MatrixXd G = MatrixXd::Zero(I, I);
  for (const auto& p : partial) G += p;
  return G;
}

}  // namespace btfkit::model
