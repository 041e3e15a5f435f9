// btfkit dome test | off: walk a real rig's LEDs one by one, or switch every line off by hand
// (after a run killed with SIGKILL, say).
#include <chrono>
#include <cstdio>
#include <memory>
#include <thread>

#include "acquisition/rig_devices.hpp"
#include "acquisition/stop_signal.hpp"
#include "cli/commands.hpp"
#include "core/error.hpp"

namespace btfkit::cli {

Command add_dome_command(CLI::App& app) {
  struct Options {
    std::string rig;
    int on_ms = 500;
  };
  auto o = std::make_shared<Options>();
  CLI::App* sub = app.add_subcommand("dome", "Work the LED dome of a rig by hand: test (each LED in turn) or off");
  sub->require_subcommand(1);
  CLI::App* test = sub->add_subcommand("test", "Switch each LED on in turn, naming it and its GPIO lines, then all off");
  test->add_option("--rig", o->rig, "Rig file (a real rig)")->required()->check(CLI::ExistingFile);
  test->add_option("--on-ms", o->on_ms, "How long each LED stays on, milliseconds (default 500)")->check(CLI::Range(1, 60000));
  CLI::App* off = sub->add_subcommand("off", "Switch every LED line of the dome off");
  off->add_option("--rig", o->rig, "Rig file (a real rig)")->required()->check(CLI::ExistingFile);
  return {sub, [o, test] {
            const acquisition::RigFile rig = acquisition::read_rig_file(o->rig);
            if (rig.sim) throw FileError(o->rig, "a simulated rig has no dome lines to switch");
            const acquisition::StopSignalGuard signals;  // Ctrl-C: lines off at once, then stop
            acquisition::RealRig real(rig, true);           // opening switches every line off
            acquisition::GpioDome& dome = real.dome();
            if (!test->parsed()) {
              std::printf("btfkit dome off: %d LEDs of %s off\n", dome.size(), rig.name.c_str());
              return 0;
            }
            for (int led = 0; led < dome.size() && !acquisition::stop_requested(); ++led) {
              std::string lines;
              for (const auto& l : dome.lines_of(led)) lines += (lines.empty() ? "" : ", ") + l;
              std::printf("LED %d/%d  %-10s %s\n", led + 1, dome.size(), dome.label(led).c_str(), lines.c_str());
              std::fflush(stdout);
              dome.switch_on(led);
              std::this_thread::sleep_for(std::chrono::milliseconds(o->on_ms));
            }
            dome.all_off();
            std::printf("all off%s\n", acquisition::stop_requested() ? " (interrupted)" : "");
            return acquisition::stop_requested() ? 128 + acquisition::stop_signal_number() : 0;
          }};
}

}  // namespace btfkit::cli
