// btfkit sim: a capture session on the simulated rig, with ground truth; or, when the config has
// a calibration section, a calibration capture (photos of a target, the true camera and poses).
#include <cstdio>
#include <memory>

#include "cli/commands.hpp"
#include "cli/common_options.hpp"
#include "cli/format.hpp"
#include "core/json_io.hpp"
#include "sim/calibration_capture.hpp"
#include "sim/sim_capture.hpp"

namespace btfkit::cli {

Command add_sim_command(CLI::App& app) {
  struct Options {
    std::string out, config_file, material, family;
    int views = 0, lights = 0, width = 0, height = 0, threads = -1, bit_depth = 0,
        supersampling = 0;
    long seed = -1;
    double blur = -1, theta_max_views = -1, texels_per_mm = -1;
    bool no_noise = false, noise = false, quiet = false, truth_white = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* sub = app.add_subcommand(
      "sim", "Capture a session on the simulated rig (frames, journal, ground truth), or calibration photos "
             "of a target when the config has a calibration section");
  sub->add_option("--out", o->out, "Session (or calibration capture) directory to create")->required();
  sub->add_option("--config", o->config_file,
                  "JSON settings (docs/sim.md); options given here override it")
      ->check(CLI::ExistingFile);
  sub->add_option("--material", o->material, "Built-in material: pebbles, coins, cloth, white");
  sub->add_option("--views", o->views, "Number of view directions (default 12)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--view-theta-max", o->theta_max_views,
                  "Largest view angle from the normal, degrees (default 60)")
      ->check(CLI::Range(1.0, 85.0));
  sub->add_option("--lights", o->lights, "Number of dome LEDs (default 24)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--width", o->width, "Image width in pixels (default 640)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--height", o->height, "Image height in pixels (default 480)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--supersampling", o->supersampling, "Sub-samples per pixel side (default 4)")
      ->check(CLI::Range(1, 16));
  sub->add_option("--blur", o->blur, "Defocus blur sigma in pixels (default 0.5)")
      ->check(CLI::NonNegativeNumber);
  sub->add_flag("--no-noise", o->no_noise, "Switch shot and read noise off");
  sub->add_option("--bit-depth", o->bit_depth, "Stored frame depth: 8 or 16 (default 16)")
      ->check(CLI::IsMember({8, 16}));
  sub->add_option("--family", o->family, "AprilTag family of the board (default tag36h11)");
  sub->add_option("--texels-per-mm", o->texels_per_mm,
                  "Density of the ideal rectified textures (default 4)")
      ->check(CLI::PositiveNumber);
  sub->add_flag("--truth-white", o->truth_white,
               "Also store each lit frame's white reference (truth/white/: a perfect white diffuser's ideal texture)");
  sub->add_option("--seed", o->seed, "Noise and pose-jitter seed (default 1)")
      ->check(CLI::NonNegativeNumber);
  add_threads_option(sub, o->threads);
  sub->add_flag("--quiet,-q", o->quiet, "No progress output");

  return {sub, [o] {
            sim::SimConfig c;
            if (!o->config_file.empty()) {
              const nlohmann::json j = read_json_file(o->config_file);
              try {
                sim::update_from_json(c, j);
              } catch (const std::exception& e) {
                throw FileError(o->config_file, e.what());
              }
            }
            if (!o->material.empty()) c.material.name = o->material;
            if (o->views) c.views = {o->views, c.views.theta_max_deg > 0 ? c.views.theta_max_deg : 60, {}};
            if (o->theta_max_views > 0) c.views.theta_max_deg = o->theta_max_views, c.views.rings.clear();
            if (o->lights) c.dome.layout = {o->lights, c.dome.layout.theta_max_deg > 0 ? c.dome.layout.theta_max_deg : 75, {}};
            if (o->width) c.camera.width = o->width;
            if (o->height) c.camera.height = o->height;
            if (o->supersampling) c.camera.supersampling = o->supersampling;
            if (o->blur >= 0) c.camera.blur_sigma_px = o->blur;
            if (o->no_noise) c.sensor.noise = false;
            if (o->bit_depth) c.sensor.bit_depth = o->bit_depth;
            if (!o->family.empty()) c.board.family = o->family;
            if (o->texels_per_mm > 0) c.truth_texels_per_mm = o->texels_per_mm;
            if (o->truth_white) c.truth_white = true;
            if (o->seed >= 0) c.seed = std::uint64_t(o->seed);
            if (o->threads >= 0) c.threads = o->threads;
            ProgressOptions progress;
            progress.enabled = !o->quiet;
            if (c.calibration) {
              const auto s = sim::run_calibration_capture(c, o->out, progress);
              std::printf("btfkit sim: %d calibration photos (%s target, %s) in %s -> %s\n", s.photos, s.target.c_str(),
                          format_bytes(s.bytes).c_str(), format_duration(s.seconds).c_str(), o->out.c_str());
              return 0;
            }
            const auto s = sim::run_sim_capture(c, o->out, progress);
            std::printf("btfkit sim: %ld frames (%s, %s) in %s -> %s\n", s.captured,
                        c.material.name.c_str(), format_bytes(s.bytes).c_str(),
                        format_duration(s.seconds).c_str(), o->out.c_str());
            return 0;
          }};
}

}  // namespace btfkit::cli
