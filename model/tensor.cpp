#include "model/tensor.hpp"

#include <algorithm>
#include <cassert>
#include <numeric>

#include "core/error.hpp"
#include "core/parallel.hpp"
#include "model/blas.hpp"
#include "model/gram_kernel.hpp"

namespace btfkit::model {

namespace {
Index element_count(const std::vector<Index>& shape) {
  Index n = 1;
  for (Index d : shape) {
    if (d < 1) throw Error("tensor: every dimension must be at least 1");
    n *= d;
  }
  return n;
}
}  // namespace

Tensor::Tensor(std::vector<Index> shape, float fill) : shape_(std::move(shape)) {
  data_.assign(size_t(element_count(shape_)), fill);
}

Tensor Tensor::uninitialized(std::vector<Index> shape) {
  Tensor t;
  t.data_.resize(size_t(element_count(shape)));
  t.shape_ = std::move(shape);
  return t;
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
// Rows per float rank update of a Gram: float sums of this many products stay accurate to ~1e-6.
constexpr Index kGramChunk = 4096;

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
  Tensor B = Tensor::uninitialized(shape);
  const Index lo = A.before(mode), hi = A.after(mode), I = A.dim(mode), J = M.rows();
  const auto work = chunks(hi, lo, 32768);  // long row runs: each column of a chunk is one stream
  parallel_for(work.size(), threads, [&](size_t i) {
    const Chunk& c = work[i];
    // b = a M^T over the chunk's rows: a (rows x I, leading dimension lo), M (J x I).
    blas::gemm_nt(c.rows, J, I, A.data() + c.block * lo * I + c.row, lo, M.data(), J,
                  B.data() + c.block * lo * J + c.row, lo);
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

namespace {
// acc += the symmetric matrix whose lower triangle is g (n x n, column-major float).
void add_lower(const std::vector<float>& g, Index n, MatrixXd& acc) {
  for (Index j = 0; j < n; ++j)
    for (Index i = j; i < n; ++i) acc(i, j) += double(g[size_t(i + n * j)]);
}
MatrixXd symmetric_from_lower(MatrixXd m) {
  m.triangularView<Eigen::StrictlyUpper>() = m.transpose();
  return m;
}
MatrixXd sum(const std::vector<MatrixXd>& parts) {
  MatrixXd total = MatrixXd::Zero(parts.at(0).rows(), parts.at(0).cols());
  for (const auto& p : parts) total += p;
  return total;
}
}  // namespace

MatrixXd mode_gram(const Tensor& A, size_t mode, int threads) {
  const Index lo = A.before(mode), hi = A.after(mode), I = A.dim(mode);
  // Each block is a lo x I matrix whose columns are pieces of mode-n fibres: G += a^T a. The
  // products run in float at BLAS speed (symmetric rank updates: half the flops) over chunks of
  // rows short enough that float sums stay accurate to ~1e-6; chunks are summed in double per
  // worker, then across workers (Grams square the condition number).
  const auto work = chunks(hi, lo, kGramChunk);
  const int workers = std::max(1, std::min(resolve_thread_count(threads), int(work.size())));
  std::vector<MatrixXd> partial(size_t(workers), MatrixXd::Zero(I, I));
  std::vector<std::vector<float>> scratch(size_t(workers), std::vector<float>(size_t(I * I)));
  parallel_for_workers(work.size(), workers, [&](size_t i, int w) {
    const Chunk& c = work[i];
    gram_lower_tn(I, c.rows, A.data() + c.block * lo * I + c.row, lo, scratch[size_t(w)].data());
    add_lower(scratch[size_t(w)], I, partial[size_t(w)]);
  });
  return symmetric_from_lower(sum(partial));
}

MatrixXd mode_gram_double(const Tensor& A, size_t mode, int threads) {
  const Index lo = A.before(mode), hi = A.after(mode), I = A.dim(mode);
  const auto work = chunks(hi, lo, kGramChunk);
  const int workers = std::max(1, std::min(resolve_thread_count(threads), int(work.size())));
  std::vector<MatrixXd> partial(size_t(workers), MatrixXd::Zero(I, I));
  parallel_for_workers(work.size(), workers, [&](size_t i, int w) {
    const Chunk& c = work[i];
    const Eigen::Map<const MatrixXf, 0, Eigen::OuterStride<>> a(A.data() + c.block * lo * I + c.row, c.rows, I,
                                                                Eigen::OuterStride<>(lo));
    const MatrixXd x = a.cast<double>();
    partial[size_t(w)].selfadjointView<Eigen::Lower>().rankUpdate(x.transpose());
  });
  return symmetric_from_lower(sum(partial));
}

ModeGrams12 mode_grams_12(const Tensor& A, int threads, WhichGrams which) {
  if (A.modes() != 3) throw Error("mode_grams_12: the tensor must have 3 modes");
  const Index P = A.dim(0), L = A.dim(1), V = A.dim(2);
  const Index n1 = which.mode1 ? L : 0, n2 = which.mode2 ? V : 0;  // the Grams' sizes (0: left out)
  // One loop over blocks of mode-0 rows (all of modes 1 and 2: rows x L x V floats), each feeding
  // both Grams: V rank updates of the mode-1 Gram (each a rows x L slice, leading dimension P) and
  // L of the mode-2 Gram (rows x V, leading dimension P L). Blocks that fit in cache (tried: 79,
  // 256 and 1024 rows at 81 x 81) were slower: the rank updates lose more on short sums than the
  // second read from memory costs (docs/model-performance.md).
  const auto work = chunks(1, P, kGramChunk);
  const int workers = std::max(1, std::min(resolve_thread_count(threads), int(work.size())));
  std::vector<MatrixXd> part1(size_t(workers), MatrixXd::Zero(n1, n1)), part2(size_t(workers), MatrixXd::Zero(n2, n2));
  std::vector<std::vector<float>> scratch(size_t(workers), std::vector<float>(size_t(std::max(n1, n2) * std::max(n1, n2))));
  parallel_for_workers(work.size(), workers, [&](size_t i, int w) {
    const Chunk& c = work[i];
    std::vector<float>& g = scratch[size_t(w)];
    for (Index v = 0; v < V && which.mode1; ++v) {
      gram_lower_tn(L, c.rows, A.data() + c.row + P * L * v, P, g.data());
      add_lower(g, L, part1[size_t(w)]);
    }
    for (Index l = 0; l < L && which.mode2; ++l) {
      gram_lower_tn(V, c.rows, A.data() + c.row + P * l, P * L, g.data());
      add_lower(g, V, part2[size_t(w)]);
    }
  });
  return {symmetric_from_lower(sum(part1)), symmetric_from_lower(sum(part2))};
}

}  // namespace btfkit::model
