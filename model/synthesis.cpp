#include "model/synthesis.hpp"

#include "core/error.hpp"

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
  // Contract the view mode first (T as a (rows * rl) x rv matrix), then the light mode.
  const Eigen::Map<const MatrixXf> by_view(T.data(), rows * rl, rv);
  const Eigen::VectorXf tv = by_view * v;
  const Eigen::Map<const MatrixXf> by_light(tv.data(), rows, rl);
  Image img(model_.width, model_.height, model_.channels);
  Eigen::Map<Eigen::VectorXf> out(img.pixels.data(), tt.texels());
  if (tt.texels_truncated())
    out = tt.U_texel * (by_light * l);
  else
    out = by_light * l;
  return img;
}

Image Synthesizer::render(const Eigen::Vector3d& view_dir, const Eigen::Vector3d& light_dir, bool* clamped) const {
  const auto wl = lights_.weights(light_dir), wv = views_.weights(view_dir);
  if (clamped) *clamped = wl.clamped || wv.clamped;
  return render(blend_rows(model_.tt.U_illum, wl), blend_rows(model_.tt.U_view, wv));
}

}  // namespace btfkit::model
