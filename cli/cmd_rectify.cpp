// btfkit rectify: photos into the sample's texture frame, with a verdict on each.
#include <algorithm>
#include <cstdio>
#include <map>
#include <memory>

#include <nlohmann/json.hpp>

#include "cli/commands.hpp"
#include "cli/common_options.hpp"
#include "cli/transfer_option.hpp"
#include "cli/format.hpp"
#include "core/error.hpp"
#include "calibration/session_rectification.hpp"
#include "core/radiometry_model.hpp"
#include "core/json_io.hpp"
#include "core/statistics.hpp"
#include "rectify/batch.hpp"
#include "rectify/near_field.hpp"

namespace btfkit::cli {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

json options_json(const rectify::RectifyOptions& o) {
  return {{"decimate", o.detector.decimate}, {"blur_sigma", o.detector.blur_sigma},
          {"sharpening", o.detector.sharpening}, {"max_hamming", o.detector.max_hamming},
          {"min_decision_margin", o.detector.min_decision_margin},
          {"refine_corners", o.refine_corners}, {"refine_homography", o.refine_homography},
          {"measure_pose", o.measure_pose}, {"estimate_edge_shift", o.estimate_edge_shift},
          {"huber_sigmas", o.refine.huber_sigmas}, {"outlier_threshold_px", o.outlier_threshold_px},
          {"min_tags", o.min_tags}, {"max_rms_px", o.max_rms_px},
          {"min_inside_fraction", o.min_inside_fraction}, {"saturation", o.warp.saturation}};
}

// Per LED and turntable angle of the records: how its light varies over the sample.
struct LightSpread {
  int light;
  double turntable_deg;
  rectify::NearFieldSpread spread;
};
std::vector<LightSpread> near_field(const rectify::BatchSummary& s, const RectMm& sample) {
  std::map<std::pair<double, int>, Eigen::Vector3d> seen;
  for (const auto& r : s.records)
    if (r.context.light && *r.context.light >= 0 && r.context.light_pos_mm)
      seen.emplace(std::pair{r.context.turntable_deg.value_or(0.0), *r.context.light}, *r.context.light_pos_mm);
  std::vector<LightSpread> out;
  for (const auto& [key, pos] : seen) out.push_back({key.second, key.first, rectify::near_field_spread(pos, sample)});
  return out;
}

double max_of(const std::vector<double>& v) { return v.empty() ? NAN : *std::max_element(v.begin(), v.end()); }

void print_summary(const rectify::BatchSummary& s, const fs::path& out, const rectify::RectifiedSetHeader& header,
                   bool truth, double max_deviation_deg) {
  const size_t board_tags = header.board.tags.size();
  std::vector<double> rms, rms_dlt, shift, h_err, c_err, psnr, used, deviation, v_err, v_err_nominal;
  for (const auto& r : s.records) {
    if (!r.accepted) continue;
    rms.push_back(r.quality.rms_px);
    if (r.quality.edge_shift_px != 0) shift.push_back(r.quality.edge_shift_px);
    rms_dlt.push_back(r.quality.rms_dlt_px);
    used.push_back(r.quality.tags_used);
    if (const auto d = r.view_deviation_deg()) deviation.push_back(*d);
    if (r.truth.is_object()) {
      h_err.push_back(r.truth.value("homography_error_px", NAN));
      if (r.truth.contains("corner_error_median_px")) c_err.push_back(r.truth["corner_error_median_px"]);
      if (r.truth.contains("texture_psnr_db")) psnr.push_back(r.truth["texture_psnr_db"]);
      if (r.truth.contains("view_dir_error_deg")) v_err.push_back(r.truth["view_dir_error_deg"]);
      if (r.truth.contains("view_dir_nominal_error_deg")) v_err_nominal.push_back(r.truth["view_dir_nominal_error_deg"]);
    }
  }
  const long done_now = s.total - s.skipped;
  std::printf("btfkit rectify: %ld images -> %s: %ld accepted, %ld rejected", s.total, out.c_str(),
              s.accepted, s.rejected);
  if (s.skipped) std::printf(" (%ld done before, skipped)", s.skipped);
  std::printf("; %s", format_duration(s.seconds).c_str());
  if (done_now > 0) std::printf(", %.1f images/s", double(done_now) / s.seconds);
  std::printf("\n");
  std::map<std::string, long> decodings;  // how the photos were decoded (records made before say so too)
  for (const auto& r : s.records)
    if (!r.decoded.empty()) ++decodings[r.decoded];
  for (const auto& [how, n] : decodings) std::printf("  decoded         %ld as %s\n", n, how.c_str());
  if (s.registered_by_view > 0) {
    std::printf("  registration    once per view for %ld images (their view's homography, fitted to all its frames)",
                s.registered_by_view);
    if (s.rescued) std::printf("; %ld of them found too little of the board alone and are kept", s.rescued);
    std::printf("\n");
  }
  for (size_t k = 0; k < s.off_their_view.size() && k < 10; ++k) {
    const long index = s.off_their_view[k];
    const auto it = std::find_if(s.records.begin(), s.records.end(), [&](const auto& r) { return r.index == index; });
    std::printf("  moved?          %s: its own homography is %.2f px from its view's: did the camera or the sample move?\n",
                it->source.c_str(), *it->frame_deviation_px);
  }
  if (s.off_their_view.size() > 10)
    std::printf("  ... and %zu more frames off their view's homography (records.jsonl: frame_deviation_px)\n",
                s.off_their_view.size() - 10);
  if (!rms.empty()) {
    std::printf("  corner RMS      median %.4f px after refinement (DLT alone %.4f px), max %.4f px\n",
                upper_median(rms), upper_median(rms_dlt), *std::max_element(rms.begin(), rms.end()));
    std::printf("  tags used       median %.0f of %zu\n", upper_median(used), board_tags);
  }
  if (!shift.empty()) {
    const auto [lo, hi] = std::minmax_element(shift.begin(), shift.end());
    std::printf("  edge shift      median %+.3f px (%+.3f to %+.3f), taken out of the corners", upper_median(shift), *lo, *hi);
    // Beyond a few hundredths of a pixel: the photos' tone curve is not the one they were decoded with.
    if (std::abs(upper_median(shift)) > 0.03) std::printf(": is --transfer right? (or defocus)");
    std::printf("\n");
  }
  if (truth && !h_err.empty()) {
    std::printf("  vs ground truth homography error median %.4f px (max %.4f), corner error median %.4f px, ",
                upper_median(h_err), *std::max_element(h_err.begin(), h_err.end()), upper_median(c_err));
    if (psnr.empty())
      std::printf("textures not compared (the truth's texel density differs)\n");
    else
      std::printf("texture PSNR median %.2f dB\n", upper_median(psnr));
  }
  if (s.measured_poses == 0) {
    std::printf("  view dirs       nominal (no camera model: no pose measured)\n");
  } else {
    std::printf("  view dirs       measured for %ld of %ld images (board pose)", s.measured_poses, s.total);
    if (!deviation.empty())
      std::printf("; from the nominal ones median %.3f deg, max %.3f deg", upper_median(deviation), max_of(deviation));
    std::printf("\n");
  }
  if (truth && !v_err.empty())
    std::printf("  vs ground truth view direction error median %.4f deg (max %.4f); nominal directions median %.3f deg (max %.3f)\n",
                upper_median(v_err), max_of(v_err), upper_median(v_err_nominal), max_of(v_err_nominal));
  for (size_t k = 0; k < s.view_deviating.size(); ++k) {
    if (k == 10) {
      std::printf("  ... and %zu more images off their nominal view direction (records.jsonl: view_deviation_deg)\n",
                  s.view_deviating.size() - 10);
      break;
    }
    const long index = s.view_deviating[k];
    const auto it = std::find_if(s.records.begin(), s.records.end(), [&](const auto& r) { return r.index == index; });
    std::printf("  view off        %s (camera %s): measured direction %.2f deg from the nominal one (more than %.2f): "
                "a camera that was bumped, or a wrong rig file?\n",
                it->source.c_str(), it->camera.empty() ? "?" : it->camera.c_str(), *it->view_deviation_deg(), max_deviation_deg);
  }
  int shown = 0;
  for (const auto& r : s.records) {
    if (r.accepted) continue;
    if (shown++ == 10) {
      std::printf("  ... and %ld more rejected (see records.jsonl)\n", s.rejected - 10);
      break;
    }
    std::printf("  rejected        %s: %s\n", r.source.c_str(), r.reason.c_str());
  }
  long merged = 0, all_saturated = 0, dark_brighter = 0;
  for (const auto& r : s.records)
    if (r.hdr.is_object() && r.hdr.contains("all_saturated")) {
      ++merged;
      all_saturated += r.hdr.value("all_saturated", 0L);
      dark_brighter += r.hdr.value("dark_brighter", 0L);
    }
  if (merged > 0)
    std::printf("  HDR             %ld brackets merged (radiance per us): %ld pixels saturated in every exposure and "
                "%ld darker than the dark frame, masked\n",
                merged, all_saturated, dark_brighter);
  const std::vector<LightSpread> lights = near_field(s, header.board.sample);
  if (!lights.empty()) {
    const auto worst = std::max_element(lights.begin(), lights.end(), [](const auto& a, const auto& b) {
      return a.spread.direction_deg < b.spread.direction_deg;
    });
    double ratio = 1;
    for (const auto& l : lights) ratio = std::max(ratio, l.spread.irradiance_ratio);
    std::printf("  near field      over the sample, LED directions vary by up to %.2f deg (LED %d) and irradiance by up "
                "to %.2fx: the records' light_pos_mm gives each texel its own\n",
                worst->spread.direction_deg, worst->light, ratio);
  }
  long clipped = 0;
  for (const auto& r : s.records) clipped += r.quality.clipped_texels;
  if (clipped > 0) {
    std::printf("  clipped         %ld texels masked where the photos were saturated\n", clipped);
  }
}

json summary_json(const rectify::BatchSummary& s, const fs::path& out, double max_deviation_deg,
                  const rectify::RectifiedSetHeader& header) {
  json images = json::array();
  for (const auto& r : s.records) {
    const auto deviation = r.view_deviation_deg();
    const auto dir = r.view_dir();
    json j = {{"index", r.index}, {"source", r.source}, {"camera", r.camera.empty() ? json(nullptr) : json(r.camera)},
              {"verdict", r.accepted ? "accepted" : "rejected"},
              {"reason", r.reason}, {"tags_used", r.quality.tags_used}, {"rms_px", r.quality.rms_px},
              {"edge_shift_px", r.quality.edge_shift_px},
              {"rms_dlt_px", r.quality.rms_dlt_px}, {"texture", r.texture},
              {"view_dir", dir ? json_vec3(*dir) : json(nullptr)},
              {"view_dir_source", r.pose ? json("measured") : dir ? json("nominal") : json(nullptr)},
              {"view_deviation_deg", deviation ? json(*deviation) : json(nullptr)},
              {"view_deviation_flagged", deviation && *deviation > max_deviation_deg}};
    if (r.truth.is_object()) j["truth"] = r.truth;
    if (!r.sources.is_null()) j["sources"] = r.sources;
    if (!r.hdr.is_null()) j["hdr"] = r.hdr;
    if (!r.transfer.empty()) j["transfer"] = r.transfer, j["decoded"] = r.decoded;
    j["registration"] = r.registration;
    if (r.frame_deviation_px) j["frame_deviation_px"] = *r.frame_deviation_px;
    if (!r.frame_reason.empty()) j["frame_reason"] = r.frame_reason;
    images.push_back(j);
  }
  json spread = json::array();
  for (const auto& l : near_field(s, header.board.sample))
    spread.push_back({{"light", l.light}, {"turntable_deg", l.turntable_deg}, {"direction_deg", l.spread.direction_deg},
                      {"irradiance_ratio", l.spread.irradiance_ratio}});
  return {{"out", out.string()}, {"total", s.total}, {"accepted", s.accepted}, {"rejected", s.rejected},
          {"near_field", spread},
          {"skipped", s.skipped}, {"seconds", s.seconds}, {"units", header.units}, {"radiometry", header.radiometry},
          {"registration", {{"by_view", s.registered_by_view}, {"rescued", s.rescued}, {"off_their_view", s.off_their_view}}},
          {"view_directions", {{"measured", s.measured_poses}, {"max_deviation_deg", max_deviation_deg},
                               {"flagged", s.view_deviating.size()}, {"flagged_images", s.view_deviating}}},
          {"stage_seconds", {{"detect", s.stage_seconds.detect_s}, {"refine", s.stage_seconds.refine_s},
                             {"warp", s.stage_seconds.warp_s}}},
          {"images", images}};
}

}  // namespace

