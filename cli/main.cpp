// btfkit: one command, a subcommand per job. Errors print one line "btfkit: error: ..." and exit 1.
#include <csignal>
#include <cstdio>
#include <exception>

#include "cli/commands.hpp"
#include "cli/common_options.hpp"
#include "cli/distribution.hpp"
#include "cli/invocation.hpp"

int main(int argc, char** argv) {
  // btfkit-mpi: MPI is set up before anything else (one process for btfkit).
  const btfkit::cli::Distribution& processes = btfkit::cli::distribution();
  btfkit::cli::set_invocation(argc, argv);
  // Over a file-size limit (ulimit -f) a write then fails with EFBIG, which becomes the one-line
  // error and removes its temporary file, instead of the default: killed, temporaries left.
  std::signal(SIGXFSZ, SIG_IGN);
  CLI::App app{"btfkit: run BTF capture rigs, rectify their photos and build TensorTextures models"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "btfkit 0.1.0");
  const btfkit::cli::Command commands[] = {btfkit::cli::add_sim_command(app),
                                           btfkit::cli::add_capture_command(app),
                                           btfkit::cli::add_devices_command(app),
                                           btfkit::cli::add_dome_command(app),
                                           btfkit::cli::add_calibrate_command(app),
                                           btfkit::cli::add_hdr_command(app),
                                           btfkit::cli::add_detect_command(app),
                                           btfkit::cli::add_rectify_command(app),
                                           btfkit::cli::add_build_command(app),
                                           btfkit::cli::add_synth_command(app),
                                           btfkit::cli::add_eval_command(app),
                                           btfkit::cli::add_render_command(app),
                                           btfkit::cli::add_report_command(app),
                                           btfkit::cli::add_info_command(app)};
  if (argc < 2) {  // no subcommand: show what there is rather than a bare complaint
    std::fprintf(stderr, "%s", app.help().c_str());
    return 2;
  }
  try {
    app.parse(argc, argv);
    btfkit::cli::refuse_non_finite_numbers(app);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  try {
    if (processes.size > 1 && !app.got_subcommand("build"))
      throw std::runtime_error("btfkit-mpi runs 'build' across processes; run the other commands with btfkit");
    for (const auto& c : commands)
      if (c.app->parsed()) return c.run();
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "btfkit: error: %s\n", e.what());
    if (processes.size > 1) processes.abort(1);  // the others would wait for this one forever
    return 1;
  }
}
