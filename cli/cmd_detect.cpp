// btfkit detect: what the tag detector sees in photos (rectify/tag_report), the command to run
// first when a board does not work.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli/commands.hpp"
#include "cli/transfer_option.hpp"
#include "core/atomic_file.hpp"
#include "core/error.hpp"
#include "core/json_io.hpp"
#include "rectify/tag_report.hpp"
#include "rectify/tag_report_drawing.hpp"

namespace btfkit::cli {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

struct DetectCommandOptions {
  std::vector<std::string> images;
  std::string board, camera, draw, transfer = "auto";
  rectify::TagReportOptions report;
  bool json = false;
};

json points_json(const std::array<Eigen::Vector2d, 4>& p) {
  json a = json::array();
  for (const auto& q : p) a.push_back({q.x(), q.y()});
  return a;
}

json report_json(const std::string& image, const std::string& decoded, const rectify::TagReport& r) {
  json tags = json::array();
  for (const auto& t : r.tags) {
    json j = {{"id", t.id},
              {"hamming", t.hamming},
              {"decision_margin", t.decision_margin},
              {"decoded_well", t.decoded_well},
              {"detector_px", points_json(t.detector_px)},
              {"refined_px", t.refined_px ? points_json(*t.refined_px) : json(nullptr)}};
    if (r.with_board) {
      j["on_board"] = t.on_board;
      j["used"] = t.used;
      j["note"] = t.note;
      j["residual_px"] = t.used ? json(t.residual_px) : json(nullptr);
      j["edge_shift_px"] = t.edge_shift_px ? json(*t.edge_shift_px) : json(nullptr);
    } else {
      j["line_rms_px"] = t.line_rms_px;
    }
    tags.push_back(j);
  }
  json out = {{"image", image}, {"width", r.width}, {"height", r.height}, {"decoded", decoded},
              {"family", r.family}, {"tags", tags}};
  if (r.with_board)
    out["board"] = {{"verdict", r.quality.accepted ? "accepted" : "rejected"},
                    {"reason", r.quality.reason},
                    {"tags_used", r.quality.tags_used},
                    {"missing", r.missing},
                    {"rms_px", r.quality.rms_px},
                    {"rms_dlt_px", r.quality.rms_dlt_px},
                    {"edge_shift_px", r.quality.edge_shift_px},
                    {"edge_shift_range_px", r.quality.edge_shift_range_px},
                    {"homography", r.homography ? json_mat3(*r.homography) : json(nullptr)}};
  return out;
}

void print_report(const std::string& image, const std::string& decoded, const rectify::TagReport& r) {
  std::printf("%s: %dx%d, decoded as %s, %s: %zu tag%s detected", image.c_str(), r.width, r.height, decoded.c_str(),
              r.family.c_str(), r.tags.size(), r.tags.size() == 1 ? "" : "s");
  if (r.with_board) {
    std::printf("; rectify would %s it", r.quality.accepted ? "accept" : "reject");
    if (r.quality.accepted)
      std::printf(" (%d tags used, corner RMS %.4f px after refinement, %.4f px by DLT; edge shift median %+.3f px)",
                  r.quality.tags_used, r.quality.rms_px, r.quality.rms_dlt_px, r.quality.edge_shift_px);
    else
      std::printf(": %s", r.quality.reason.c_str());
  }
  std::printf("\n");
  if (r.tags.empty()) {
    std::printf("  no %s tags found: is it the board's family, in focus, lit, and is each tag's white border visible?\n",
                r.family.c_str());
    return;
  }
  std::printf("  %4s %4s %7s  %-20s %-20s %s\n", "id", "bits", "margin", "first corner (det.)", "refined",
              r.with_board ? "max residual, edge shift / note" : "line RMS");
  for (const auto& t : r.tags) {
    char det[32], ref[32] = "-";
    std::snprintf(det, sizeof det, "(%.2f, %.2f)", t.detector_px[0].x(), t.detector_px[0].y());
    if (t.refined_px) std::snprintf(ref, sizeof ref, "(%.3f, %.3f)", (*t.refined_px)[0].x(), (*t.refined_px)[0].y());
    std::string last;
    if (r.with_board)
      if (t.used) {
        char buf[64];
        std::snprintf(buf, sizeof buf, "%.4f px, %+.3f px", *std::max_element(t.residual_px.begin(), t.residual_px.end()),
                      t.edge_shift_px.value_or(0.0));
        last = buf;
      } else {
        last = t.note;
      }
    else
      last = t.refined_px ? std::to_string(t.line_rms_px).substr(0, 6) + " px" : "edges not measured";
    std::printf("  %4d %4d %7.1f  %-20s %-20s %s%s\n", t.id, t.hamming, t.decision_margin, det, ref, last.c_str(),
                t.decoded_well ? "" : " (weak decode)");
  }
  if (!r.missing.empty()) {
    std::printf("  board tags not detected:");
    for (int id : r.missing) std::printf(" %d", id);
    std::printf("\n");
  }
}

}  // namespace

