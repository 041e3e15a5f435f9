// btfkit calibrate lights: each LED's position (or direction) from its highlights on mirror spheres.
#include <cstdio>
#include <map>
#include <memory>

#include <nlohmann/json.hpp>

#include "calibration/light_calibration.hpp"
#include "cli/commands.hpp"
#include "cli/common_options.hpp"
#include "cli/transfer_option.hpp"
#include "core/atomic_file.hpp"
#include "core/error.hpp"
#include "core/json_io.hpp"
#include "core/session.hpp"
#include "rectify/batch.hpp"

namespace btfkit::cli {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

void print_lights(const calibration::LightCalibration& c, const fs::path& out) {
  std::printf("btfkit calibrate lights: %zu photos -> %s: %ld LEDs located (%ld positions, %ld directions only), %zu not\n",
              c.leds.size(), out.c_str(), c.located, c.positions, c.located - c.positions, c.leds.size() - size_t(c.located));
  std::printf("  board pose      corner RMS %.3f px (on the photos' median)\n", c.pose_rms_px);
  for (size_t k = 0; k < c.spheres.size(); ++k) {
    const auto& s = c.spheres[k];
    std::printf("  sphere %zu        centre (%.2f, %.2f, %.2f) mm, silhouette RMS %.3f px over %d edge points\n", k,
                s.sphere.centre.x(), s.sphere.centre.y(), s.sphere.centre.z(), s.silhouette_rms_px, s.edge_points);
  }
  for (const auto& why : c.spheres_left_out) std::printf("  left out        %s\n", why.c_str());
  for (const auto& l : c.leds) {
    if (l.position)
      std::printf("  LED %-4d %-20s (%.1f, %.1f, %.1f) mm +-%.1f, residual %.3f px, rays within %.2f mm", l.led,
                  l.photo.c_str(), l.position->x(), l.position->y(), l.position->z(), l.position_sigma_mm, l.residual_px,
                  l.ray_spread_mm);
    else if (l.located)
      std::printf("  LED %-4d %-20s direction (%.4f, %.4f, %.4f) (one highlight: no position%s)", l.led, l.photo.c_str(),
                  l.direction.x(), l.direction.y(), l.direction.z(),
                  l.from_nominal_deg ? ", placed at the nominal distance" : "");
    else
      std::printf("  LED %-4d %-20s not located", l.led, l.photo.c_str());
    if (l.from_nominal_deg) {
      std::printf("; from the nominal %.2f deg", *l.from_nominal_deg);
      if (l.from_nominal_mm) std::printf(", %.1f mm", *l.from_nominal_mm);
    }
    if (l.flagged) std::printf("  FLAGGED");
    std::printf("\n");
    for (const auto& note : l.notes) std::printf("             %s\n", note.c_str());
  }
  std::string flagged, missing;
  auto add = [](std::string& list, const std::string& item) { list += (list.empty() ? "" : ", ") + item; };
  for (const auto& l : c.leds) {
    if (l.flagged) add(flagged, std::to_string(l.led));
    if (!l.located) add(missing, l.photo);
  }
  if (!flagged.empty()) std::printf("  flagged LEDs    %s (see their notes)\n", flagged.c_str());
  if (!missing.empty()) std::printf("  not located     %s\n", missing.c_str());
}

}  // namespace