Command add_rectify_command(CLI::App& app) {
  struct Options {
    std::string session, images, board, camera, out, format = "exr", transfer = "auto";
    double texels_per_mm = 0, max_view_deviation = 2, max_frame_deviation = 0.5;
    int size = 0, threads = 0;
    bool force = false, json = false, quiet = false, no_refine = false, no_edge_shift = false, no_dark = false,
         per_frame = false;
    rectify::RectifyOptions r;
    std::string radiometry;
    double gain = 0, read_noise = 0, black_level = 0, white_level = 1;
  };
  auto o = std::make_shared<Options>();
  CLI::App* sub = app.add_subcommand("rectify", "Rectify photos onto the sample's texture frame (AprilTag board)");
  sub->add_option("SESSION_DIR", o->session, "Capture session to rectify (directions come from its records)");
  sub->add_option("--images", o->images, "Instead of a session: a folder of photos, or a pattern like 'dir/*.jpg'");
  add_transfer_option(sub, o->transfer)->description(
      "With --images, how the photos encode light: auto (what the file declares, else 8-bit sRGB and 16-bit linear; "
      "docs/formats.md), srgb, linear, or gamma:G (linear = value^G). A session's frames say it themselves");
  sub->add_option("--board", o->board, "Board file (required with --images; a session has its own)")
      ->check(CLI::ExistingFile);
  sub->add_option("--camera", o->camera,
                  "Camera model JSON (intrinsics + distortion): for --images, or one model for every camera of a "
                  "session instead of each camera's own")
      ->check(CLI::ExistingFile);
  sub->add_option("--max-view-deviation", o->max_view_deviation,
                  "Flag images whose measured view direction is further than this (degrees) from the nominal one "
                  "(default 2; never a rejection)")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--out", o->out, "Rectified set directory (created, or continued on a re-run)")->required();
  sub->add_option("--texels-per-mm", o->texels_per_mm, "Texture density (default 4)")->check(CLI::PositiveNumber);
  sub->add_option("--size", o->size, "Texture width in texels instead (height follows the sample's aspect)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--format", o->format, "Texture files: exr (float, default), png or tiff (16-bit)")
      ->check(CLI::IsMember({"exr", "png", "tiff"}));
  sub->add_option("--decimate", o->r.detector.decimate, "AprilTag quad_decimate (default 4; corners are re-measured at full resolution)")
      ->check(CLI::Range(1.0, 8.0));
  sub->add_option("--blur", o->r.detector.blur_sigma, "AprilTag quad_sigma (default 0)")->check(CLI::NonNegativeNumber);
  sub->add_option("--sharpening", o->r.detector.sharpening, "AprilTag decode_sharpening (default 0.25)")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--max-hamming", o->r.detector.max_hamming, "Reject tags with more corrected bits (default 1)")
      ->check(CLI::Range(0, 3));
  sub->add_option("--min-margin", o->r.detector.min_decision_margin, "Reject tags decoded less certainly (default 20)")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--min-tags", o->r.min_tags, "Fewer usable tags: rejected (default 4)")->check(CLI::Range(2, 1000));
  sub->add_option("--max-rms", o->r.max_rms_px, "Larger corner RMS (px) after refinement: rejected (default 0.5)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--min-inside", o->r.min_inside_fraction, "Less of the texture inside the photo: rejected (default 0.5)")
      ->check(CLI::Range(0.0, 1.0));
  sub->add_flag("--no-refine", o->no_refine, "Use the detector's corners and DLT only (for comparison)");
  sub->add_flag("--no-edge-shift", o->no_edge_shift,
                "Do not estimate the photos' edge shift (the bias of an unknown tone curve) with the homography "
                "(for comparison)");
  sub->add_flag("--per-frame", o->per_frame,
                "Register every frame on its own (default for a session: once per view, from all its frames, so "
                "texels line up and dark frames are kept)");
  sub->add_option("--max-frame-deviation", o->max_frame_deviation,
                  "Flag frames whose own homography is further than this (px) from their view's (default 0.5)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--radiometry", o->radiometry,
                  "Radiometric calibration (btfkit calibrate radiometry): textures become reflectance, 1 = a perfect "
                  "white diffuser")
      ->check(CLI::ExistingFile);
  sub->add_flag("--no-dark", o->no_dark, "Do not subtract the session's dark frames (they are never rectified)");
  sub->add_option("--black-level", o->black_level,
                  "Black level to subtract when the session has no dark frames (fraction of full scale, default 0)")
      ->check(CLI::Range(0.0, 0.999));
  sub->add_option("--white-level", o->white_level,
                  "Value at which the sensor clips (fraction of full scale, default 1)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--gain", o->gain,
                  "Brackets: the sensor's variance per value (1 / electrons at full scale; default: estimated per camera)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--read-noise", o->read_noise,
                  "Brackets: read noise, fraction of full scale (default: estimated per camera)")
      ->check(CLI::PositiveNumber);
  add_threads_option(sub, o->threads);
  sub->add_flag("--force", o->force, "Start --out anew instead of continuing it");
  sub->add_flag("--json", o->json, "Machine-readable summary on stdout");
  sub->add_flag("--quiet,-q", o->quiet, "No progress output");

  return {sub, [o] {
            if (o->session.empty() == o->images.empty())
              throw Error("rectify: give either a SESSION_DIR or --images (see btfkit rectify --help)");
            if (o->images.empty() == false && o->board.empty()) throw Error("rectify: --images needs --board");
            const TransferCurve transfer = parse_transfer(o->transfer);
            if (!o->session.empty() && transfer.kind != Transfer::Auto)
              throw Error("rectify: --transfer is for --images; a session's frames record their own curve (session.json)");
            if (!o->radiometry.empty() && o->session.empty())
              throw Error("rectify: --radiometry needs a SESSION_DIR (the LEDs and exposures come from its records)");
            std::optional<CameraModel> shared;
            if (!o->camera.empty()) shared = read_json_file_as<CameraModel>(o->camera);
            std::optional<RadiometryModel> radiometry;
            if (!o->radiometry.empty()) radiometry = read_json_file_as<RadiometryModel>(o->radiometry);
            const Board board = o->board.empty() ? Board{} : load_board(o->board);
            const RectMm* sample = o->board.empty() ? nullptr : &board.sample;
            std::unique_ptr<calibration::SessionRectification> job;
            if (!o->session.empty()) {
              calibration::SessionRectificationOptions so;
              if (o->gain > 0) so.merge.hdr.gain = o->gain;
              if (o->read_noise > 0) so.merge.hdr.read_noise = o->read_noise;
              so.merge.hdr.black_level = o->black_level;
              so.merge.hdr.white_level = o->white_level;
              so.merge.hdr.threads = o->threads;
              so.merge.use_dark_frames = !o->no_dark;
              if (!o->board.empty()) so.board = board;
              so.camera = shared;
              so.camera_file = o->camera;
              job = calibration::prepare_session_rectification(o->session, so);
              sample = &job->header.board.sample;
            } else {
              job = std::make_unique<calibration::SessionRectification>();
              rectify::RectifiedSetHeader& h = job->header;
              h.source_kind = "images";
              h.source = o->images;
              h.board = board;
              if (shared) h.cameras["camera"] = *shared;  // plain photos: one camera, id "camera"
              h.camera_source = shared ? "file" : "none";
              if (shared) h.options["camera_file"] = o->camera;
              job->inputs = rectify::inputs_from_images(o->images);
              for (auto& in : job->inputs) in.load.transfer = transfer;
            }
            rectify::RectifiedSetHeader& header = job->header;
            const double tpm = o->size > 0 ? o->size / sample->width() : (o->texels_per_mm > 0 ? o->texels_per_mm : 4.0);
            header.texture = {*sample, tpm};
            header.texture_format = o->format;
            if (o->no_refine) o->r.refine_corners = o->r.refine_homography = false;
            if (o->no_edge_shift) o->r.estimate_edge_shift = false;
            const nlohmann::json camera_file = header.options.value("camera_file", nlohmann::json());
            header.options = options_json(o->r);
            if (!camera_file.is_null()) header.options["camera_file"] = camera_file;
            rectify::BatchOptions b;
            b.threads = o->threads;
            b.force = o->force;
            b.max_view_deviation_deg = o->max_view_deviation;
            b.per_frame = o->per_frame;
            b.max_frame_deviation_px = o->max_frame_deviation;
            b.progress.enabled = !o->quiet;
            if (radiometry) {
              b.radiometry = &*radiometry;
              header.units = "reflectance";
              if (!header.radiometry.is_object()) header.radiometry = nlohmann::json::object();
              header.radiometry["normalisation"] = {{"file", o->radiometry}, {"model", *radiometry}};
            }
            if (header.units != "value" && header.texture_format != "exr")
              throw Error("rectify: textures in " + header.units + " (merged brackets are radiance per microsecond) "
                          "need float files: use --format exr");
            const truth::GroundTruth* truth = job->truth ? &*job->truth : nullptr;
            const auto summary = rectify::rectify_batch(job->inputs, header, o->out, o->r, b, truth);
            if (o->json)
              std::printf("%s\n", summary_json(summary, o->out, o->max_view_deviation, header).dump(2).c_str());
            else
              print_summary(summary, o->out, header, truth != nullptr, o->max_view_deviation);
            return 0;
          }};
}

}  // namespace btfkit::cli