Command add_detect_command(CLI::App& app) {
  auto o = std::make_shared<DetectCommandOptions>();
  CLI::App* sub = app.add_subcommand(
      "detect", "The AprilTags in photos: ids, decode quality, detector and refined corners; with a board, the homography");
  sub->add_option("IMAGE", o->images, "Photos to look at")->required();
  sub->add_option("--board", o->board, "Board file: which tags belong, the homography, residuals and rectify's verdict");
  sub->add_option("--camera", o->camera, "Camera model JSON (lens distortion); without, edges are fitted as straight lines");
  sub->add_option("--family", o->report.family, "Tag family without a board (default tag36h11)");
  add_transfer_option(sub, o->transfer);
  sub->add_option("--decimate", o->report.rectify.detector.decimate, "AprilTag quad_decimate (default 4)")
      ->check(CLI::Range(1.0, 8.0));
  sub->add_option("--max-hamming", o->report.rectify.detector.max_hamming, "Weak decode beyond this many corrected bits (default 1)")
      ->check(CLI::Range(0, 3));
  sub->add_option("--min-margin", o->report.rectify.detector.min_decision_margin, "Weak decode below this decision margin (default 20)")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--draw", o->draw,
                  "Draw the tags over the photo: a PNG file for one photo; for several, a directory of <name>.png");
  sub->add_flag("--json", o->json, "Machine-readable report on stdout");
  return {sub, [o] {
            const TransferCurve transfer = parse_transfer(o->transfer);
            std::optional<Board> board;
            std::optional<CameraModel> camera;
            if (!o->board.empty()) board = load_board(o->board);
            if (!o->camera.empty()) camera = read_json_file_as<CameraModel>(o->camera);
            const bool draw_dir = !o->draw.empty() && o->images.size() > 1;
            if (!o->draw.empty() && !draw_dir && fs::path(o->draw).extension() != ".png")
              throw Error("detect: --draw takes a .png file for one photo (got '" + o->draw + "')");
            if (draw_dir) fs::create_directories(o->draw);
            json all = json::array();
            int failed = 0;
            for (const std::string& image : o->images) {
              Image photo;
              try {
                photo = load_image(image, {transfer});
              } catch (const std::exception& e) {
                std::fprintf(stderr, "btfkit: error: %s\n", e.what());
                all.push_back({{"image", image}, {"error", e.what()}});
                ++failed;
                continue;
              }
              const CameraModel* cam = camera ? &*camera : nullptr;
              if (cam && (cam->width != photo.width || cam->height != photo.height))
                throw Error("detect: " + image + " is " + std::to_string(photo.width) + "x" + std::to_string(photo.height) +
                            " but the camera model is " + std::to_string(cam->width) + "x" + std::to_string(cam->height));
              const rectify::TagReport r = rectify::detect_tags(photo, board ? &*board : nullptr, cam, o->report);
              const std::string decoded = describe_decoding(photo.meta);
              if (r.tags.empty()) ++failed;
              if (o->json)
                all.push_back(report_json(image, decoded, r));
              else
                print_report(image, decoded, r);
              if (!o->draw.empty()) {
                const fs::path out = draw_dir ? fs::path(o->draw) / (fs::path(image).stem().string() + ".png") : fs::path(o->draw);
                const Image picture = rectify::draw_tag_report(photo, r, board ? &*board : nullptr, cam);
                write_atomically(out, [&](const fs::path& tmp) { save_image(picture, tmp, {.depth = PixelDepth::U8}); });
              }
            }
            if (o->json) std::printf("%s\n", json{{"images", all}}.dump(2).c_str());
            if (failed && !o->json)
              std::fprintf(stderr, "btfkit detect: %d of %zu photo%s without tags or unreadable\n", failed, o->images.size(),
                           o->images.size() == 1 ? "" : "s");
            return failed ? 1 : 0;
          }};
}

}  // namespace btfkit::cli
