// btfkit eval: how well a model reproduces its data, against PCA at the same storage, and how well
// it predicts directions it was not built from.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>

#include <nlohmann/json.hpp>

#include "cli/btf_input.hpp"
#include "cli/commands.hpp"
#include "cli/common_options.hpp"
#include "core/error.hpp"
#include "core/json_io.hpp"
#include "model/model_file.hpp"
#include "model/pca.hpp"
#include "model/synthesis.hpp"

namespace btfkit::cli {
namespace {

using model::Index;

double rmse_slice(const model::Tensor& a, const model::Tensor& b, Index light, Index view) {
  const Index T = a.dim(0);
  const float* pa = a.data() + (light + a.dim(1) * view) * T;
  const float* pb = b.data() + (light + b.dim(1) * view) * T;
  double sq = 0;
  for (Index t = 0; t < T; ++t) sq += double(pa[t] - pb[t]) * (pa[t] - pb[t]);
  return std::sqrt(sq / double(T));
}

// PSNR against a peak: 1 for values of full scale and for reflectance (a white diffuser); for
// radiance per microsecond (merged brackets), which has no full scale, the data's largest value.
double peak_of(const model::BtfData& data) {
  if (data.units != "value_per_us") return 1;
  float peak = 0;
  for (Index k = 0; k < data.D.size(); ++k) peak = std::max(peak, data.D.data()[k]);
  return peak > 0 ? peak : 1;
}

double psnr(double rmse, double peak) { return rmse > 0 ? 20 * std::log10(peak / rmse) : INFINITY; }

// The data without one slice of mode 1 (a light) or 2 (a view).
model::Tensor drop_slice(const model::Tensor& D, size_t mode, Index which) {
  std::vector<Index> shape = D.shape();
  --shape[mode];
  model::Tensor out(shape);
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

// Leave one light (mode 1) or view (mode 2) out, rebuild at the same ranks, predict it for every
// image of the other mode by interpolation. Returns the RMSE and whether any direction clamped.
std::pair<double, bool> held_out_error(const model::Model& m, const model::Tensor& D, size_t mode, Index which) {
  model::DecompositionOptions d;
  d.illum_rank = std::min<Index>(m.tt.U_illum.cols(), D.dim(1) - (mode == 1));
  d.view_rank = std::min<Index>(m.tt.U_view.cols(), D.dim(2) - (mode == 2));
  d.texel_rank = m.tt.texels_truncated() ? m.tt.U_texel.cols() : 0;
  model::Model part;
  part.tt = model::decompose(drop_slice(D, mode, which), d);
  part.width = m.width, part.height = m.height, part.channels = m.channels;
  for (Index l = 0; l < D.dim(1); ++l)
    if (mode != 1 || l != which) part.light_dirs.push_back(m.light_dirs[size_t(l)]);
  for (Index v = 0; v < D.dim(2); ++v)
    if (mode != 2 || v != which) part.view_dirs.push_back(m.view_dirs[size_t(v)]);
  const model::Synthesizer s(part);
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
  return {std::sqrt(sq / double(D.dim(0) * others)), clamped};
}

Index nearest(const std::vector<Eigen::Vector3d>& dirs, const Eigen::Vector3d& d) {
  Index best = 0;
  for (size_t i = 1; i < dirs.size(); ++i)
    if (dirs[i].dot(d) > dirs[size_t(best)].dot(d)) best = Index(i);
  return best;
}

double rmse_image(const Image& img, const float* truth) {
  double sq = 0;
  for (size_t t = 0; t < img.pixels.size(); ++t) sq += double(img.pixels[t] - truth[t]) * (img.pixels[t] - truth[t]);
  return std::sqrt(sq / double(img.pixels.size()));
}

// Every image of a second capture of the material, at directions the model was not built from:
// predicted by interpolation, and, for comparison, by the nearest sampled light and view.
nlohmann::json novel_directions(const model::Model& m, const model::BtfData& n, const std::string& name,
                                double peak) {
  if (n.width != m.width || n.height != m.height || n.channels != m.channels)
    throw Error("eval: " + name + " has " + std::to_string(n.width) + "x" + std::to_string(n.height) + "x" +
                std::to_string(n.channels) + " textures, the model " + std::to_string(m.width) + "x" +
                std::to_string(m.height) + "x" + std::to_string(m.channels) + " (rectify both at the same texel density)");
  const model::Synthesizer s(m);
  const Index lights = n.D.dim(1), T = n.D.dim(0);
  double sq = 0, sq_nearest = 0;
  long images = 0, clamped = 0;
  nlohmann::json rows = nlohmann::json::array();
  for (Index v = 0; v < n.D.dim(2); ++v)
    for (Index l = 0; l < lights; ++l) {
      if (!n.present[size_t(l + lights * v)]) continue;
      const float* truth = n.D.data() + (l + lights * v) * T;
      const Eigen::Vector3d& vd = n.view_dirs[size_t(v)];
      const Eigen::Vector3d& ld = n.light_dirs[size_t(l)];
      bool c = false;
      const double r = rmse_image(s.render(vd, ld, &c), truth);
      const double rn = rmse_image(s.render(Eigen::VectorXf(m.tt.U_illum.row(nearest(m.light_dirs, ld))),
                                            Eigen::VectorXf(m.tt.U_view.row(nearest(m.view_dirs, vd)))), truth);
      sq += r * r, sq_nearest += rn * rn;
      ++images, clamped += c;
      rows.push_back({{"light", l}, {"view", v}, {"light_dir", json_vec3(ld)}, {"view_dir", json_vec3(vd)},
                      {"rmse", r}, {"nearest_rmse", rn}, {"clamped", c}});
    }
  if (images == 0) throw Error("eval: " + name + " has no images");
  const double rmse = std::sqrt(sq / double(images)), rmse_nearest = std::sqrt(sq_nearest / double(images));
  return {{"input", name}, {"images", images}, {"clamped", clamped}, {"rmse", rmse}, {"psnr_db", psnr(rmse, peak)},
          {"nearest_rmse", rmse_nearest}, {"nearest_psnr_db", psnr(rmse_nearest, peak)}, {"per_image", rows}};
}

}  // namespace

Command add_eval_command(CLI::App& app) {
  struct Options {
    std::string model, input, novel, directions = "measured";
    int holdout = 4, threads = 0;
    bool json = false, per_image = false, allow_incomplete = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* sub = app.add_subcommand("eval", "Evaluate a model: error per image, PCA at matched storage, held-out directions");
  sub->add_option("MODEL", o->model, "Model file (.btfm)")->required()->check(CLI::ExistingFile);
  sub->add_option("INPUT", o->input, "The rectified set, Bonn folder, Bonn .zip or UBO2014 .btf it was built from")->required();
  sub->add_option("--holdout", o->holdout, "Lights and views to leave out, one at a time, for the interpolation test (default 4 each)")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--novel", o->novel,
                  "A second capture of the material at other directions (rectified set, Bonn folder/zip or .btf): "
                  "predict each of its images from the model")
      ->check(CLI::ExistingPath);
  sub->add_option("--directions", o->directions,
                  "Rectified sets (INPUT and --novel): view directions measured (default; per view, the mean of its "
                  "photos' measured directions) or nominal (the session's)")
      ->check(CLI::IsMember({"measured", "nominal"}));
  sub->add_flag("--per-image", o->per_image, "Print every image's row, not only the summary");
  sub->add_flag("--allow-incomplete", o->allow_incomplete,
                "Evaluate on rectified sets whose rectification stopped early (refused otherwise)");
  add_threads_option(sub, o->threads, "Decode threads");
  sub->add_flag("--json", o->json, "Machine-readable results on stdout");
  return {sub, [o] {
            const model::Model m = model::load_model(o->model);
            std::string kind;
            BtfInputOptions in;
            in.threads = o->threads;
            // Bonn images are decoded as the model was built from them.
            try {
              in.transfer = parse_transfer(json_field_or<std::string>(m.metadata, "transfer", "auto", "metadata"));
            } catch (const std::exception& e) {
              throw FileError(o->model, e.what());
            }
            in.directions = rectify::parse_direction_source(o->directions);
            in.allow_incomplete = o->allow_incomplete;
            const model::BtfData data = load_btf_input(o->input, in, kind);
            const model::Tensor& D = data.D;
            const double peak = peak_of(data);
            if (D.dim(0) != m.tt.texels() || D.dim(1) != m.tt.U_illum.rows() || D.dim(2) != m.tt.U_view.rows())
              throw Error("eval: the model's shape does not match " + o->input + " (was it built from it?)");
            const model::Tensor tt = model::reconstruct(m.tt);
            const Index storage = m.tt.storage_floats();
            const Index images = D.dim(1) * D.dim(2);
            const Index k = model::pca_components_for_storage(D.dim(0), images, storage);
            const model::PcaModel pca = model::fit_pca(D, k);
            const model::Tensor pr = model::reconstruct(pca, D.shape());
            nlohmann::json rows = nlohmann::json::array();
            double sq_tt = 0, sq_pca = 0;
            Index sampled = 0;  // cells with an image: the others hold filled values, not data
            for (Index v = 0; v < D.dim(2); ++v)
              for (Index l = 0; l < D.dim(1); ++l) {
                if (!data.present[size_t(l + D.dim(1) * v)]) continue;
                ++sampled;
                const double a = rmse_slice(tt, D, l, v), b = rmse_slice(pr, D, l, v);
                sq_tt += a * a, sq_pca += b * b;
                rows.push_back({{"light", l}, {"view", v}, {"tensortextures_rmse", a}, {"pca_rmse", b}});
              }
            const double rmse_tt = std::sqrt(sq_tt / double(sampled)), rmse_pca = std::sqrt(sq_pca / double(sampled));
            // Leave one out: lights, then views, spread over the dome; rebuilt at the same ranks.
            auto held_out = [&](size_t mode, nlohmann::json& list) {
              const Index n = D.dim(mode);
              const int count = std::min<int>(o->holdout, int(n) - 3);
              double sq = 0;
              for (int h = 0; h < count; ++h) {
                const Index which = (h * n) / count + n / (2 * count);
                const auto [r, clamped] = held_out_error(m, D, mode, which);
                sq += r * r;
                list.push_back({{mode == 1 ? "light" : "view", which}, {"rmse", r}, {"clamped", clamped}});
              }
              return count > 0 ? std::sqrt(sq / count) : NAN;
            };
            nlohmann::json held_lights = nlohmann::json::array(), held_views = nlohmann::json::array();
            const double rmse_held = held_out(1, held_lights), rmse_held_views = held_out(2, held_views);
            nlohmann::json novel;
            if (!o->novel.empty()) {
              std::string novel_kind;
              novel = novel_directions(m, load_btf_input(o->novel, in, novel_kind), o->novel, peak);
            }
            if (o->json) {
              nlohmann::json j = {{"model", o->model}, {"input", o->input}, {"images", images}, {"directions", o->directions},
                                  {"units", data.units}, {"psnr_peak", peak},
                                  {"tensortextures", {{"rmse", rmse_tt}, {"psnr_db", psnr(rmse_tt, peak)}, {"storage_floats", storage}}},
                                  {"pca", {{"rmse", rmse_pca}, {"psnr_db", psnr(rmse_pca, peak)}, {"components", k},
                                           {"storage_floats", k * (D.dim(0) + images)}}},
                                  {"held_out_lights", {{"rmse", rmse_held}, {"psnr_db", psnr(rmse_held, peak)}, {"lights", held_lights}}},
                                  {"held_out_views", {{"rmse", rmse_held_views}, {"psnr_db", psnr(rmse_held_views, peak)}, {"views", held_views}}},
                                  {"per_image", rows}};
              if (!novel.is_null()) j["novel_directions"] = novel;
              std::printf("%s\n", j.dump(2).c_str());
              return 0;
            }
            std::printf("btfkit eval: %s on %s (%ld images; RMSE in the data's units, %s; PSNR against %g)\n",
                        o->model.c_str(), o->input.c_str(), long(images), data.units.c_str(), peak);
            if (!o->novel.empty()) std::printf("  view directions of --novel: %s\n", o->directions.c_str());
            if (o->per_image) {
              std::printf("  %-6s %-6s %-14s %-14s\n", "light", "view", "TT RMSE", "PCA RMSE");
              for (const auto& r : rows)
                std::printf("  %-6ld %-6ld %-14.5g %-14.5g\n", r["light"].get<long>(), r["view"].get<long>(),
                            r["tensortextures_rmse"].get<double>(), r["pca_rmse"].get<double>());
            }
            std::printf("  %-34s %-12s %-10s %s\n", "", "RMSE", "PSNR", "storage (floats)");
            std::printf("  %-34s %-12.5g %-10.2f %ld\n", "TensorTextures, sampled images", rmse_tt, psnr(rmse_tt, peak), long(storage));
            std::printf("  %-34s %-12.5g %-10.2f %ld (%ld components)\n", "PCA at matched storage", rmse_pca, psnr(rmse_pca, peak),
                        long(k * (D.dim(0) + images)), long(k));
            if (!held_lights.empty())
              std::printf("  %-34s %-12.5g %-10.2f (%zu lights left out, one at a time)\n", "TensorTextures, held-out lights",
                          rmse_held, psnr(rmse_held, peak), held_lights.size());
            if (!held_views.empty())
              std::printf("  %-34s %-12.5g %-10.2f (%zu views left out, one at a time)\n", "TensorTextures, held-out views",
                          rmse_held_views, psnr(rmse_held_views, peak), held_views.size());
            if (!novel.is_null()) {
              const long n = novel["images"], c = novel["clamped"];
              std::printf("  %-34s %-12.5g %-10.2f (%ld images of %s", "TensorTextures, new directions",
                          novel["rmse"].get<double>(), novel["psnr_db"].get<double>(), n, o->novel.c_str());
              if (c) std::printf(", %ld outside the sampled directions", c);
              std::printf(")\n  %-34s %-12.5g %-10.2f (for comparison)\n", "  nearest sampled pair instead",
                          novel["nearest_rmse"].get<double>(), novel["nearest_psnr_db"].get<double>());
            }
            return 0;
          }};
}

}  // namespace btfkit::cli
