#pragma once
// The report's parts (render/report.hpp), each writing its pictures into the report folder and
// returning its HTML. Internal to render/: report.cpp puts them on the page.
#include <filesystem>
#include <functional>
#include <string>

#include "rectify/rectified_set.hpp"
#include "render/report.hpp"

namespace btfkit::render::report_detail {

struct Context {
  std::filesystem::path dir;  // the folder being built
  const ReportOptions& options;
  std::function<void(const std::string&)> progress;
  // Writes `contents` to dir/relative (creating folders) and returns `relative` for links.
  std::string write(const std::string& relative, const std::string& contents) const;
  std::filesystem::path path(const std::string& relative) const;  // creates the parent folder
};

std::string html(const std::string& text);  // escaped for HTML text and attributes
std::string command_line(const ReportInputs& in, const std::string& key);  // "<p class=cmd>..." or ""

// Contact sheets: captured frames (by view and LED) and rectified textures.
std::string frames_sheet(const Context& c, const std::filesystem::path& session);
std::string textures_sheet(const Context& c, const rectify::RectifiedSet& set);
// Per-image rectification quality: residuals, tags used, ground-truth error (simulated sets).
std::string rectification_plots(const Context& c, const rectify::RectifiedSet& set);
// Truth, prediction, nearest sampled image and error, for new and held-out directions.
std::string comparisons(const Context& c, const ReportInputs& in, const model::Evaluation& e);
// The renderings: first frames and animations (copied into renders/).
std::string renderings(const Context& c, const ReportInputs& in);

}  // namespace btfkit::render::report_detail
