// btfkit capture: run a rig file's plan into a session directory, or --resume one.
#include <cstdio>
#include <memory>

#include <nlohmann/json.hpp>

#include "acquisition/capture_session.hpp"
#include "acquisition/rig_devices.hpp"
#include "acquisition/rig_file.hpp"
#include "acquisition/stop_signal.hpp"
#include "cli/commands.hpp"
#include "cli/format.hpp"
#include "core/error.hpp"
#include "sim/sim_capture.hpp"

namespace btfkit::cli {

Command add_capture_command(CLI::App& app) {
  struct Options {
    std::string rig, out;
    bool resume = false, quiet = false, json = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* sub = app.add_subcommand("capture", "Capture a session on a rig (real or simulated), or resume one");
  sub->add_option("--rig", o->rig, "Rig file (docs/acquisition.md; examples/rigs/)")->required()->check(CLI::ExistingFile);
  sub->add_option("--out", o->out, "Session directory to create (or, with --resume, to continue)")->required();
  sub->add_flag("--resume", o->resume, "Continue an interrupted session: verify what is there, take what is missing");
  sub->add_flag("--quiet,-q", o->quiet, "No progress output");
  sub->add_flag("--json", o->json, "Machine-readable summary on stdout");
  return {sub, [o] {
            const acquisition::RigFile rig = acquisition::read_rig_file(o->rig);
            // SIGINT/SIGTERM: LEDs off at once, then the frames taken are stored and the run ends.
            const acquisition::StopSignalGuard signals;
            ProgressOptions progress;
            progress.enabled = !o->quiet;
            acquisition::CaptureSummary s;
            if (rig.sim) {
              sim::SimConfig c;
              sim::update_from_json(c, *rig.sim);
              if (!rig.sim->contains("rig_name")) c.rig_name = rig.name;  // the rig file names the rig
              sim::SimRunOptions run;
              run.resume = o->resume;
              run.exposures_us = rig.plan.exposures_us;
              run.dark_frames = rig.plan.dark_frames;
              run.stop_requested = acquisition::stop_requested;
              s = sim::run_sim_capture(c, o->out, progress, run);
            } else {
              acquisition::RealRig real(rig);
              acquisition::CaptureOptions co;
              co.resume = o->resume;
              co.progress = progress;
              co.stop_requested = acquisition::stop_requested;
              co.writer.format.depth = rig.cameras.front().bit_depth == 8 ? PixelDepth::U8 : PixelDepth::U16;
              co.writer.format.transfer = Transfer::Linear;
              s = acquisition::run_capture(real.devices(), acquisition::real_rig_header(rig), *rig.board,
                                           acquisition::real_rig_plan(rig), o->out, co);
            }
            if (o->json) {
              const nlohmann::json j = {{"out", o->out},          {"planned", s.planned},   {"already_present", s.already_present},
                                        {"captured", s.captured}, {"retaken", s.retaken},   {"stopped", s.stopped},
                                        {"seconds", s.seconds},   {"bytes", s.bytes},       {"writer_blocked_s", s.writer.blocked_s},
                                        {"writer_max_queued", s.writer.max_queued},
                                        {"lights_off_at_end", s.lit_at_end < 0}};
              std::printf("%s\n", j.dump(2).c_str());
            } else {
              std::printf("btfkit capture: %s -> %s\n", rig.name.c_str(), o->out.c_str());
              std::printf("  frames     %ld taken, %ld already there, %ld of %ld planned%s\n", s.captured, s.already_present,
                          s.captured + s.already_present, s.planned, s.stopped ? " (stopped: resume with --resume)" : "");
              std::printf("  retaken    %ld (timeouts, dropped frames)\n", s.retaken);
              std::printf("  time       %s (%.1f frames/s); writer waited %s for the disk\n", format_duration(s.seconds).c_str(),
                          s.seconds > 0 ? double(s.captured) / s.seconds : 0.0, format_duration(s.writer.blocked_s).c_str());
              std::printf("  disk       %s\n", format_bytes(s.bytes).c_str());
            }
            return s.stopped ? 128 + acquisition::stop_signal_number() : 0;
          }};
}

}  // namespace btfkit::cli
