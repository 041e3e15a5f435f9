#include "render/report.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <ctime>

#include <nlohmann/json.hpp>

#include "core/atomic_file.hpp"
#include "core/error.hpp"
#include "core/output_paths.hpp"
#include "core/session.hpp"
#include "model/pca.hpp"
#include "render/report_parts.hpp"
#include "render/svg_plot.hpp"

namespace btfkit::render {

using namespace report_detail;

void ReportOptions::validate() const {
  if (frame_thumbnail_px < 8 || texture_thumbnail_px < 8 || comparison_px < 8 || frame_thumbnail_px > 1024 ||
      texture_thumbnail_px > 1024 || comparison_px > 2048)
    throw Error("report: thumbnail sizes must be 8 to 1024 pixels (comparisons to 2048)");
  if (max_sheet_views < 1 || max_sheet_lights < 1 || max_sheet_views > 200 || max_sheet_lights > 400)
    throw Error("report: contact sheets must have 1 to 200 rows and 1 to 400 columns");
  if (comparisons < 0 || comparisons > 64) throw Error("report: comparisons must be 0 to 64");
  evaluation.validate();
}

namespace {

// RMSE over the cells that had an image (the others are filled, not data).
double rmse_present(const model::Tensor& R, const model::BtfData& d) {
  const model::Index T = d.D.dim(0), cells = d.D.dim(1) * d.D.dim(2);
  double sq = 0;
  long n = 0;
  for (model::Index k = 0; k < cells; ++k) {
    if (!d.present[size_t(k)]) continue;
    const float *a = R.data() + k * T, *b = d.D.data() + k * T;
    for (model::Index t = 0; t < T; ++t) sq += double(a[t] - b[t]) * (a[t] - b[t]);
    n += T;
  }
  return n ? std::sqrt(sq / double(n)) : NAN;
}

std::string spectra_plot(const Context& c, const model::Model& m) {
  auto series = [](const std::vector<double>& s, const std::string& name) {
    PlotSeries p{name, {}, {}, "", true, true};
    for (size_t i = 0; i < s.size(); ++i) p.x.push_back(double(i + 1)), p.y.push_back(s[0] > 0 ? s[i] / s[0] : NAN);
    return p;
  };
  PlotOptions po;
  po.title = "Singular values of the illumination and view modes";
  po.x_label = "component";
  po.y_label = "singular value / the first";
  po.log_y = true;
  return c.write("plots/spectra.svg", svg_plot({series(m.tt.illum_singular_values, "illumination (lights)"),
                                                series(m.tt.view_singular_values, "view (cameras)")},
                                               po));
}

struct StoragePoint {
  double storage, tt_rmse, pca_rmse;
  model::Index rl, rv, k;
};

std::vector<StoragePoint> error_against_storage(const model::Model& m, const model::BtfData& d) {
  const model::Index L = d.D.dim(1), V = d.D.dim(2), T = d.D.dim(0);
  const double ratio = double(m.tt.U_view.cols()) / double(m.tt.U_illum.cols());
  std::vector<model::Index> ladder;
  for (model::Index r : {1, 2, 3, 4, 6, 8, 12, 16, 24, 32, 48, 64})
    if (r <= L) ladder.push_back(r);
  if (std::find(ladder.begin(), ladder.end(), m.tt.U_illum.cols()) == ladder.end()) ladder.push_back(m.tt.U_illum.cols());
  std::sort(ladder.begin(), ladder.end());
  std::vector<StoragePoint> out;
  for (const model::Index rl : ladder) {
    const model::Index rv = rl == m.tt.U_illum.cols() ? m.tt.U_view.cols()
                                                      : std::clamp<model::Index>(std::lround(double(rl) * ratio), 1, V);
    model::DecompositionOptions o;
    o.illum_rank = rl, o.view_rank = rv;
    const model::TensorTextures tt = model::decompose(d.D, o);
    const model::Index storage = tt.storage_floats();
    if (storage >= d.D.size()) break;  // no smaller than the data: nothing to compare
    const model::Index k = model::pca_components_for_storage(T, L * V, storage);
    const double pca = k > 0 ? rmse_present(model::reconstruct(model::fit_pca(d.D, k), d.D.shape()), d) : NAN;
    out.push_back({double(storage), rmse_present(model::reconstruct(tt), d), pca, rl, rv, k});
  }
  return out;
}

std::string storage_plot(const Context& c, const std::vector<StoragePoint>& pts, const model::Model& m) {
  PlotSeries tt{"TensorTextures", {}, {}, "", true, true}, pca{"PCA, same storage", {}, {}, "", true, true};
  for (const auto& p : pts) {
    tt.x.push_back(p.storage), tt.y.push_back(p.tt_rmse);
    pca.x.push_back(p.storage), pca.y.push_back(p.pca_rmse);
  }
  PlotSeries here{"this model", {double(m.tt.storage_floats())}, {NAN}, "#d62728", false, true};
  for (const auto& p : pts)
    if (p.rl == m.tt.U_illum.cols() && p.rv == m.tt.U_view.cols()) here.y[0] = p.tt_rmse;
  PlotOptions po;
  po.title = "Error against storage";
  po.x_label = "storage (floats)";
  po.y_label = "RMSE over the measured images";
  po.log_x = po.log_y = true;
  po.legend = PlotOptions::Corner::LowerLeft;
  return c.write("plots/error_vs_storage.svg", svg_plot({tt, pca, here}, po));
}

std::string fmt(const char* format, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

std::string summary_words(const ReportInputs& in, const model::Evaluation& e) {
  const model::Model& m = *in.model;
  const model::BtfData& d = *in.data;
  const double data_floats = double(d.D.size());
  std::string h = "<p class=\"summary\">The model was built from <b>" + std::to_string(d.D.dim(1)) + " lights × " +
                  std::to_string(d.D.dim(2)) + " views</b> of a " + std::to_string(d.width) + " × " +
                  std::to_string(d.height) + " texture (" + std::to_string(d.D.dim(1) * d.D.dim(2) - d.missing_images) +
                  " images";
  if (d.missing_images) h += "; " + std::to_string(d.missing_images) + " cells had no usable image and were filled";
  h += "). It keeps <b>" + std::to_string(m.tt.U_illum.cols()) + " illumination and " + std::to_string(m.tt.U_view.cols()) +
       " view components</b>, " + fmt("%.1f", 100.0 * double(m.tt.storage_floats()) / data_floats) +
       "% of the data's size. ";
  // What a value of 1 is, in the data's units (BtfData::units; PSNR's peak: model/evaluate).
  const std::string scale = e.units == "reflectance"    ? "values are reflectance, 1 is a white diffuser"
                            : e.units == "value_per_us" ? "values are radiance per microsecond; PSNR is against the largest"
                                                        : "1 is the camera's full scale";
  h += "It reproduces the measured images with an RMS error of <b>" + fmt("%.4g", e.tensortextures.rmse) + "</b> (" +
       fmt("%.1f", e.tensortextures.psnr_db) + " dB PSNR; " + scale + "; a higher PSNR is better); PCA with the " +
       "same storage reaches " + fmt("%.4g", e.pca.rmse) + " (" + fmt("%.1f", e.pca.psnr_db) + " dB). ";
  if (!e.held_out_lights.slices.empty())
    h += "Leaving one light out at a time and predicting it from the others gives " + fmt("%.4g", e.held_out_lights.rmse) +
         " (" + fmt("%.1f", e.held_out_lights.psnr_db) + " dB): the price of interpolating between the dome's LEDs. ";
  if (e.novel)
    h += "At <b>" + std::to_string(e.novel->images) + " new directions</b> of a second capture the prediction's error is <b>" +
         fmt("%.4g", e.novel->rmse) + "</b> (" + fmt("%.1f", e.novel->psnr_db) +
         " dB), against " + fmt("%.4g", e.novel->nearest_rmse) + " for just taking the nearest sampled light and view. ";
  return h + "</p>\n";
}

std::string numbers_table(const model::Evaluation& e) {
  // Filled values (cells without an image, masked texels) are never scored: each row says what
  // share of its values they were.
  auto row = [](const std::string& what, double rmse, double psnr, const std::string& note, const model::Coverage* c) {
    return "<tr><td>" + html(what) + "</td><td>" + fmt("%.5g", rmse) + "</td><td>" + fmt("%.2f", psnr) + "</td><td>" +
           (c ? fmt("%.3g", 100.0 * c->filled_fraction) + "%" : std::string()) + "</td><td>" + html(note) + "</td></tr>\n";
  };
  std::string h =
      "<table class=\"numbers\"><tr><th></th><th>RMSE</th><th>PSNR (dB)</th><th>filled, not scored</th><th></th></tr>\n";
  h += row("TensorTextures, the measured images", e.tensortextures.rmse, e.tensortextures.psnr_db,
           std::to_string(e.tensortextures.storage_floats) + " floats", &e.tensortextures.coverage);
  h += row("PCA at the same storage", e.pca.rmse, e.pca.psnr_db, std::to_string(e.pca.components) + " components",
           &e.tensortextures.coverage);
  if (!e.held_out_lights.slices.empty())
    h += row("held-out lights", e.held_out_lights.rmse, e.held_out_lights.psnr_db,
             std::to_string(e.held_out_lights.slices.size()) + " left out, one at a time", &e.held_out_lights.coverage);
  if (!e.held_out_views.slices.empty())
    h += row("held-out views", e.held_out_views.rmse, e.held_out_views.psnr_db,
             std::to_string(e.held_out_views.slices.size()) + " left out, one at a time", &e.held_out_views.coverage);
  if (e.novel) {
    h += row("new directions", e.novel->rmse, e.novel->psnr_db, std::to_string(e.novel->images) + " images", &e.novel->coverage);
    h += row("new directions, nearest sampled pair", e.novel->nearest_rmse, e.novel->nearest_psnr_db, "for comparison",
             &e.novel->coverage);
  }
  return h + "</table>\n";
}

constexpr const char* kStyle = R"(body{font-family:sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;color:#222}
h1{font-size:1.6em}h2{margin-top:2em;border-bottom:1px solid #ccc}table{border-collapse:collapse}
td,th{padding:2px 6px;text-align:left}table.numbers td,table.numbers th{border-bottom:1px solid #eee}
table.sheet td,table.sheet th{padding:1px;font-size:11px}table.sheet img{display:block}
.sheet{overflow-x:auto}.cmd code{background:#f4f4f4;padding:2px 4px;font-size:12px}.cmd{color:#666;font-size:12px}
.caption{color:#555;font-size:13px}.plots img{max-width:49%}figure.render{display:inline-block;width:384px;vertical-align:top;margin:0 1em 1em 0}
figure.render img{width:384px}table.compare img{display:block}td.none{color:#bbb;text-align:center})";

constexpr const char* kFlipbook = R"(<script>
document.querySelectorAll('img.flip').forEach(function (im) {
  var frames = im.dataset.frames.split('|'), i = 0;
  frames.forEach(function (f) { new Image().src = f; });
  setInterval(function () { i = (i + 1) % frames.length; im.src = frames[i]; }, 1000 / 12);
});
</script>)";

}  // namespace

ReportSummary write_report(const ReportInputs& in, const std::filesystem::path& out, const ReportOptions& o,
                           const std::function<void(const std::string&)>& progress) {
  o.validate();
  if (!in.model || !in.data) throw Error("report: a model and the data it was built from are needed");
  if (std::filesystem::exists(out)) {
    if (!std::filesystem::is_directory(out) || (!std::filesystem::is_empty(out) && !std::filesystem::exists(out / "report.json")))
      throw FileError(out, "exists and is not a btfkit report folder: not replaced");
    const nlohmann::json old = nlohmann::json::parse(read_file(out / "report.json"), nullptr, false);
    if (!std::filesystem::is_empty(out) && (!old.is_object() || old.value("format", "") != "btfkit-report"))
      throw FileError(out, "exists and is not a btfkit report folder: not replaced");
  }
  // Built beside the destination, then swapped in: a reader never sees half a report.
  const std::filesystem::path final_dir = resolved_path(out);
  const std::filesystem::path tmp = final_dir.parent_path() / ("." + final_dir.filename().string() + ".tmp-" + std::to_string(::getpid()));
  std::filesystem::remove_all(tmp);
  std::filesystem::create_directories(tmp);
  try {
    const Context c{tmp, o, progress ? progress : [](const std::string&) {}};
    model::EvaluationOptions eo = o.evaluation;
    eo.data_name = in.data_name;
    c.progress("evaluation");
    model::Evaluation e = model::evaluate(*in.model, *in.data, eo);
    if (in.novel) e.novel = model::evaluate_novel(*in.model, *in.novel, in.novel_name, e.peak);
    std::string body;
    body += "<h1>btfkit report: " + html(in.model_file.filename().string()) + "</h1>\n";
    body += "<p class=\"caption\">Model " + html(in.model_file.string()) + ", data " + html(in.data_name) +
            (in.novel ? ", new directions " + html(in.novel_name) : std::string()) + "; made " + html(utc_timestamp()) + ".</p>\n";
    body += "<h2>In short</h2>\n" + summary_words(in, e) + numbers_table(e) + command_line(in, "eval");
    const std::string frames = frames_sheet(c, in.session);
    if (!frames.empty()) body += "<h2>Captured frames</h2>\n" + frames + command_line(in, "capture");
    if (!in.rectified.empty()) {
      const rectify::RectifiedSet set = rectify::read_rectified_set(in.rectified);
      body += "<h2>Rectified textures</h2>\n" + textures_sheet(c, set) + command_line(in, "rectify");
      body += "<h2>Rectification quality</h2>\n" + rectification_plots(c, set) + command_line(in, "rectify");
    }
    c.progress("spectra and error against storage");
    body += "<h2>The model</h2>\n<div class=\"plots\"><img src=\"" + spectra_plot(c, *in.model) +
            "\" alt=\"singular values\"><img src=\"" + storage_plot(c, error_against_storage(*in.model, *in.data), *in.model) +
            "\" alt=\"error against storage\"></div>\n<p>Left: how quickly the singular values of the lights' and the "
            "views' modes fall; a steep fall means few components carry the material's appearance. Right: the error "
            "of TensorTextures at growing ranks against PCA (one basis image per component) at the same storage; "
            "the red point is this model.</p>\n" +
            command_line(in, "build");
    const std::string compare = comparisons(c, in, e);
    if (!compare.empty()) body += "<h2>Predictions</h2>\n" + compare + command_line(in, "eval");
    const std::string renders = renderings(c, in);
    if (!renders.empty()) body += "<h2>Renderings</h2>\n" + renders + command_line(in, "render");
    body += command_line(in, "report");
    const std::string page = "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>btfkit report: " +
                             html(in.model_file.filename().string()) + "</title>\n<style>" + kStyle +
                             "</style></head>\n<body>\n" + body + kFlipbook + "\n</body></html>\n";
    c.write("index.html", page);
    nlohmann::json j = model::to_json(e, {in.model_file.string(), in.data_name, ""});
    j["format"] = "btfkit-report";
    c.write("report.json", j.dump(2) + "\n");
    // The old report goes only once the new one is complete.
    if (std::filesystem::exists(final_dir)) std::filesystem::remove_all(final_dir);
    std::filesystem::rename(tmp, final_dir);
    fsync_parent_of(final_dir / "index.html");
    ReportSummary s;
    s.index = final_dir / "index.html";
    s.evaluation = std::move(e);
    for (const auto& f : std::filesystem::recursive_directory_iterator(final_dir)) s.files += f.is_regular_file();
    return s;
  } catch (...) {
    std::error_code ec;
    std::filesystem::remove_all(tmp, ec);
    throw;
  }
}

}  // namespace btfkit::render
