#include "model/texel_synthesis.hpp"

#include "core/error.hpp"
#include "core/parallel.hpp"
#include "model/synthesis.hpp"

namespace btfkit::model {

TexelSynthesizer::TexelSynthesizer(const Model& m)
    : width_(m.width), height_(m.height), channels_(m.channels), k_(0), U_illum_(m.tt.U_illum),
      U_view_(m.tt.U_view), lights_(m.light_dirs), views_(m.view_dirs) {
  const TensorTextures& tt = m.tt;
  const Index texels = tt.texels();
  if (texels != Index(width_) * height_ * channels_)
    throw Error("synthesis: the model's texel count does not match its texture size");
  const Index rl = U_illum_.cols(), rv = U_view_.cols();
  if (tt.basis.dim(1) != rl || tt.basis.dim(2) != rv) throw Error("synthesis: the model's basis does not match its ranks");
  if (tt.texels_truncated()) {
    const Index rt = tt.U_texel.cols();
    core_ = Eigen::Map<const MatrixXf>(tt.basis.data(), rt, rl * rv);
    k_ = size_t(rt);
    rows_.resize(size_t(texels) * k_);
    Eigen::Map<Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(rows_.data(), texels, rt) = tt.U_texel;
    return;
  }
  k_ = size_t(rl * rv);
  rows_.resize(size_t(texels) * k_);
  // T(t, i, j) sits at t + texels (i + rl j): a transpose of the texels x k matrix, in blocks of
  // texels so every core writes its own rows.
  const Eigen::Map<const MatrixXf> T(tt.basis.data(), texels, rl * rv);
  constexpr Index kBlock = 4096;
  parallel_for(size_t((texels + kBlock - 1) / kBlock), 0, [&](size_t b) {
    const Index t0 = Index(b) * kBlock, n = std::min(kBlock, texels - t0);
    Eigen::Map<Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
        rows_.data() + size_t(t0) * k_, n, Index(k_)) = T.middleRows(t0, n);
  });
}

void TexelSynthesizer::coefficients(const Eigen::Vector3d& view_dir, const Eigen::Vector3d& light_dir, float* c,
                                    bool* clamped) const {
  const auto wl = lights_.weights(light_dir), wv = views_.weights(view_dir);
  if (clamped) *clamped = wl.clamped || wv.clamped;
  const Eigen::VectorXf l = blend_rows(U_illum_, wl), v = blend_rows(U_view_, wv);
  const Index rl = l.size(), rv = v.size();
  if (core_.size() == 0) {
    for (Index j = 0; j < rv; ++j)
      for (Index i = 0; i < rl; ++i) c[i + rl * j] = l(i) * v(j);
    return;
  }
  Eigen::VectorXf w(rl * rv);
  for (Index j = 0; j < rv; ++j) w.segment(rl * j, rl) = l * v(j);
  Eigen::Map<Eigen::VectorXf>(c, Index(k_)) = core_ * w;
}

}  // namespace btfkit::model
