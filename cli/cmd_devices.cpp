// btfkit devices: what this machine offers a rig: V4L2 cameras with their formats and controls,
// GPIO chips with their lines.
#include <cstdio>
#include <memory>

#include <nlohmann/json.hpp>

#include "acquisition/gpio_lines.hpp"
#include "acquisition/v4l2_camera.hpp"
#include "cli/commands.hpp"

namespace btfkit::cli {

Command add_devices_command(CLI::App& app) {
  auto json = std::make_shared<bool>(false);
  CLI::App* sub = app.add_subcommand("devices", "List V4L2 cameras (formats, sizes, controls) and GPIO chips (lines)");
  sub->add_flag("--json", *json, "Machine-readable list on stdout");
  return {sub, [json] {
            const auto cams = acquisition::list_v4l2_devices();
            const auto chips = acquisition::list_gpio_chips();
            if (*json) {
              nlohmann::json j = {{"v4l2", nlohmann::json::array()}, {"gpio", nlohmann::json::array()}};
              for (const auto& d : cams) {
                nlohmann::json formats = nlohmann::json::array(), controls = nlohmann::json::array();
                for (const auto& f : d.formats) {
                  nlohmann::json sizes = nlohmann::json::array();
                  for (const auto& s : f.sizes)
                    sizes.push_back({{"width", s.width}, {"height", s.height}, {"range", s.range}, {"intervals_s", s.intervals_s}});
                  formats.push_back({{"fourcc", f.fourcc}, {"description", f.description}, {"supported", f.supported}, {"sizes", sizes}});
                }
                for (const auto& c : d.controls)
                  controls.push_back({{"id", c.id}, {"name", c.name}, {"min", c.minimum}, {"max", c.maximum},
                                      {"step", c.step}, {"default", c.default_value}, {"value", c.value}});
                j["v4l2"].push_back({{"path", d.path}, {"card", d.card}, {"driver", d.driver}, {"bus_info", d.bus_info},
                                     {"serial", d.serial}, {"can_capture", d.can_capture}, {"error", d.error},
                                     {"formats", formats}, {"controls", controls}});
              }
              for (const auto& c : chips) {
                nlohmann::json lines = nlohmann::json::array();
                for (const auto& l : c.lines)
                  lines.push_back({{"offset", l.offset}, {"name", l.name}, {"consumer", l.consumer}, {"output", l.output},
                                   {"active_low", l.active_low}, {"used", l.used}});
                j["gpio"].push_back({{"name", c.name}, {"label", c.label}, {"lines", lines}});
              }
              std::printf("%s\n", j.dump(2).c_str());
              return 0;
            }
            std::printf("V4L2 cameras: %zu\n", cams.size());
            for (const auto& d : cams) {
              if (!d.error.empty()) {
                std::printf("  %s: %s\n", d.path.c_str(), d.error.c_str());
                continue;
              }
              std::printf("  %s  \"%s\" (%s, %s%s%s)%s\n", d.path.c_str(), d.card.c_str(), d.driver.c_str(), d.bus_info.c_str(),
                          d.serial.empty() ? "" : ", serial ", d.serial.c_str(), d.can_capture ? "" : "  [not a capture device]");
              for (const auto& f : d.formats) {
                std::printf("    %-5s %-24s%s", f.fourcc.c_str(), f.description.c_str(), f.supported ? "" : " (not supported)");
                for (const auto& s : f.sizes) std::printf(" %dx%d", s.width, s.height);
                std::printf("\n");
              }
              for (const auto& c : d.controls)
                std::printf("    control %-28s %lld .. %lld step %lld, default %lld, now %lld\n", c.name.c_str(), (long long)c.minimum,
                            (long long)c.maximum, (long long)c.step, (long long)c.default_value, (long long)c.value);
            }
            std::printf("GPIO chips: %zu\n", chips.size());
            for (const auto& c : chips) {
              std::printf("  %s \"%s\", %zu lines\n", c.name.c_str(), c.label.c_str(), c.lines.size());
              for (const auto& l : c.lines)
                std::printf("    %3u %-20s %s%s%s\n", l.offset, l.name.empty() ? "-" : l.name.c_str(), l.output ? "output" : "input",
                            l.active_low ? ", active-low" : "", l.used ? (", used by \"" + l.consumer + "\"").c_str() : "");
            }
            return 0;
          }};
}

}  // namespace btfkit::cli
