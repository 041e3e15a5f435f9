#include "model/synthesis.hpp"

#include <algorithm>

#include "core/error.hpp"
#include "core/parallel.hpp"
#include "model/blas.hpp"

namespace btfkit::model {

Eigen::VectorXf blend_rows(const MatrixXf& U, const DirectionInterpolator::Weights& w) {
  Eigen::VectorXf out = Eigen::VectorXf::Zero(U.cols());
  for (int k = 0; k < 3; ++k)
    if (w.weight[size_t(k)] > 0) out += float(w.weight[size_t(k)]) * U.row(w.index[size_t(k)]).transpose();
  return out;
}

Synthesizer::Synthesizer(const Model& model)
    : model_(model), lights_(model.light_dirs), views_(model.view_dirs) {}

Image Synthesizer::render(const Eigen::VectorXf& l, const Eigen::VectorXf& v) const {
  const TensorTextures& tt = model_.tt;
  const Tensor& T = tt.basis;  // T, or the core Z when the texel mode is truncated
  const Index rows = T.dim(0), rl = T.dim(1), rv = T.dim(2);
  if (l.size() != rl || v.size() != rv) throw Error("synthesis: coefficient vectors do not match the model's ranks");
  // d(r) = sum_j v_j sum_i l_i T(r, i, j): per chunk of rows, T's rl x rv columns times their
  // weights (a GEMV on OpenBLAS), so T is read once, from every core (it is the whole cost:
  // docs/model-performance.md).
  Image img(model_.width, model_.height, model_.channels);
  Eigen::VectorXf core;  // Z's contraction, when the texel mode is truncated
  if (tt.texels_truncated()) core.resize(rows);
  Eigen::Map<Eigen::VectorXf> d(tt.texels_truncated() ? core.data() : img.pixels.data(), rows);
  // The weights of T's rl x rv columns, l_i v_j, column i + rl j.
  Eigen::VectorXf w(rl * rv);
  for (Index j = 0; j < rv; ++j) w.segment(rl * j, rl) = l * v(j);
  constexpr Index kChunk = 8192;
  const Index chunks = (rows + kChunk - 1) / kChunk;
  parallel_for(size_t(chunks), 0, [&](size_t c) {
    const Index r0 = Index(c) * kChunk, n = std::min(kChunk, rows - r0);
    blas::gemv_n(n, rl * rv, T.data() + r0, rows, w.data(), d.data() + r0);
  });
  if (tt.texels_truncated()) Eigen::Map<Eigen::VectorXf>(img.pixels.data(), tt.texels()) = tt.U_texel * core;
  return img;
}

Image Synthesizer::render(const Eigen::Vector3d& view_dir, const Eigen::Vector3d& light_dir, bool* clamped) const {
  const auto wl = lights_.weights(light_dir), wv = views_.weights(view_dir);
  if (clamped) *clamped = wl.clamped || wv.clamped;
  return render(blend_rows(model_.tt.U_illum, wl), blend_rows(model_.tt.U_view, wv));
}

}  // namespace btfkit::model
