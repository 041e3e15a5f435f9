#pragma once
// The report page of a run (`btfkit report`, and the demo's demo/report/index.html): one static
// HTML page with its pictures beside it, nothing from a server or a CDN, every link relative.
// It shows the captured frames and the rectified textures as contact sheets, the rectification's
// quality per image, the model's spectra and its error against storage beside PCA's, held-out
// and new directions (truth, prediction, nearest sampled image, error) and renderings, and says
// what the numbers mean. Each figure names the command that made its data.
//
// The folder holds index.html, img/ (PNG pictures), plots/ (SVG) and renders/ (frames and videos
// copied from `btfkit render` folders), and report.json (the numbers). It is built beside the
// destination and renamed into place; an existing destination is replaced only when it is a
// btfkit report (it holds report.json with "format": "btfkit-report").
#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "model/btf_data.hpp"
#include "model/evaluate.hpp"
#include "model/model_file.hpp"

namespace btfkit::render {

struct ReportInputs {
  std::filesystem::path session;        // capture session (optional): the frames' contact sheet
  std::filesystem::path rectified;      // rectified set (optional): textures and quality
  std::filesystem::path model_file;     // named on the page
  const model::Model* model = nullptr;  // required
  const model::BtfData* data = nullptr;   // required: the data the model was built from
  const model::BtfData* novel = nullptr;  // optional: a capture at other directions
  std::string data_name, novel_name;      // as the user gave them
  std::vector<std::filesystem::path> renders;  // `btfkit render` output folders (optional)
  // The commands that made the inputs, shown with the figures, by key: "capture", "rectify",
  // "build", "eval", "render" (one line per rendering), "report". Missing keys: not shown.
  std::map<std::string, std::string> commands;
};

struct ReportOptions {
  int frame_thumbnail_px = 120;   // longer side of a captured frame's thumbnail
  int texture_thumbnail_px = 72;  // of a rectified texture's
  int max_sheet_views = 12, max_sheet_lights = 24;  // contact sheets: rows and columns, spread evenly
  int comparisons = 4;            // new-direction images shown (and half as many held-out ones)
  int comparison_px = 192;        // their size on the page
  model::EvaluationOptions evaluation;  // the numbers (held-out count)
  void validate() const;
};

struct ReportSummary {
  std::filesystem::path index;  // .../index.html
  long files = 0;               // files in the folder
  model::Evaluation evaluation;
};

// `progress`, if set, is told what is being made ("contact sheets", "error against storage", ...).
ReportSummary write_report(const ReportInputs& inputs, const std::filesystem::path& out, const ReportOptions& options,
                           const std::function<void(const std::string&)>& progress = {});

}  // namespace btfkit::render
