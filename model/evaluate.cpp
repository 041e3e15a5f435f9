#include "model/evaluate.hpp"

#include <algorithm>
#include <cmath>

#include "core/error.hpp"
#include "core/json_io.hpp"
#include "model/measured_values.hpp"
#include "model/pca.hpp"
#include "model/synthesis.hpp"
#include "model/tensortextures.hpp"

namespace btfkit::model {
namespace {

// Sums of squared differences over the valid values of one cell.
double squares(const float* a, const float* b, const std::vector<char>& valid) {
  double sq = 0;
  for (size_t t = 0; t < valid.size(); ++t)
    if (valid[t]) sq += double(a[t] - b[t]) * (a[t] - b[t]);
  return sq;
}

double rms(double sq, Index n) { return n > 0 ? std::sqrt(sq / double(n)) : NAN; }

const float* cell_of(const Tensor& D, Index light, Index view) { return D.data() + (light + D.dim(1) * view) * D.dim(0); }

Coverage coverage(Index measured, Index values) {
  return {measured, values > 0 ? 1.0 - double(measured) / double(values) : 0.0};
}

HeldOut held_out(const Model& m, const Tensor& D, const MeasuredValues& measured, size_t mode, int holdout, double peak) {
  HeldOut h;
  double sq = 0;
  Index n = 0, values = 0;
  for (const Index which : held_out_indices(D.dim(mode), holdout)) {
    h.slices.push_back(held_out_error(m, D, measured, mode, which));
    const HeldOutSlice& s = h.slices.back();
    if (s.coverage.measured_values > 0) sq += s.rmse * s.rmse * double(s.coverage.measured_values);
    n += s.coverage.measured_values;
    values += D.dim(0) * (mode == 1 ? D.dim(2) : D.dim(1));
  }
  h.rmse = h.slices.empty() ? NAN : rms(sq, n);
  h.psnr_db = psnr(h.rmse, peak);
  h.coverage = coverage(n, values);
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

HeldOutSlice held_out_error(const Model& m, const Tensor& D, const MeasuredValues& measured, size_t mode, Index which) {
  const Model part = held_out_model(m, D, mode, which);
  const Synthesizer s(part);
  double sq = 0;
  Index n = 0;
  bool clamped = false;
  std::vector<char> valid;
  const Index others = mode == 1 ? D.dim(2) : D.dim(1);
  for (Index o = 0; o < others; ++o) {
    const Index l = mode == 1 ? which : o, v = mode == 1 ? o : which;
    const Index count = measured.of_cell(size_t(l + D.dim(1) * v), valid);
    if (count == 0) continue;  // nothing measured to predict: the "truth" there is filled
    bool c = false;
    const Image img = s.render(m.view_dirs[size_t(v)], m.light_dirs[size_t(l)], &c);
    clamped |= c;
    sq += squares(img.pixels.data(), cell_of(D, l, v), valid);
    n += count;
  }
  HeldOutSlice slice;
  slice.index = which;
  slice.rmse = rms(sq, n);
  slice.clamped = clamped;
  slice.coverage = coverage(n, D.dim(0) * others);
  return slice;
}

Evaluation evaluate(const Model& m, const BtfData& data, const EvaluationOptions& options) {
  options.validate();
  const Tensor& D = data.D;
  if (D.modes() != 3 || D.dim(0) != m.tt.texels() || D.dim(1) != m.tt.U_illum.rows() || D.dim(2) != m.tt.U_view.rows())
    throw Error("eval: the model's shape does not match " + options.data_name + " (was it built from it?)");
  if (Index(data.present.size()) != D.dim(1) * D.dim(2))
    throw Error("eval: the presence grid of " + options.data_name + " does not match its data");
  const MeasuredValues measured(data);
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
  std::vector<char> valid;
  for (Index v = 0; v < D.dim(2); ++v)
    for (Index l = 0; l < D.dim(1); ++l) {
      const Index n = measured.of_cell(size_t(l + D.dim(1) * v), valid);
      if (n == 0) continue;  // no image, or every texel masked: filled values only
      const double a = squares(cell_of(tt, l, v), cell_of(D, l, v), valid);
      const double b = squares(cell_of(pr, l, v), cell_of(D, l, v), valid);
      sq_tt += a, sq_pca += b;
      e.per_image.push_back({l, v, rms(a, n), rms(b, n), n});
    }
  const double rmse_tt = rms(sq_tt, measured.measured()), rmse_pca = rms(sq_pca, measured.measured());
  e.tensortextures = {rmse_tt, psnr(rmse_tt, e.peak), storage, coverage(measured.measured(), measured.total())};
  e.pca = {rmse_pca, psnr(rmse_pca, e.peak), k * (D.dim(0) + e.images), k};
  // Leave one out: lights, then views, spread over the dome; rebuilt at the same ranks.
  e.held_out_lights = held_out(m, D, measured, 1, options.holdout, e.peak);
  e.held_out_views = held_out(m, D, measured, 2, options.holdout, e.peak);
  return e;
}

NovelEvaluation evaluate_novel(const Model& m, const BtfData& n, const std::string& name, double peak) {
  if (n.width != m.width || n.height != m.height || n.channels != m.channels)
    throw Error("eval: " + name + " has " + std::to_string(n.width) + "x" + std::to_string(n.height) + "x" +
                std::to_string(n.channels) + " textures, the model " + std::to_string(m.width) + "x" +
                std::to_string(m.height) + "x" + std::to_string(m.channels) + " (rectify both at the same texel density)");
  const Index lights = n.D.dim(1);
  if (Index(n.present.size()) != lights * n.D.dim(2))
    throw Error("eval: the presence grid of " + name + " does not match its data");
  const MeasuredValues measured(n);
  const Synthesizer s(m);
  NovelEvaluation out;
  out.input = name;
  double sq = 0, sq_nearest = 0;
  std::vector<char> valid;
  for (Index v = 0; v < n.D.dim(2); ++v)
    for (Index l = 0; l < lights; ++l) {
      const Index count = measured.of_cell(size_t(l + lights * v), valid);
      if (count == 0) continue;
      const float* truth = cell_of(n.D, l, v);
      const Eigen::Vector3d& vd = n.view_dirs[size_t(v)];
      const Eigen::Vector3d& ld = n.light_dirs[size_t(l)];
      bool c = false;
      const double r = squares(s.render(vd, ld, &c).pixels.data(), truth, valid);
      const double rn = squares(s.render(Eigen::VectorXf(m.tt.U_illum.row(nearest_direction(m.light_dirs, ld))),
                                         Eigen::VectorXf(m.tt.U_view.row(nearest_direction(m.view_dirs, vd))))
                                    .pixels.data(),
                                truth, valid);
      sq += r, sq_nearest += rn;
      ++out.images, out.clamped += c;
      out.per_image.push_back({l, v, ld, vd, rms(r, count), rms(rn, count), c, count});
    }
  if (out.images == 0) throw Error("eval: " + name + " has no images");
  out.rmse = rms(sq, measured.measured());
  out.nearest_rmse = rms(sq_nearest, measured.measured());
  out.coverage = coverage(measured.measured(), measured.total());
  out.psnr_db = psnr(out.rmse, peak);
  out.nearest_psnr_db = psnr(out.nearest_rmse, peak);
  return out;
}

nlohmann::json to_json(const NovelEvaluation& n) {
  nlohmann::json rows = nlohmann::json::array();
  for (const NovelImage& r : n.per_image)
    rows.push_back({{"light", r.light}, {"view", r.view}, {"light_dir", json_vec3(r.light_dir)}, {"view_dir", json_vec3(r.view_dir)},
                    {"rmse", r.rmse}, {"nearest_rmse", r.nearest_rmse}, {"clamped", r.clamped},
                    {"measured_values", r.measured_values}});
  return {{"input", n.input}, {"images", n.images}, {"clamped", n.clamped}, {"rmse", n.rmse}, {"psnr_db", n.psnr_db},
          {"nearest_rmse", n.nearest_rmse}, {"nearest_psnr_db", n.nearest_psnr_db},
          {"measured_values", n.coverage.measured_values}, {"filled_fraction", n.coverage.filled_fraction},
          {"per_image", rows}};
}

nlohmann::json to_json(const Evaluation& e, const EvaluationSources& sources) {
  nlohmann::json rows = nlohmann::json::array();
  for (const ImageScore& r : e.per_image)
    rows.push_back({{"light", r.light}, {"view", r.view}, {"tensortextures_rmse", r.tensortextures_rmse}, {"pca_rmse", r.pca_rmse},
                    {"measured_values", r.measured_values}});
  auto slices = [](const HeldOut& h, const char* key) {
    nlohmann::json list = nlohmann::json::array();
    for (const HeldOutSlice& s : h.slices)
      list.push_back({{key, s.index}, {"rmse", s.rmse}, {"clamped", s.clamped},
                      {"measured_values", s.coverage.measured_values}, {"filled_fraction", s.coverage.filled_fraction}});
    return list;
  };
  nlohmann::json j = {
      {"model", sources.model}, {"input", sources.input}, {"images", e.images}, {"directions", sources.directions},
      {"units", e.units}, {"psnr_peak", e.peak},
      {"tensortextures", {{"rmse", e.tensortextures.rmse}, {"psnr_db", e.tensortextures.psnr_db},
                          {"storage_floats", e.tensortextures.storage_floats},
                          {"measured_values", e.tensortextures.coverage.measured_values},
                          {"filled_fraction", e.tensortextures.coverage.filled_fraction}}},
      {"pca", {{"rmse", e.pca.rmse}, {"psnr_db", e.pca.psnr_db}, {"components", e.pca.components},
               {"storage_floats", e.pca.storage_floats}}},
      {"held_out_lights", {{"rmse", e.held_out_lights.rmse}, {"psnr_db", e.held_out_lights.psnr_db},
                           {"measured_values", e.held_out_lights.coverage.measured_values},
                           {"filled_fraction", e.held_out_lights.coverage.filled_fraction},
                           {"lights", slices(e.held_out_lights, "light")}}},
      {"held_out_views", {{"rmse", e.held_out_views.rmse}, {"psnr_db", e.held_out_views.psnr_db},
                          {"measured_values", e.held_out_views.coverage.measured_values},
                          {"filled_fraction", e.held_out_views.coverage.filled_fraction},
                          {"views", slices(e.held_out_views, "view")}}},
      {"per_image", rows}};
  if (e.novel) j["novel_directions"] = to_json(*e.novel);
  return j;
}

}  // namespace btfkit::model
