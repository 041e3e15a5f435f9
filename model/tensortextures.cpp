#include "model/tensortextures.hpp"

#include <algorithm>
#include <cmath>
#include <memory>

#include <Eigen/Cholesky>

#include "core/error.hpp"
#include "core/parallel.hpp"
#include "model/float_scratch_file.hpp"
#include "model/tucker_residual.hpp"

namespace btfkit::model {
namespace {

constexpr size_t kTexel = 0, kIllum = 1, kView = 2;

double relative_error_from(double residual_squares, double total) {
  return total > 0 ? std::sqrt(std::max(0.0, residual_squares) / total) : 0.0;
}

Index fixed_rank(Index fixed, Index dim) {
  return fixed > 0 ? std::min(fixed, dim) : dim;
}

Index choose_rank(const std::vector<double>& sv, Index fixed, double budget, bool by_error) {
  return by_error ? rank_for_energy(sv, budget) : fixed_rank(fixed, Index(sv.size()));
}

// ST-HOSVD truncates first the mode whose ratio of dimension to rank is larger: it shrinks the
// tensor most, so the second Gram is computed on a smaller tensor.
bool views_first(Index lights, Index views, Index illum_rank, Index view_rank) {
  return double(views) / double(view_rank) >= double(lights) / double(illum_rank);
}

// The Grams of D the first pass forms: both, except for a fixed-rank ST-HOSVD (and HOOI, which
// starts from it), whose order follows from the dimensions: it needs the first mode's only (one
// pass over D at half the flops).
WhichGrams first_pass_grams(const DecompositionOptions& o, Index L, Index V) {
  if (o.method == Method::Hosvd || o.target_error > 0) return {};
  const bool views = views_first(L, V, fixed_rank(o.illum_rank, L), fixed_rank(o.view_rank, V));
  return {.mode1 = !views, .mode2 = views};
}


double energy_from_grams(const ModeGrams12& g) {
  return g.mode1.size() > 0 ? g.mode1.trace() : g.mode2.trace();
}

// One Gram of a 3-mode tensor, summed over chunks of texel rows (mode_grams_12), so that a
// tensor read in blocks of whole chunks sums it exactly as the whole tensor does.
MatrixXd gram_by_texel_rows(const Tensor& A, size_t mode) {
  const ModeGrams12 g = mode_grams_12(A, 0, {.mode1 = mode == kIllum, .mode2 = mode == kView});
  return mode == kIllum ? g.mode1 : g.mode2;
}

// HOSVD: both mode matrices from D's Grams.
void set_hosvd(TensorTextures& m, const ModeGrams12& g, const DecompositionOptions& o, double budget) {
  const bool by_error = o.target_error > 0;
  const ModeBasis bl = mode_basis_from_gram(g.mode1), bv = mode_basis_from_gram(g.mode2);
  m.illum_singular_values = bl.singular_values;
  m.view_singular_values = bv.singular_values;
  m.U_illum = bl.U.leftCols(choose_rank(bl.singular_values, o.illum_rank, budget, by_error));
  m.U_view = bv.U.leftCols(choose_rank(bv.singular_values, o.view_rank, budget, by_error));
}

// ST-HOSVD after its first pass: the order, the ranks and the first mode's basis of D.
struct SequentialStart {
  bool views = true;                   // the view mode first
  size_t mode_a = 0, mode_b = 0;       // the first and the second mode
  Index second_rank = 0;               // with a target error, chosen from the second Gram instead
  ModeBasis first;
  MatrixXf U_first;                    // first.U truncated to the first mode's rank
};
SequentialStart sequential_start(const ModeGrams12& g, const DecompositionOptions& o, Index L, Index V, double budget) {
  Index rl = fixed_rank(o.illum_rank, L), rv = fixed_rank(o.view_rank, V);
  SequentialStart st;
  if (o.target_error > 0) {  // both spectra of D choose the ranks, and so the order
    ModeBasis bl = mode_basis_from_gram(g.mode1), bv = mode_basis_from_gram(g.mode2);
    rl = rank_for_energy(bl.singular_values, budget);
    rv = rank_for_energy(bv.singular_values, budget);
    st.views = views_first(L, V, rl, rv);
    st.first = std::move(st.views ? bv : bl);
  } else {
    st.views = views_first(L, V, rl, rv);
    st.first = mode_basis_from_gram(st.views ? g.mode2 : g.mode1);
  }
  st.mode_a = st.views ? kView : kIllum;
  st.mode_b = st.views ? kIllum : kView;
  st.second_rank = st.views ? rl : rv;
  st.U_first = st.first.U.leftCols(st.views ? rv : rl);
  return st;
}

// The rest of ST-HOSVD from the second mode's Gram of D projected onto U_first. The spectra
// reported are the ones it truncated: the first mode's of D, the second's of the projected
// tensor, so the squared error is exactly the sum of the discarded squares of both.
void finish_sequential(TensorTextures& m, const SequentialStart& st, const MatrixXd& second_gram,
                       const DecompositionOptions& o, double budget) {
  const ModeBasis second = mode_basis_from_gram(second_gram);
  const Index rank = o.target_error > 0 ? rank_for_energy(second.singular_values, budget) : st.second_rank;
  (st.views ? m.view_singular_values : m.illum_singular_values) = st.first.singular_values;
  (st.views ? m.illum_singular_values : m.view_singular_values) = second.singular_values;
  (st.views ? m.U_view : m.U_illum) = st.U_first;
  (st.views ? m.U_illum : m.U_view) = second.U.leftCols(rank);
}

// Truncates the texel mode of m.basis (T) to `rank` columns, last in ST-HOSVD order. T's texel
// unfolding is the buffer itself, a texels x (R_illum R_view) matrix M: its right singular
// vectors V come from the small column Gram M^T M, the left ones span M V_r, which is
// orthonormalised by two rounds of Cholesky QR (Grams in double, products on the parallel mode-n
// kernels). Then Z = T x_texels U_texel^T. Returns ||T - Z x_texels U_texel||^2 (in double): what
// the truncation adds to the squared error (orthogonal to the illumination and view residual).
double truncate_texel_mode(TensorTextures& m, Index fixed, double budget, bool by_error) {
  Tensor& T = m.basis;
  const Index texels = T.dim(kTexel), rl = T.dim(kIllum), rv = T.dim(kView);
  T.reshape({texels, rl * rv});
  const ModeBasis b = mode_basis_from_gram(mode_gram(T, 1));
  m.texel_singular_values = b.singular_values;
  if (b.singular_values.empty() || !(b.singular_values[0] > 0)) {  // T = 0: one zero component
    m.U_texel = MatrixXf::Identity(texels, 1);
    m.basis = Tensor({1, rl, rv});
    return 0.0;
  }
  Index rank = choose_rank(b.singular_values, fixed, budget, by_error);
  // Directions without energy cannot be orthonormalised from M V and carry nothing: not kept.
  Index numerical = 0;
  for (double sv : b.singular_values) numerical += sv > 1e-6 * b.singular_values[0];
  rank = std::max<Index>(1, std::min({rank, texels, numerical}));
  Tensor Y = mode_product(T, b.U.leftCols(rank).transpose(), 1);  // M V_r: texels x rank
  for (int round = 0; round < 2; ++round) {
    const Eigen::LLT<MatrixXd> llt(mode_gram(Y, 1));
    if (llt.info() != Eigen::Success) throw Error("TensorTextures: the texel basis is numerically rank-deficient");
    const MatrixXd L_inv = llt.matrixL().solve(MatrixXd::Identity(rank, rank));
    Y = mode_product(Y, L_inv.cast<float>(), 1);  // Y L^-T: orthonormal columns
  }
  m.U_texel = Eigen::Map<const MatrixXf>(Y.data(), texels, rank);
  T.reshape({texels, rl, rv});
  Tensor Z = mode_product(T, m.U_texel.transpose(), kTexel);
  // M - U_texel Z_(texels), a few columns at a time (no second T in memory).
  const Eigen::Map<const MatrixXf> M(T.data(), texels, rl * rv), Zm(Z.data(), rank, rl * rv);
  double squares = 0;
  for (Index c = 0; c < rl * rv; c += 64) {
    const Index n = std::min<Index>(64, rl * rv - c);
    const MatrixXf diff = M.middleCols(c, n) - m.U_texel * Zm.middleCols(c, n);
    squares += diff.cast<double>().squaredNorm();
  }
  m.basis = std::move(Z);
  return squares;
}

}  // namespace

Method parse_method(const std::string& name) {
  if (name == "hosvd") return Method::Hosvd;
  if (name == "sthosvd") return Method::StHosvd;
  if (name == "hooi") return Method::Hooi;
  throw Error("unknown method '" + name + "' (hosvd, sthosvd or hooi)");
}

Index rank_for_energy(const std::vector<double>& sv, double budget) {
  Index rank = Index(sv.size());
  double dropped = 0;
  while (rank > 1) {
    const double next = sv[size_t(rank - 1)] * sv[size_t(rank - 1)];
    if (dropped + next > budget) break;
    dropped += next;
    --rank;
  }
  return rank;
}

TensorTextures decompose(const Tensor& D, const DecompositionOptions& o) {
  if (D.modes() != 3) throw Error("TensorTextures: the data tensor must have 3 modes (texels, illuminations, views)");
  if (o.target_error < 0 || o.illum_rank < 0 || o.view_rank < 0 || o.texel_rank < 0)
    throw Error("TensorTextures: ranks and target error must not be negative");
  const bool by_error = o.target_error > 0;
  const bool texels = by_error ? o.truncate_texels : o.texel_rank > 0;
  // One pass over D for its Grams, and ||D||^2 as a Gram's trace (float block sums, summed in
  // double: good to ~1e-10, measured, since rounding sums of squares is unbiased).
  const ModeGrams12 grams = mode_grams_12(D, 0, first_pass_grams(o, D.dim(kIllum), D.dim(kView)));
  const double total = energy_from_grams(grams);
  const double budget = o.target_error * o.target_error * total / (texels ? 3 : 2);  // per decomposed mode
  TensorTextures m;
  if (o.method == Method::Hosvd) {
    set_hosvd(m, grams, o, budget);
    m.basis = mode_product(mode_product(D, m.U_illum.transpose(), kIllum), m.U_view.transpose(), kView);
  } else {
    const SequentialStart st = sequential_start(grams, o, D.dim(kIllum), D.dim(kView), budget);
    const Tensor Dp = mode_product(D, st.U_first.transpose(), st.mode_a);
    finish_sequential(m, st, gram_by_texel_rows(Dp, st.mode_b), o, budget);
    m.basis = mode_product(Dp, (st.views ? m.U_illum : m.U_view).transpose(), st.mode_b);
  }
  double squares = D.size() <= kDirectResidualValues || o.method == Method::Hooi
                       ? residual_squares(D, m.basis, m.U_illum, m.U_view)
                       : energy_residual_squares(total, m.basis, m.U_illum, m.U_view);

  if (o.method == Method::Hooi) {
    // Sweeps until one improves the relative error by less than the tolerance's share (or makes it worse:
    // then the previous sweep's model is kept), each error the residual computed directly and
    // each Gram in double (float block sums would stall the sweeps short of HOOI's answer).
    const Index rl = m.U_illum.cols(), rv = m.U_view.cols();
    double error = relative_error_from(squares, total);
    for (int it = 0; it < o.hooi_iterations && !m.hooi_converged; ++it) {
      TensorTextures next;
      {  // scoped: one partial projection alive at a time (peak memory)
        const Tensor Dv = mode_product(D, m.U_view.transpose(), kView);
        next.U_illum = mode_basis_from_gram(mode_gram_double(Dv, kIllum)).U.leftCols(rl);
      }
      const Tensor Dl = mode_product(D, next.U_illum.transpose(), kIllum);
      next.U_view = mode_basis_from_gram(mode_gram_double(Dl, kView)).U.leftCols(rv);
      next.basis = mode_product(Dl, next.U_view.transpose(), kView);
      const double next_squares = residual_squares(D, next.basis, next.U_illum, next.U_view);
      const double e = relative_error_from(next_squares, total);
      m.hooi_converged = error - e < o.hooi_tolerance * error;
      if (e > error) break;  // rounding has the last word: keep the better model
      m.hooi_errors.push_back(e);
      m.U_illum = std::move(next.U_illum);
      m.U_view = std::move(next.U_view);
      m.basis = std::move(next.basis);
      squares = next_squares;
      error = e;
    }
  }
  if (texels) squares += truncate_texel_mode(m, o.texel_rank, budget, by_error);
  m.relative_error = relative_error_from(squares, total);
  return m;
}

TensorTextures decompose_streamed(TexelBlockSource& source, const DecompositionOptions& o, const StreamingOptions& s) {
  if (o.method == Method::Hooi)
    throw Error("out of core: HOOI iterates over the data tensor many times; use sthosvd or hosvd");
  if (o.target_error < 0 || o.illum_rank < 0 || o.view_rank < 0 || o.texel_rank < 0)
    throw Error("TensorTextures: ranks and target error must not be negative");
  if (s.block_rows < 1) throw Error("out of core: a block needs at least one texel row");
  const Index T = source.texels(), L = source.lights(), V = source.views();
  const int passes = o.method == Method::Hosvd ? 2 : 3;
  // One block buffer at a time (the memory of a pass): the full blocks', then the last, shorter
  // block's in its place.
  const Index rows = std::min(s.block_rows, T);
  Tensor buffer;
  auto each_block = [&](int pass, const char* name, const std::function<void(Index first, const Tensor& block)>& f) {
    for (Index first = 0; first < T; first += rows) {
      const Index n = std::min(rows, T - first);
      if (buffer.modes() == 0 || buffer.dim(0) != n) {
        buffer = Tensor();
        buffer = Tensor::uninitialized({n, L, V});
      }
      source.read(first, buffer);
      f(first, buffer);
      if (s.progress) s.progress(pass, passes, name, first + n);
    }
  };
  const bool by_error = o.target_error > 0;
  const bool texels = by_error ? o.truncate_texels : o.texel_rank > 0;
  const WhichGrams which = first_pass_grams(o, L, V);
  ModeGrams12 grams{MatrixXd::Zero(which.mode1 ? L : 0, which.mode1 ? L : 0),
                    MatrixXd::Zero(which.mode2 ? V : 0, which.mode2 ? V : 0)};
  const char* first_name = which.mode1 && which.mode2 ? "both Grams" : which.mode1 ? "illumination Gram" : "view Gram";
  MatrixXd residual = MatrixXd::Zero(1, 1);  // ||D - model||^2, summed block by block
  const bool direct = T * L * V <= kDirectResidualValues;  // else from energies, at the end
  each_block(1, first_name, [&](Index, const Tensor& block) {
    const ModeGrams12 g = mode_grams_12(block, 0, which);
    grams.mode1 += g.mode1;
    grams.mode2 += g.mode2;
  });
  if (s.sum) {
    if (which.mode1) s.sum(grams.mode1);
    if (which.mode2) s.sum(grams.mode2);
  }
  const double total = energy_from_grams(grams);
  const double budget = o.target_error * o.target_error * total / (texels ? 3 : 2);
  TensorTextures m;
  bool views = false;
  std::unique_ptr<FloatScratchFile> projected;  // ST-HOSVD with a scratch folder: pass 2's projections
  Index projected_cells = 0;
  if (o.method == Method::Hosvd) {
    set_hosvd(m, grams, o, budget);
  } else {
    // The first mode's matrix from pass 1, the other's from the Gram of the blocks projected onto it.
    const SequentialStart st = sequential_start(grams, o, L, V, budget);
    const Index n = st.views ? L : V;
    projected_cells = st.U_first.cols() * n;
    if (!s.scratch_dir.empty())
      projected = std::make_unique<FloatScratchFile>(s.scratch_dir, T * projected_cells, "the build's projection scratch file");
    MatrixXd G = MatrixXd::Zero(n, n);
    each_block(2, st.views ? "illumination Gram" : "view Gram", [&](Index first, const Tensor& block) {
      const Tensor p = mode_product(block, st.U_first.transpose(), st.mode_a);
      if (projected) {  // the blocks are not read again: the first projection's residual now
        projected->write(first * projected_cells, p.data(), p.size());
        if (direct)
          residual(0, 0) += st.views ? residual_squares(block, p, MatrixXf(), st.U_first) : residual_squares(block, p, st.U_first, MatrixXf());
      }
      G += gram_by_texel_rows(p, st.mode_b);
    });
    if (s.sum) s.sum(G);
    finish_sequential(m, st, G, o, budget);
    views = st.views;
  }
  const Index kl = m.U_illum.cols(), kv = m.U_view.cols();
  const double basis_bytes = double(T) * double(kl) * double(kv) * sizeof(float);
  if (s.max_basis_bytes > 0 && basis_bytes > s.max_basis_bytes)
    throw Error("out of core: the model at ranks " + std::to_string(kl) + " x " + std::to_string(kv) + " takes " +
                std::to_string(basis_bytes / 1048576.0) + " MiB, more than the " +
                std::to_string(s.max_basis_bytes / 1048576.0) + " MiB the memory limit leaves it (give lower ranks, "
                "or a larger --memory-limit)");
  m.basis = Tensor::uninitialized({T, kl, kv});
  // The projections in the order decompose() applies them (the same float rounding).
  const bool illum_first = o.method == Method::Hosvd || !views;
  auto keep = [&](Index first, const Tensor& b) {
    const Index n = b.dim(0);
    for (Index c = 0; c < kl * kv; ++c) std::copy_n(b.data() + c * n, n, m.basis.data() + c * T + first);
  };
  if (projected) {  // pass 2's projections, read back: the second product only
    const MatrixXf& U_second = views ? m.U_illum : m.U_view;
    const size_t second = views ? kIllum : kView;
    buffer = Tensor();  // the source's blocks are not read again
    Tensor p;
    for (Index first = 0; first < T; first += rows) {
      const Index n = std::min(rows, T - first);
      std::vector<Index> shape = views ? std::vector<Index>{n, L, kv} : std::vector<Index>{n, kl, V};
      if (p.modes() == 0 || p.shape() != shape) p = Tensor::uninitialized(shape);
      projected->read(first * projected_cells, p.data(), p.size());
      const Tensor c = mode_product(p, U_second.transpose(), second);
      // What the second projection adds to the first's residual (orthogonal to it).
      if (direct)
        residual(0, 0) += views ? residual_squares(p, c, m.U_illum, MatrixXf()) : residual_squares(p, c, MatrixXf(), m.U_view);
      keep(first, c);
      if (s.progress) s.progress(passes, passes, "projection", first + n);
    }
    projected.reset();
  } else {
    each_block(passes, "projection", [&](Index first, const Tensor& block) {
      const Tensor c = illum_first ? mode_product(mode_product(block, m.U_illum.transpose(), kIllum), m.U_view.transpose(), kView)
                                   : mode_product(mode_product(block, m.U_view.transpose(), kView), m.U_illum.transpose(), kIllum);
      if (direct) residual(0, 0) += residual_squares(block, c, m.U_illum, m.U_view);
      keep(first, c);
    });
  }
  if (s.sum && direct) s.sum(residual);
  if (s.gather && !s.gather(m.basis)) return m;  // another process has the whole T
  double error_squares = direct ? residual(0, 0) : energy_residual_squares(total, m.basis, m.U_illum, m.U_view);
  if (texels) error_squares += truncate_texel_mode(m, o.texel_rank, budget, by_error);
  m.relative_error = relative_error_from(error_squares, total);
  return m;
}

Tensor reconstruct(const TensorTextures& m) {
  const Tensor lv = mode_product(mode_product(m.basis, m.U_illum, kIllum), m.U_view, kView);
  return m.texels_truncated() ? mode_product(lv, m.U_texel, kTexel) : lv;
}

}  // namespace btfkit::model
