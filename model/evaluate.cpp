#include "model/evaluate.hpp"

#include <algorithm>
#include <cmath>

#include "core/error.hpp"
#include "core/json_io.hpp"
#include "model/pca.hpp"
#include "model/synthesis.hpp"
#include "model/tensortextures.hpp"

namespace btfkit::model {
namespace {

double rmse_slice(const Tensor& a, const Tensor& b, Index light, Index view) {
  const Index T = a.dim(0);
  const float* pa = a.data() + (light + a.dim(1) * view) * T;
  const float* pb = b.data() + (light + b.dim(1) * view) * T;
  double sq = 0;
  for (Index t = 0; t < T; ++t) sq += double(pa[t] - pb[t]) * (pa[t] - pb[t]);
  return std::sqrt(sq / double(T));
}

double rmse_image(const Image& img, const float* truth) {
  double sq = 0;
  for (size_t t = 0; t < img.pixels.size(); ++t) sq += double(img.pixels[t] - truth[t]) * (img.pixels[t] - truth[t]);
  return std::sqrt(sq / double(img.pixels.size()));
}

HeldOut held_out(const Model& m, const Tensor& D, size_t mode, int holdout, double peak) {
  HeldOut h;
  double sq = 0;
  for (const Index which : held_out_indices(D.dim(mode), holdout)) {
    h.slices.push_back(held_out_error(m, D, mode, which));
    sq += h.slices.back().rmse * h.slices.back().rmse;
  }
  const int count = int(h.slices.size());
  h.rmse = count > 0 ? std::sqrt(sq / count) : NAN;
  h.psnr_db = psnr(h.rmse, peak);
  return h;
}

}  // namespace

void EvaluationOptions::validate() const {
  if (holdout < 0) throw Error("eval: the lights and views to hold out must be at least 0, not " + std::to_string(holdout));
}

double peak_of(const BtfData& data) {
  if (data.units != "value_per_us") return 1;
  float peak = 0;
  for (Index k = 0; k < data.D.size(); ++k) peak = std::max(peak, data.D.data()[k]);
  return peak > 0 ? peak : 1;
}

double psnr(double rmse, double peak) { return rmse > 0 ? 20 * std::log10(peak / rmse) : INFINITY; }

Index nearest_direction(const std::vector<Eigen::Vector3d>& dirs, const Eigen::Vector3d& d) {
  if (dirs.empty()) throw Error("nearest direction: there are no directions");
  Index best = 0;
  for (size_t i = 1; i < dirs.size(); ++i)
    if (dirs[i].dot(d) > dirs[size_t(best)].dot(d)) best = Index(i);
  return best;
}

std::vector<Index> held_out_indices(Index n, int holdout) {
  const int count = std::min<int>(holdout, int(n) - 3);
  std::vector<Index> out;
  for (int h = 0; h < count; ++h) out.push_back((h * n) / count + n / (2 * count));
  return out;
}

Tensor drop_slice(const Tensor& D, size_t mode, Index which) {
  std::vector<Index> shape = D.shape();
  --shape[mode];
  Tensor out(shape);
  const Index T = D.dim(0);
  Index k = 0;
  for (Index v = 0; v < D.dim(2); ++v)
    for (Index l = 0; l < D.dim(1); ++l) {
      if ((mode == 1 && l == which) || (mode == 2 && v == which)) continue;
      std::copy(D.data() + (l + D.dim(1) * v) * T, D.data() + (l + D.dim(1) * v + 1) * T, out.data() + k * T);
      ++k;
    }
  return out;
}

Model held_out_model(const Model& m, const Tensor& D, size_t mode, Index which) {
  DecompositionOptions d;
  d.illum_rank = std::min<Index>(m.tt.U_illum.cols(), D.dim(1) - (mode == 1));
  d.view_rank = std::min<Index>(m.tt.U_view.cols(), D.dim(2) - (mode == 2));
  d.texel_rank = m.tt.texels_truncated() ? m.tt.U_texel.cols() : 0;
  Model part;
  part.tt = decompose(drop_slice(D, mode, which), d);
  part.width = m.width, part.height = m.height, part.channels = m.channels;
  for (Index l = 0; l < D.dim(1); ++l)
    if (mode != 1 || l != which) part.light_dirs.push_back(m.light_dirs[size_t(l)]);
  for (Index v = 0; v < D.dim(2); ++v)
    if (mode != 2 || v != which) part.view_dirs.push_back(m.view_dirs[size_t(v)]);
  return part;
}

HeldOutSlice held_out_error(const Model& m, const Tensor& D, size_t mode, Index which) {
  const Model part = held_out_model(m, D, mode, which);
  const Synthesizer s(part);
  double sq = 0;
  bool clamped = false;
  const Index others = mode == 1 ? D.dim(2) : D.dim(1);
  for (Index o = 0; o < others; ++o) {
    const Index l = mode == 1 ? which : o, v = mode == 1 ? o : which;
    bool c = false;
    const Image img = s.render(m.view_dirs[size_t(v)], m.light_dirs[size_t(l)], &c);
    clamped |= c;
    const float* truth = D.data() + (l + D.dim(1) * v) * D.dim(0);
    for (Index t = 0; t < D.dim(0); ++t) sq += double(img.pixels[size_t(t)] - truth[t]) * (img.pixels[size_t(t)] - truth[t]);
  }
  return {which, std::sqrt(sq / double(D.dim(0) * others)), clamped};
}

Evaluation evaluate(const Model& m, const BtfData& data, const EvaluationOptions& options) {
  options.validate();
  const Tensor& D = data.D;
  if (D.modes() != 3 || D.dim(0) != m.tt.texels() || D.dim(1) != m.tt.U_illum.rows() || D.dim(2) != m.tt.U_view.rows())
    throw Error("eval: the model's shape does not match " + options.data_name + " (was it built from it?)");
  if (Index(data.present.size()) != D.dim(1) * D.dim(2))
    throw Error("eval: the presence grid of " + options.data_name + " does not match its data");
  Evaluation e;
  e.peak = peak_of(data);
  e.units = data.units;
  const Tensor tt = reconstruct(m.tt);
  const Index storage = m.tt.storage_floats();
  e.images = D.dim(1) * D.dim(2);
  const Index k = pca_components_for_storage(D.dim(0), e.images, storage);
  const PcaModel pca = fit_pca(D, k);
  const Tensor pr = reconstruct(pca, D.shape());
  double sq_tt = 0, sq_pca = 0;
  Index sampled = 0;  // cells with an image: the others hold filled values, not data
  for (Index v = 0; v < D.dim(2); ++v)
    for (Index l = 0; l < D.dim(1); ++l) {
      if (!data.present[size_t(l + D.dim(1) * v)]) continue;
      ++sampled;
      const double a = rmse_slice(tt, D, l, v), b = rmse_slice(pr, D, l, v);
      sq_tt += a * a, sq_pca += b * b;
      e.per_image.push_back({l, v, a, b});
    }
  const double rmse_tt = std::sqrt(sq_tt / double(sampled)), rmse_pca = std::sqrt(sq_pca / double(sampled));
  e.tensortextures = {rmse_tt, psnr(rmse_tt, e.peak), storage};
  e.pca = {rmse_pca, psnr(rmse_pca, e.peak), k * (D.dim(0) + e.images), k};
  // Leave one out: lights, then views, spread over the dome; rebuilt at the same ranks.
  e.held_out_lights = held_out(m, D, 1, options.holdout, e.peak);
  e.held_out_views = held_out(m, D, 2, options.holdout, e.peak);
  return e;
}

NovelEvaluation evaluate_novel(const Model& m, const BtfData& n, const std::string& name, double peak) {
  if (n.width != m.width || n.height != m.height || n.channels != m.channels)
    throw Error("eval: " + name + " has " + std::to_string(n.width) + "x" + std::to_string(n.height) + "x" +
                std::to_string(n.channels) + " textures, the model " + std::to_string(m.width) + "x" +
                std::to_string(m.height) + "x" + std::to_string(m.channels) + " (rectify both at the same texel density)");
  const Index lights = n.D.dim(1), T = n.D.dim(0);
  if (Index(n.present.size()) != lights * n.D.dim(2))
    throw Error("eval: the presence grid of " + name + " does not match its data");
  const Synthesizer s(m);
  NovelEvaluation out;
  out.input = name;
  double sq = 0, sq_nearest = 0;
  for (Index v = 0; v < n.D.dim(2); ++v)
    for (Index l = 0; l < lights; ++l) {
      if (!n.present[size_t(l + lights * v)]) continue;
      const float* truth = n.D.data() + (l + lights * v) * T;
      const Eigen::Vector3d& vd = n.view_dirs[size_t(v)];
      const Eigen::Vector3d& ld = n.light_dirs[size_t(l)];
      bool c = false;
      const double r = rmse_image(s.render(vd, ld, &c), truth);
      const double rn = rmse_image(s.render(Eigen::VectorXf(m.tt.U_illum.row(nearest_direction(m.light_dirs, ld))),
                                            Eigen::VectorXf(m.tt.U_view.row(nearest_direction(m.view_dirs, vd)))),
                                   truth);
      sq += r * r, sq_nearest += rn * rn;
      ++out.images, out.clamped += c;
      out.per_image.push_back({l, v, ld, vd, r, rn, c});
    }
  if (out.images == 0) throw Error("eval: " + name + " has no images");
  out.rmse = std::sqrt(sq / double(out.images));
  out.nearest_rmse = std::sqrt(sq_nearest / double(out.images));
  out.psnr_db = psnr(out.rmse, peak);
  out.nearest_psnr_db = psnr(out.nearest_rmse, peak);
  return out;
}

nlohmann::json to_json(const NovelEvaluation& n) {
  nlohmann::json rows = nlohmann::json::array();
  for (const NovelImage& r : n.per_image)
    rows.push_back({{"light", r.light}, {"view", r.view}, {"light_dir", json_vec3(r.light_dir)}, {"view_dir", json_vec3(r.view_dir)},
                    {"rmse", r.rmse}, {"nearest_rmse", r.nearest_rmse}, {"clamped", r.clamped}});
  return {{"input", n.input}, {"images", n.images}, {"clamped", n.clamped}, {"rmse", n.rmse}, {"psnr_db", n.psnr_db},
          {"nearest_rmse", n.nearest_rmse}, {"nearest_psnr_db", n.nearest_psnr_db}, {"per_image", rows}};
}

nlohmann::json to_json(const Evaluation& e, const EvaluationSources& sources) {
  nlohmann::json rows = nlohmann::json::array();
  for (const ImageScore& r : e.per_image)
    rows.push_back({{"light", r.light}, {"view", r.view}, {"tensortextures_rmse", r.tensortextures_rmse}, {"pca_rmse", r.pca_rmse}});
  auto slices = [](const HeldOut& h, const char* key) {
    nlohmann::json list = nlohmann::json::array();
    for (const HeldOutSlice& s : h.slices) list.push_back({{key, s.index}, {"rmse", s.rmse}, {"clamped", s.clamped}});
    return list;
  };
  nlohmann::json j = {
      {"model", sources.model}, {"input", sources.input}, {"images", e.images}, {"directions", sources.directions},
      {"units", e.units}, {"psnr_peak", e.peak},
      {"tensortextures", {{"rmse", e.tensortextures.rmse}, {"psnr_db", e.tensortextures.psnr_db},
                          {"storage_floats", e.tensortextures.storage_floats}}},
      {"pca", {{"rmse", e.pca.rmse}, {"psnr_db", e.pca.psnr_db}, {"components", e.pca.components},
               {"storage_floats", e.pca.storage_floats}}},
      {"held_out_lights", {{"rmse", e.held_out_lights.rmse}, {"psnr_db", e.held_out_lights.psnr_db},
                           {"lights", slices(e.held_out_lights, "light")}}},
      {"held_out_views", {{"rmse", e.held_out_views.rmse}, {"psnr_db", e.held_out_views.psnr_db},
                          {"views", slices(e.held_out_views, "view")}}},
      {"per_image", rows}};
  if (e.novel) j["novel_directions"] = to_json(*e.novel);
  return j;
}

}  // namespace btfkit::model
