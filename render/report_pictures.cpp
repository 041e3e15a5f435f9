// The report's comparisons and renderings (render/report_parts.hpp).
#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "core/atomic_file.hpp"
#include "core/direction.hpp"
#include "core/error.hpp"
#include "model/synthesis.hpp"
#include "render/frame_files.hpp"
#include "render/report_parts.hpp"
#include "render/thumbnail.hpp"

namespace btfkit::render::report_detail {
namespace {

Image slice_image(const model::BtfData& d, model::Index light, model::Index view) {
  Image img(d.width, d.height, d.channels);
  const model::Index T = d.D.dim(0);
  const float* p = d.D.data() + (light + d.D.dim(1) * view) * T;
  std::copy(p, p + T, img.pixels.begin());
  return img;
}

Image abs_difference(const Image& a, const Image& b) {
  Image out(a.width, a.height, a.channels);
  for (size_t k = 0; k < a.pixels.size(); ++k) out.pixels[k] = std::abs(a.pixels[k] - b.pixels[k]);
  return out;
}

double rmse(const Image& a, const Image& b) {
  double sq = 0;
  for (size_t k = 0; k < a.pixels.size(); ++k) sq += double(a.pixels[k] - b.pixels[k]) * (a.pixels[k] - b.pixels[k]);
  return std::sqrt(sq / double(a.pixels.size()));
}

std::string angles(const Eigen::Vector3d& d) {
  const Spherical s = spherical_from_direction(d);
  char buf[64];
  std::snprintf(buf, sizeof buf, "θ %.0f°, φ %.0f°", rad_to_deg(s.theta), rad_to_deg(s.phi));
  return buf;
}

constexpr double kErrorGain = 4;  // error pictures are shown 4x brighter than the others

struct Row {
  std::string label;
  Image truth, prediction, nearest;
  std::string nearest_label;
};

std::string comparison_table(const Context& c, const std::vector<Row>& rows, const std::string& prefix) {
  std::vector<const Image*> truths;
  for (const Row& r : rows) truths.push_back(&r.truth);
  const double exposure = auto_exposure(truths);
  const int px = c.options.comparison_px;
  std::string h = "<table class=\"compare\"><tr><th></th><th>measured (truth)</th><th>TensorTextures prediction</th>"
                  "<th>nearest measured image</th><th>|prediction − truth| ×4</th></tr>\n";
  for (size_t i = 0; i < rows.size(); ++i) {
    const Row& r = rows[i];
    const std::string stem = "img/" + prefix + std::to_string(i);
    const std::string names[4] = {stem + "_truth.png", stem + "_prediction.png", stem + "_nearest.png", stem + "_error.png"};
    save_png8(r.truth, c.path(names[0]), exposure);
    save_png8(r.prediction, c.path(names[1]), exposure);
    save_png8(r.nearest, c.path(names[2]), exposure);
    save_png8(abs_difference(r.prediction, r.truth), c.path(names[3]), exposure * kErrorGain);
    char err[160];
    std::snprintf(err, sizeof err, "RMSE %.4g (nearest measured image: %.4g)", rmse(r.prediction, r.truth),
                  rmse(r.nearest, r.truth));
    h += "<tr><th>" + html(r.label) + "<br><small>" + err + "</small></th>";
    for (int k = 0; k < 4; ++k)
      h += "<td><img width=\"" + std::to_string(px) + "\" src=\"" + names[k] + "\" alt=\"" + html(r.label) + "\"" +
           (k == 2 ? " title=\"" + html(r.nearest_label) + "\"" : "") + "></td>";
    h += "</tr>\n";
  }
  return h + "</table>\n";
}

}  // namespace

std::string comparisons(const Context& c, const ReportInputs& in, const model::Evaluation& e) {
  c.progress("predictions at new and held-out directions");
  const model::Model& m = *in.model;
  const model::BtfData& data = *in.data;
  std::string h;
  if (e.novel && in.novel && !e.novel->per_image.empty()) {
    const model::Synthesizer s(m);
    const auto& list = e.novel->per_image;
    std::vector<Row> rows;
    const int n = std::min<int>(c.options.comparisons, int(list.size()));
    for (int k = 0; k < n; ++k) {
      const model::NovelImage& ni = list[size_t(k * (long(list.size()) - 1) / std::max(1, n - 1))];
      const model::Index nl = model::nearest_direction(m.light_dirs, ni.light_dir),
                         nv = model::nearest_direction(m.view_dirs, ni.view_dir);
      rows.push_back({"new: light " + angles(ni.light_dir) + ", view " + angles(ni.view_dir),
                      slice_image(*in.novel, ni.light, ni.view), s.render(ni.view_dir, ni.light_dir),
                      slice_image(data, nl, nv),
                      "measured at light " + angles(m.light_dirs[size_t(nl)]) + ", view " + angles(m.view_dirs[size_t(nv)])});
    }
    h += "<h3>New directions</h3>\n<p>Images of a second capture at light and view directions the model never saw, "
         "against what the model predicts for them by interpolating between its sampled directions, and against "
         "simply taking the measured image of the nearest sampled light and view.</p>\n" +
         comparison_table(c, rows, "novel");
  }
  const auto& slices = e.held_out_lights.slices;
  if (!slices.empty()) {
    std::vector<Row> rows;
    const int n = std::min<int>(std::max(1, c.options.comparisons / 2), int(slices.size()));
    const model::Index view = data.D.dim(2) / 2;
    for (int k = 0; k < n; ++k) {
      const model::Index l = slices[size_t(k)].index;
      if (!data.present[size_t(l + data.D.dim(1) * view)]) continue;
      const model::Model part = model::held_out_model(m, data.D, 1, l);
      const model::Index nl_part = model::nearest_direction(part.light_dirs, m.light_dirs[size_t(l)]);
      const model::Index nl = nl_part < l ? nl_part : nl_part + 1;  // back to the data's light index
      rows.push_back({"held out: light " + std::to_string(l) + " (" + angles(m.light_dirs[size_t(l)]) + "), view " +
                          std::to_string(view),
                      slice_image(data, l, view),
                      model::Synthesizer(part).render(m.view_dirs[size_t(view)], m.light_dirs[size_t(l)]),
                      slice_image(data, nl, view), "measured at light " + std::to_string(nl)});
    }
    if (!rows.empty())
      h += "<h3>Held-out lights</h3>\n<p>The model rebuilt without one light, then asked to predict that light's "
           "image: the fairest test of the interpolation on the data itself.</p>\n" +
           comparison_table(c, rows, "heldout");
  }
  return h;
}

std::string renderings(const Context& c, const ReportInputs& in) {
  if (in.renders.empty()) return "";
  c.progress("renderings");
  std::string h;
  for (const std::filesystem::path& dir : in.renders) {
    const nlohmann::json j = nlohmann::json::parse(read_file(dir / "render.json"));
    const std::string name = dir.filename().string();
    const long frames = long(j.at("frames").size());
    std::vector<std::string> pngs;
    for (long f = 0; f < frames; ++f) {
      char file[32];
      std::snprintf(file, sizeof file, "frame_%04ld.png", f);
      if (!std::filesystem::exists(dir / file)) continue;
      const std::string rel = "renders/" + name + "/" + file;
      std::filesystem::copy_file(dir / file, c.path(rel), std::filesystem::copy_options::overwrite_existing);
      pngs.push_back(rel);
    }
    if (pngs.empty()) throw FileError(dir, "a rendering without PNG frames (render it with --format png or both)");
    const std::string geometry = j.value("geometry", std::string("?"));
    const std::string orbit = j.value("orbit", std::string("none"));
    const std::string turning = frames > 1 && orbit != "none" ? " (" + orbit + " turning)" : "";
    char line[240];
    std::snprintf(line, sizeof line, "%s, %ldx%ld pixels, %ld frame%s%s, %.1f frames per second", geometry.c_str(),
                  long(j.value("width", 0)), long(j.value("height", 0)), frames, frames == 1 ? "" : "s", turning.c_str(),
                  j.value("frames_per_second", 0.0));
    h += "<figure class=\"render\"><img src=\"" + pngs.front() + "\" alt=\"" + html(name) + "\"";
    if (pngs.size() > 1) {
      std::string list;
      for (const auto& p : pngs) list += (list.empty() ? "" : "|") + p;
      h += " class=\"flip\" data-frames=\"" + html(list) + "\"";
    }
    h += "><figcaption>" + html(line);
    const auto& video = j.value("video", nlohmann::json());
    const std::filesystem::path vp =
        video.is_object() ? dir / video.at("path").get<std::string>() : std::filesystem::path();  // relative: to dir
    if (!vp.empty() && std::filesystem::exists(vp)) {
      const std::string rel = "renders/" + name + "/" + vp.filename().string();
      std::filesystem::copy_file(vp, c.path(rel), std::filesystem::copy_options::overwrite_existing);
      h += " · <a href=\"" + rel + "\">video</a> (" + html(video.value("codec", std::string())) + ")";
    }
    h += "</figcaption></figure>\n";
  }
  return "<div class=\"renders\">" + h + "</div>\n";
}

}  // namespace btfkit::render::report_detail
