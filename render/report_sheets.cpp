// The report's contact sheets and rectification plots (render/report_parts.hpp).
#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "core/atomic_file.hpp"
#include "core/error.hpp"
#include "core/parallel.hpp"
#include "core/session.hpp"
#include "render/frame_files.hpp"
#include "render/report_parts.hpp"
#include "render/svg_plot.hpp"
#include "render/thumbnail.hpp"

namespace btfkit::render::report_detail {

std::string html(const std::string& text) { return xml_escape(text); }

std::filesystem::path Context::path(const std::string& relative) const {
  const std::filesystem::path p = dir / relative;
  std::filesystem::create_directories(p.parent_path());
  return p;
}

std::string Context::write(const std::string& relative, const std::string& contents) const {
  write_file_atomically(path(relative), contents);
  return relative;
}

std::string command_line(const ReportInputs& in, const std::string& key) {
  const auto it = in.commands.find(key);
  if (it == in.commands.end() || it->second.empty()) return "";
  return "<p class=\"cmd\">made by <code>" + html(it->second) + "</code></p>\n";
}

namespace {

// At most `most` of the sorted values, spread evenly (first and last kept).
std::vector<int> spread(const std::set<int>& values, int most) {
  std::vector<int> all(values.begin(), values.end());
  if (int(all.size()) <= most) return all;
  std::vector<int> out;
  for (int k = 0; k < most; ++k) out.push_back(all[size_t(std::lround(double(k) * double(all.size() - 1) / (most - 1)))]);
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

struct Cell {
  int view, light;
  std::filesystem::path file;
};

// A table of thumbnails, a row per view and a column per light, at one common exposure.
std::string sheet(const Context& c, const std::vector<Cell>& cells, const std::string& prefix, int px,
                  const std::string& caption) {
  std::set<int> views, lights;
  for (const Cell& k : cells) views.insert(k.view), lights.insert(k.light);
  const std::vector<int> vs = spread(views, c.options.max_sheet_views), ls = spread(lights, c.options.max_sheet_lights);
  std::map<std::pair<int, int>, std::filesystem::path> chosen;
  for (const Cell& k : cells)
    if (std::binary_search(vs.begin(), vs.end(), k.view) && std::binary_search(ls.begin(), ls.end(), k.light))
      chosen.emplace(std::pair{k.view, k.light}, k.file);  // the first image of a cell
  std::vector<std::pair<std::pair<int, int>, std::filesystem::path>> list(chosen.begin(), chosen.end());
  std::vector<Image> thumbs(list.size());
  parallel_for(list.size(), 0, [&](size_t i) { thumbs[i] = thumbnail(load_image(list[i].second), px); });
  std::vector<const Image*> ptrs;
  for (const Image& t : thumbs) ptrs.push_back(&t);
  const double exposure = auto_exposure(ptrs);
  std::map<std::pair<int, int>, std::string> names;
  for (size_t i = 0; i < list.size(); ++i) {
    const std::string name = "img/" + prefix + "_v" + std::to_string(list[i].first.first) + "_l" +
                             std::to_string(list[i].first.second) + ".png";
    save_png8(thumbs[i], c.path(name), exposure);
    names[list[i].first] = name;
  }
  std::string h = "<div class=\"sheet\"><table class=\"sheet\"><tr><th>view \\ LED</th>";
  for (int l : ls) h += "<th>" + std::to_string(l) + "</th>";
  h += "</tr>\n";
  for (int v : vs) {
    h += "<tr><th>" + std::to_string(v) + "</th>";
    for (int l : ls) {
      const auto it = names.find({v, l});
      h += it == names.end() ? "<td class=\"none\">–</td>"
                             : "<td><img src=\"" + it->second + "\" alt=\"view " + std::to_string(v) + ", LED " +
                                   std::to_string(l) + "\" title=\"view " + std::to_string(v) + ", LED " +
                                   std::to_string(l) + "\"></td>";
    }
    h += "</tr>\n";
  }
  char note[160];
  std::snprintf(note, sizeof note, " %zu of %zu images shown (%zu views x %zu LEDs), all at one exposure (x%.3g).",
                list.size(), cells.size(), vs.size(), ls.size(), exposure);
  return h + "</table></div>\n<p class=\"caption\">" + html(caption) + note + "</p>\n";
}

}  // namespace

std::string frames_sheet(const Context& c, const std::filesystem::path& session_dir) {
  if (session_dir.empty()) return "";
  c.progress("contact sheet of the captured frames");
  const Session s = read_session(session_dir);
  std::vector<Cell> cells;
  for (const FrameRecord& f : s.frames)
    if (f.light >= 0) cells.push_back({f.view, f.light, session_dir / f.file});
  if (cells.empty()) return "<p>The session holds no lit frames.</p>\n";
  return sheet(c, cells, "frame", c.options.frame_thumbnail_px,
               "The photos as the camera took them: a row per view (camera position), a column per LED.");
}

std::string textures_sheet(const Context& c, const rectify::RectifiedSet& set) {
  c.progress("contact sheet of the rectified textures");
  std::vector<Cell> cells;
  for (const auto& r : set.records)
    if (r.accepted && r.context.view && r.context.light) cells.push_back({*r.context.view, *r.context.light, set.dir / r.texture});
  if (cells.empty()) return "<p>No texture of this set has a view and an LED index.</p>\n";
  return sheet(c, cells, "texture", c.options.texture_thumbnail_px,
               "The same photos rectified onto the material's texture frame: what the model is built from.");
}

std::string rectification_plots(const Context& c, const rectify::RectifiedSet& set) {
  c.progress("rectification quality");
  PlotSeries rms{"corner residual after refinement (px)", {}, {}, "", false, true};
  PlotSeries tags{"tags used", {}, {}, "", false, true};
  PlotSeries h_err{"homography error against the truth (px)", {}, {}, "", false, true};
  PlotSeries c_err{"corner error against the truth, median (px)", {}, {}, "", false, true};
  long accepted = 0, rejected = 0;
  std::map<std::string, long> reasons;
  for (const auto& r : set.records) {
    if (!r.accepted) {
      ++rejected, ++reasons[r.reason];
      continue;
    }
    ++accepted;
    const double x = double(r.index);
    rms.x.push_back(x), rms.y.push_back(r.quality.rms_px);
    tags.x.push_back(x), tags.y.push_back(r.quality.tags_used);
    if (r.truth.is_object()) {
      if (r.truth.contains("homography_error_px")) h_err.x.push_back(x), h_err.y.push_back(r.truth["homography_error_px"]);
      if (r.truth.contains("corner_error_median_px"))
        c_err.x.push_back(x), c_err.y.push_back(r.truth["corner_error_median_px"]);
    }
  }
  PlotOptions po;
  po.x_label = "image (frame index)";
  po.y_label = "pixels";
  po.log_y = true;
  po.title = "Rectification residuals per image";
  std::vector<PlotSeries> px_series{rms};
  if (!h_err.x.empty()) px_series.push_back(h_err);
  if (!c_err.x.empty()) px_series.push_back(c_err);
  const std::string a = c.write("plots/rectification_residuals.svg", svg_plot(px_series, po));
  po.title = "AprilTags used per image";
  po.y_label = "tags";
  po.log_y = false;
  const std::string b = c.write("plots/rectification_tags.svg", svg_plot({tags}, po));
  std::string h = "<div class=\"plots\"><img src=\"" + a + "\" alt=\"residuals per image\"><img src=\"" + b +
                  "\" alt=\"tags used per image\"></div>\n";
  h += "<p>" + std::to_string(accepted) + " photos were rectified, " + std::to_string(rejected) + " rejected";
  if (!reasons.empty()) {
    h += " (";
    bool first = true;
    for (const auto& [why, n] : reasons) h += (first ? "" : "; ") + std::to_string(n) + ": " + html(why), first = false;
    h += ")";
  }
  h += ". The residual is how far, in pixels of the photo, the tag corners lie from where the fitted board "
       "pose puts them: a few hundredths to a few tenths of a pixel is a sharp, well-fitted photo.";
  if (!h_err.x.empty())
    h += " This set was simulated, so its true geometry is known: the error against the truth is how far the "
         "rectification's mapping lies from the true one.";
  return h + "</p>\n";
}

}  // namespace btfkit::render::report_detail
