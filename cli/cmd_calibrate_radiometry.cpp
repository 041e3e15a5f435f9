// btfkit calibrate radiometry: each LED's intensity and colour and the fall-off over the sample,
// from a capture of a white diffuse tile under every LED; rectify --radiometry divides it out.
#include <cstdio>
#include <memory>

#include <nlohmann/json.hpp>

#include "calibration/radiometry_fit.hpp"
#include "calibration/session_rectification.hpp"
#include "cli/commands.hpp"
#include "cli/common_options.hpp"
#include "cli/format.hpp"
#include "core/error.hpp"
#include "core/json_io.hpp"

namespace btfkit::cli {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

json report_json(const calibration::RadiometryFitReport& r) {
  json flat = json::array();
  for (const auto& f : r.flatness)
    flat.push_back({{"index", f.index}, {"led", f.led}, {"camera", f.camera}, {"max_deviation_percent", f.max_deviation_percent}});
  return {{"images", r.images}, {"blocks", r.blocks}, {"outlier_blocks", r.outliers}, {"rms_percent", r.rms_percent},
          {"max_deviation_percent", r.max_deviation_percent}, {"per_image", flat}};
}

void print_report(const RadiometryModel& m, const calibration::RadiometryFitReport& r, const fs::path& out,
                  const fs::path& work) {
  std::printf("btfkit calibrate radiometry: %ld images of the white tile (rectified in %s) -> %s\n", r.images,
              work.c_str(), out.c_str());
  std::printf("  fit             %ld blocks, %ld dropped as outliers; residual RMS %.2f %%; white tile albedo %.3f\n",
              r.blocks, r.outliers, r.rms_percent, m.white_albedo);
  std::printf("  flatness        after normalisation, every block within %.2f %% of the albedo (worst image)\n",
              r.max_deviation_percent);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& l : m.leds) mean += l.rgb / double(m.leds.size());
  std::printf("  LEDs            intensity relative to the mean (R G B):\n");
  for (const auto& l : m.leds)
    std::printf("    LED %-4d      %.3f %.3f %.3f\n", l.index, l.rgb[0] / mean[0], l.rgb[1] / mean[1], l.rgb[2] / mean[2]);
  for (const auto& c : m.cameras)
    std::printf("  camera %-8s response %.3f %.3f %.3f (geometric mean of the cameras 1)\n", c.id.c_str(), c.rgb[0],
                c.rgb[1], c.rgb[2]);
}

}  // namespace

std::function<int()> add_calibrate_radiometry(CLI::App& calibrate) {
  struct Options {
    std::string session, white, out, work;
    double texels_per_mm = 2, black_level = 0;
    bool json = false, quiet = false, force = false, no_dark = false;
    int threads = 0;
    calibration::RadiometryFitOptions fit;
  };
  auto o = std::make_shared<Options>();
  CLI::App* sub = calibrate.add_subcommand(
      "radiometry", "LED intensities and colours and the fall-off over the sample, from a white tile under every LED");
  sub->add_option("SESSION", o->session, "The capture session to be normalised (its LEDs and cameras are checked)")
      ->required()
      ->check(CLI::ExistingDirectory);
  sub->add_option("--white", o->white, "Capture session of a white diffuse tile, same rig, every LED")
      ->required()
      ->check(CLI::ExistingDirectory);
  sub->add_option("--out", o->out, "Radiometric calibration to write (JSON; rectify --radiometry reads it)")->required();
  sub->add_option("--white-albedo", o->fit.white_albedo, "The tile's diffuse reflectance (default 0.99)")
      ->check(CLI::Range(0.01, 1.5));
  sub->add_option("--degree", o->fit.degree, "Degree of the LED and camera fall-off fields (default 2)")
      ->check(CLI::Range(0, 6));
  sub->add_option("--block", o->fit.block_texels, "Texels per block side averaged for the fit (default 8)")
      ->check(CLI::Range(1, 256));
  sub->add_option("--texels-per-mm", o->texels_per_mm, "Density the white tile is rectified at (default 2)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--work", o->work, "Where the white tile's rectified set goes (default: beside --out, NAME.white)");
  sub->add_option("--black-level", o->black_level, "Black level when the white session has no dark frames (default 0)")
      ->check(CLI::Range(0.0, 0.999));
  sub->add_flag("--no-dark", o->no_dark, "Do not subtract the white session's dark frames");
  sub->add_flag("--force", o->force, "Rectify the white tile anew instead of continuing --work");
  add_threads_option(sub, o->threads);
  sub->add_flag("--json", o->json, "Print the report as JSON on stdout");
  sub->add_flag("--quiet,-q", o->quiet, "No progress output");
  return [o] {
    const Session target = read_session(o->session, {.check_files = false});
    calibration::SessionRectificationOptions so;
    so.texels_per_mm = o->texels_per_mm;
    so.merge.hdr.black_level = o->black_level;
    so.merge.hdr.threads = o->threads;
    so.merge.use_dark_frames = !o->no_dark;
    const auto job = calibration::prepare_session_rectification(o->white, so);
    if (job->header.units == "reflectance") throw Error("calibrate radiometry: the white session is reflectance already");
    const fs::path out = o->out;
    const fs::path work = o->work.empty() ? fs::path(out).replace_extension(".white") : fs::path(o->work);
    rectify::BatchOptions b;
    b.threads = o->threads;
    b.force = o->force;
    b.progress.enabled = !o->quiet;
    const auto summary = rectify::rectify_batch(job->inputs, job->header, work, {}, b);
    if (summary.accepted == 0) throw Error("calibrate radiometry: no photo of the white tile could be rectified (see " +
                                           (work / "records.jsonl").string() + ")");
    o->fit.threads = o->threads;
    const calibration::RadiometryFitResult fit = calibration::fit_radiometry(rectify::read_rectified_set(work), o->fit);
    calibration::check_radiometry_covers(fit.model, target.header);
    json file = fit.model;
    file["fit"] = report_json(fit.report);
    file["fit"]["white_session"] = o->white;
    file["fit"]["white_rectified"] = work.string();
    file["fit"]["rejected_images"] = summary.rejected;
    write_json_file(out, file);
    if (o->json)
      std::printf("%s\n", file.dump(2).c_str());
    else
      print_report(fit.model, fit.report, out, work);
    return 0;
  };
}

}  // namespace btfkit::cli
