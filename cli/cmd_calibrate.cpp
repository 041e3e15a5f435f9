// btfkit calibrate camera: intrinsics and distortion from photos of a board, with the report a
// person needs to trust them (docs/calibration.md).
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>

#include <nlohmann/json.hpp>

#include "calibration/calibration_report.hpp"
#include "calibration/camera_calibration.hpp"
#include "cli/commands.hpp"
#include "cli/common_options.hpp"
#include "cli/transfer_option.hpp"
#include "core/atomic_file.hpp"
#include "core/board.hpp"
#include "core/error.hpp"
#include "core/json_io.hpp"
#include "rectify/batch.hpp"

namespace btfkit::cli {
namespace fs = std::filesystem;
using calibration::CameraCalibration;

namespace {

void print_calibration(const CameraCalibration& c, const calibration::CameraCalibrationOptions& o, const fs::path& out,
                       const fs::path& plot) {
  int used = 0;
  for (const auto& p : c.photos) used += p.used;
  std::printf("btfkit calibrate camera: %d of %zu photos used, %dx%d, %s lens, corners measured %s\n", used,
              c.photos.size(), c.camera.width, c.camera.height, calibration::lens_model_name(o.model),
              c.rounds == 2 ? "twice (again through the calibrated lens)" : "once");
  std::map<std::string, int> decodings;
  for (const auto& p : c.photos)
    if (!p.decoded.empty()) ++decodings[p.decoded];
  for (const auto& [how, n] : decodings) std::printf("  decoded         %d as %s\n", n, how.c_str());
  std::printf("  reprojection    RMS %.4f px (scatter %.4f px per coordinate)%s\n", c.bundle.rms_px, c.bundle.sigma0_px,
              c.bundle.converged ? "" : "; the solver did NOT converge");
  const auto& cv_cam = c.opencv.camera;
  const auto cv_values = calibration::intrinsic_vector(cv_cam);
  std::printf("  %-10s %16s %12s", "parameter", "value", "1-sigma");
  if (c.opencv.done) std::printf(" %16s %12s", "OpenCV", "1-sigma");
  std::printf("\n");
  for (const auto& p : c.parameters) {
    std::printf("  %-10s %16.6f ", p.name.c_str(), p.value);
    if (p.fixed) std::printf("%12s", "fixed");
    else std::printf("%12.6f", p.sigma);
    if (c.opencv.done) std::printf(" %16.6f %12.6f", cv_values(p.index), c.opencv.sigma[size_t(p.index)]);
    std::printf("\n");
  }
  if (c.opencv.done) std::printf("  OpenCV's calibrateCamera on the same corners: RMS %.4f px\n", c.opencv.rms_px);
  else if (!c.opencv.error.empty()) std::printf("  OpenCV's calibrateCamera failed: %s\n", c.opencv.error.c_str());
  std::printf("  projection uncertainty at 1 sigma:");
  for (const auto& u : c.uncertainty) std::printf(" %s %.3f px;", u.where.c_str(), u.sigma_px);
  std::printf(" at most %.3f px\n", c.uncertainty_max_px);
  const auto& x = c.cross_validation;
  if (x.done)
    std::printf("  cross-validation: two halves (%d + %d photos) project %.3f px apart RMS, %.3f px at most; their own "
                "uncertainty predicts %.3f px RMS\n",
                x.photos_a, x.photos_b, x.rms_difference_px, x.max_difference_px, x.predicted_rms_px);
  else
    std::printf("  cross-validation: not done (%s)\n", x.why_not.c_str());
  std::printf("  coverage        corners in %.0f%% of the image's cells, reaching %.0f%% of the way to its corners\n",
              100 * c.coverage, 100 * c.corner_reach);
  std::printf("  %-32s %7s %9s %9s %7s\n", "photo", "corners", "RMS px", "worst px", "tilt");
  for (const auto& p : c.photos) {
    const std::string name = fs::path(p.name).filename().string();
    if (p.used)
      std::printf("  %-32s %7d %9.4f %9.4f %6.1f°%s%s\n", name.c_str(), p.corners, p.rms_px, p.worst_px, p.tilt_deg,
                  p.note.empty() ? "" : "  ", p.note.c_str());
    else
      std::printf("  %-32s not used: %s\n", name.c_str(), p.note.c_str());
  }
  size_t shown = 0;
  for (const auto& o2 : c.outliers) {
    if (shown++ == 10) {
      std::printf("  ... and %zu more outlying corners (see the report in %s)\n", c.outliers.size() - 10, out.c_str());
      break;
    }
    std::printf("  outlier         %s, corner %d at (%.1f, %.1f): residual %.3f px\n",
                fs::path(o2.photo).filename().c_str(), o2.id, o2.pixel.x(), o2.pixel.y(), o2.residual_px);
  }
  std::printf("  wrote %s and %s\n", out.c_str(), plot.c_str());
}

}  // namespace

Command add_calibrate_command(CLI::App& app) {
  struct Options {
    std::string images, board, out, model = "opencv5", transfer = "auto", plot, drop;
    bool json = false, quiet = false, no_opencv = false, no_cross_validation = false;
    int threads = 0;
    calibration::CameraCalibrationOptions c;
  };
  auto o = std::make_shared<Options>();
  CLI::App* sub = app.add_subcommand("calibrate", "Calibrate the rig: camera intrinsics and distortion, radiometry, LED positions");
  sub->require_subcommand(1);
  CLI::App* cam = sub->add_subcommand(
      "camera", "Intrinsics and lens distortion from photos of a board (tags or chessboard), with uncertainty");
  cam->add_option("--images", o->images, "A folder of photos, or a pattern like 'calib/*.png'")->required();
  cam->add_option("--board", o->board, "Board file: AprilTags or a chessboard (docs/formats.md)")
      ->required()
      ->check(CLI::ExistingFile);
  cam->add_option("--out", o->out, "Camera model file to write (JSON; rectify --camera and rig files read it)")
      ->required();
  cam->add_option("--model", o->model, "Lens model: opencv5 (k1 k2 p1 p2 k3, default) or opencv8 (adds k4 k5 k6)")
      ->check(CLI::IsMember({"opencv5", "opencv8"}));
  cam->add_flag("--fix-aspect", o->c.fix_aspect, "Square pixels: fx = fy");
  cam->add_flag("--fix-principal-point", o->c.fix_principal_point, "Principal point fixed at the image centre");
  cam->add_option("--drop", o->drop, "Photos to leave out: names or 0-based indices, comma-separated");
  add_transfer_option(cam, o->transfer);
  cam->add_option("--huber", o->c.huber_px, "Robust loss scale in pixels (default 1)")->check(CLI::PositiveNumber);
  cam->add_option("--min-tilt", o->c.min_tilt_deg, "Refuse unless some photo is tilted this much, degrees (default 10)")
      ->check(CLI::Range(0.0, 59.0));
  cam->add_flag("--allow-small-coverage", o->c.allow_small_coverage,
                "Calibrate even when the corners cover only the image centre");
  cam->add_flag("--no-opencv", o->no_opencv, "Skip OpenCV's calibrateCamera beside btfkit's");
  cam->add_flag("--no-cross-validation", o->no_cross_validation, "Skip calibrating two halves of the photos apart");
  cam->add_option("--plot", o->plot, "Residual plot to write (SVG; default: beside --out, .residuals.svg)");
  add_threads_option(cam, o->threads);
  cam->add_flag("--json", o->json, "Print the whole report as JSON on stdout");
  cam->add_flag("--quiet,-q", o->quiet, "No progress output");
  const std::function<int()> radiometry = add_calibrate_radiometry(*sub);
  CLI::App* rad = sub->get_subcommand("radiometry");
  const std::function<int()> lights = add_calibrate_lights(*sub);
  return {sub, [o, cam, rad, radiometry, lights] {
            if (rad->parsed()) return radiometry();
            if (!cam->parsed()) return lights();
            const Board board = load_board(o->board);
            std::vector<fs::path> files;
            for (const auto& in : rectify::inputs_from_images(o->images)) files.push_back(in.path);
            calibration::CameraCalibrationOptions& c = o->c;
            c.model = o->model == "opencv8" ? calibration::LensModel::OpenCV8 : calibration::LensModel::OpenCV5;
            c.opencv_reference = !o->no_opencv;
            c.cross_validate = !o->no_cross_validation;
            c.threads = o->threads;
            for (size_t start = 0; start < o->drop.size();) {
              const size_t comma = std::min(o->drop.find(',', start), o->drop.size());
              if (comma > start) c.drop.push_back(o->drop.substr(start, comma - start));
              start = comma + 1;
            }
            calibration::CornerDetectionOptions d;
            d.load.transfer = parse_transfer(o->transfer);
            d.threads = o->threads;
            d.progress.enabled = !o->quiet;
            const CameraCalibration result = calibration::calibrate_camera_from_files(files, board, d, c);
            const fs::path out = o->out;
            fs::path plot = o->plot.empty() ? fs::path(out).replace_extension(".residuals.svg") : fs::path(o->plot);
            // The plot first: a camera file is what says the calibration is complete.
            write_file_atomically(plot, calibration::residual_plot_svg(result));
            write_json_file(out, calibration::camera_file_json(result, c));
            if (o->json)
              std::printf("%s\n", calibration::calibration_report_json(result, c).dump(2).c_str());
            else
              print_calibration(result, c, out, plot);
            return 0;
          }};
}

}  // namespace btfkit::cli
