#pragma once
// Each subcommand registers itself on the CLI11 app and returns the function that runs it.
#include <functional>

#include <CLI/CLI.hpp>

namespace btfkit::cli {

struct Command {
  CLI::App* app;            // the subcommand, with its options
  std::function<int()> run;  // called when it was chosen; returns the exit code
};

Command add_sim_command(CLI::App& app);
Command add_info_command(CLI::App& app);
Command add_rectify_command(CLI::App& app);
Command add_detect_command(CLI::App& app);
Command add_calibrate_command(CLI::App& app);
// `btfkit calibrate radiometry`, a subcommand of calibrate: returns its runner.
std::function<int()> add_calibrate_radiometry(CLI::App& calibrate);
// `btfkit calibrate lights`, likewise.
std::function<int()> add_calibrate_lights(CLI::App& calibrate);
Command add_hdr_command(CLI::App& app);
Command add_build_command(CLI::App& app);
Command add_synth_command(CLI::App& app);
Command add_eval_command(CLI::App& app);
Command add_render_command(CLI::App& app);
Command add_report_command(CLI::App& app);
Command add_capture_command(CLI::App& app);
Command add_devices_command(CLI::App& app);
Command add_dome_command(CLI::App& app);

}  // namespace btfkit::cli
