#pragma once
// The LED dome on GPIO lines (libgpiod 1.6, or any GpioBackend): one output line per LED, one LED
// (or one named group of LEDs) on at a time, an optional camera trigger output and an optional
// strobe input. Wiring and options: docs/dome-gpio.md.
//
// All-off guarantees: construction requests every line with the value "off" before anything else
// (a run killed by SIGKILL may have left an LED on); switch_on switches the previous LED or group
// off before the next one on; all_off() never throws; the destructor switches everything off
// before releasing the lines; while a StopSignalGuard lives (stop_signal.hpp) a signal switches
// every line off from the handler.
#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "acquisition/gpio_lines.hpp"
#include "acquisition/light_dome.hpp"
#include "acquisition/stop_signal.hpp"

namespace btfkit::acquisition {

struct GpioDomeLed {
  std::string label;  // unique; default "led<i>" (i: its place in `leds`)
  GpioLineSpec line;  // JSON: an offset (number) or a line name (string)
};

// LEDs switched together; with groups, the dome's LED indices are the groups, in order.
struct GpioDomeGroup {
  std::string label;                // unique among groups
  std::vector<std::string> leds;    // labels of GpioDomeLed; an LED may be in several groups
};

// A camera trigger output: trigger() drives it active for pulse_us.
struct GpioTriggerOptions {
  GpioLineSpec line;
  bool active_low = false;
  double pulse_us = 100;
};

// A camera strobe (exposure-active) input: wait_strobe() waits for its rising (logical) edge.
struct GpioStrobeOptions {
  GpioLineSpec line;
  bool active_low = false;
};

struct GpioDomeOptions {
  std::string chip = "gpiochip0";      // name, /dev path, number or label
  std::string consumer = "btfkit-dome";  // the requester's name shown by gpioinfo
  std::vector<GpioDomeLed> leds;       // at least one
  std::vector<GpioDomeGroup> groups;   // empty: each LED is one dome index
  bool active_low = false;             // for every LED line: true when an LED is on at low level
  double settle_ms = 20;               // wait after switching on, before switch_on returns
  std::optional<GpioTriggerOptions> trigger;
  std::optional<GpioStrobeOptions> strobe;

  // Throws Error: no LEDs, duplicate labels, a group naming an unknown LED, negative times.
  void validate() const;
};

// JSON (docs/dome-gpio.md): {"chip", "consumer", "leds": [{"label", "line"} or a bare line],
// "groups": [{"label", "leds": [labels]}], "active_low", "settle_ms",
// "trigger": {"line", "active_low", "pulse_us"}, "strobe": {"line", "active_low"}}.
// Absent fields keep their defaults; unknown fields are errors "<context>: unknown field 'x'".
// The result is validated.
GpioDomeOptions parse_gpio_dome_options(const nlohmann::json& j, const std::string& context = "gpio dome");
void from_json(const nlohmann::json& j, GpioDomeOptions& options);  // context "gpio dome"

class GpioDome final : public LightDome, public SignalOffTarget {
 public:
  // Opens the chip and requests every line, LEDs off. Throws GpioError naming the chip and line
  // (busy, unknown name, offset beyond the chip) or Error for invalid options. `gpio` and `clock`
  // must outlive the dome.
  GpioDome(GpioBackend& gpio, GpioDomeOptions options, GpioClock& clock = system_gpio_clock());
  ~GpioDome() override;  // all off, then release
  GpioDome(const GpioDome&) = delete;
  GpioDome& operator=(const GpioDome&) = delete;

  int size() const override;
  std::string label(int led) const override;
  // Switches the lit LED/group off, then `led`'s lines on, then waits settle_ms. Switching on the
  // LED already lit changes nothing and does not wait. On a failure everything is switched off
  // and GpioError thrown.
  void switch_on(int led) override;
  void all_off() noexcept override;
  int lit() const override;
  void signal_off() noexcept override;  // SignalOffTarget: every output line off

  // The lines behind dome index `led` ("gpiochip0 line 4 \"LED4\""), for `btfkit dome test`.
  std::vector<std::string> lines_of(int led) const;

  bool has_trigger() const { return trigger_ != nullptr; }
  // One pulse of trigger.pulse_us on the trigger line; Error without one.
  void trigger();
  bool has_strobe() const { return strobe_ != nullptr; }
  // The timestamp (ns, the kernel's event clock) of the next rising strobe edge (queued since the
  // previous call, or arriving within timeout_ns), or empty on timeout. Error without a strobe.
  std::optional<std::int64_t> wait_strobe(std::int64_t timeout_ns);

  const GpioDomeOptions& options() const { return options_; }

 private:
  void check_index(int led) const;

  GpioDomeOptions options_;
  GpioClock& clock_;
  std::unique_ptr<GpioChip> chip_;
  std::vector<std::unique_ptr<GpioOutput>> leds_;  // as options_.leds; never resized once built
  std::vector<std::vector<int>> members_;          // dome index -> indices into leds_
  std::unique_ptr<GpioOutput> trigger_;
  std::unique_ptr<GpioInput> strobe_;
  std::atomic<int> lit_{-1};
  std::optional<SignalOffRegistration> registration_;  // last: after every line exists
};

}  // namespace btfkit::acquisition