std::function<int()> add_calibrate_lights(CLI::App& calibrate) {
  struct Options {
    std::string images, board, camera, spheres, out, lp, transfer = "auto";
    int view = -1, threads = 0;
    bool json = false;
    calibration::LightCalibrationOptions c;
  };
  auto o = std::make_shared<Options>();
  CLI::App* sub = calibrate.add_subcommand("lights", "LED positions and directions from mirror spheres on the board");
  sub->add_option("--images", o->images,
                  "A folder or pattern of photos, one per LED (sorted names = LED order), or a capture session "
                  "(its journal says each frame's LED)")
      ->required();
  sub->add_option("--board", o->board, "Board file (default: a session's own)")->check(CLI::ExistingFile);
  sub->add_option("--camera", o->camera, "Camera model (btfkit calibrate camera; default: a session's own)")
      ->check(CLI::ExistingFile);
  sub->add_option("--spheres", o->spheres, "Sphere file: {\"radius_mm\": 12.7, \"count\": 2[, \"centres_mm\": [[x, y, z], ...]]}")
      ->required()
      ->check(CLI::ExistingFile);
  sub->add_option("--out", o->out, "lights.json to write (docs/formats.md)")->required();
  sub->add_option("--lp", o->lp, "Also a relight .lp file (directions)");
  sub->add_option("--view", o->view, "A session's view to use (default: the first with lit frames)");
  sub->add_option("--max-nominal-shift", o->c.max_nominal_shift_mm,
                  "Flag LEDs this far from their nominal position, mm (default 10)")->check(CLI::PositiveNumber);
  sub->add_option("--max-position-sigma", o->c.max_position_sigma_mm,
                  "Flag LEDs whose position is this uncertain (for 0.05 px of highlight error), mm (default 3)")
      ->check(CLI::PositiveNumber);
  add_transfer_option(sub, o->transfer);
  add_threads_option(sub, o->threads);
  sub->add_flag("--json", o->json, "Print lights.json on stdout too");
  return [o] {
    const json spheres = read_json_file(o->spheres);
    check_known_fields(spheres, {"radius_mm", "count", "centres_mm"}, o->spheres);
    o->c.spheres.radius_mm = json_field<double>(spheres, "radius_mm", o->spheres);
    o->c.spheres.count = json_field_or<int>(spheres, "count", 2, o->spheres);
    if (spheres.contains("centres_mm"))
      for (const auto& c : spheres["centres_mm"]) o->c.spheres.centres_mm.push_back(json_vec3_field(json{{"c", c}}, "c", o->spheres));
    o->c.threads = o->threads;
    std::vector<calibration::LightPhoto> photos;
    std::optional<Board> board;
    std::optional<CameraModel> camera;
    std::map<int, Eigen::Vector3d> nominal;
    if (!o->board.empty()) board = load_board(o->board);
    if (!o->camera.empty()) camera = read_json_file_as<CameraModel>(o->camera);
    const TransferCurve transfer = parse_transfer(o->transfer);
    std::optional<Session> session;  // the photos of a session read it when prepared
    long brackets = 0;
    if (fs::exists(fs::path(o->images) / "session.json")) {
      session = read_session(o->images);
      if (!board) board = session->board;
      calibration::SessionLightPhotos sp = calibration::session_light_photos(*session, o->view);
      const SessionCamera& cam = session->header.camera(sp.camera);
      if (!camera) camera = cam.model;
      for (auto& p : sp.photos)
        if (o->transfer != "auto") p.load.transfer = transfer;
      photos = std::move(sp.photos);
      nominal = std::move(sp.nominal);
      brackets = sp.brackets;
    } else {
      if (!board || !camera) throw Error("calibrate lights: photos need --board and --camera (a session has its own)");
      int led = 0;
      for (const auto& in : rectify::inputs_from_images(o->images))
        photos.push_back({in.path, in.path.filename().string(), led++, {transfer}, {}});
    }
    const calibration::LightCalibration c =
        calibration::calibrate_lights(photos, *board, *camera, o->c, nominal.empty() ? nullptr : &nominal);
    const json j = calibration::lights_json(c, o->c.spheres.radius_mm);
    if (!o->lp.empty()) write_file_atomically(o->lp, calibration::lights_lp(c));
    write_json_file(o->out, j);
    if (o->json)
      std::printf("%s\n", j.dump(2).c_str());
    else {
      print_lights(c, o->out);
      if (brackets > 0) std::printf("  brackets        %ld of the photos merged from their exposures (highlights unclipped)\n", brackets);
    }
    return c.located > 0 ? 0 : 1;
  };
}

}  // namespace btfkit::cli
