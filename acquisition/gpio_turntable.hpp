#pragma once
// The turntable as a stepper motor behind a step/dir driver (A4988, DRV8825, TMC2209 in step/dir
// mode, ...) on GPIO lines, with an optional enable line and an optional homing switch. Wiring
// and options: docs/dome-gpio.md.
//
// The position is kept as an integer step count modulo steps_per_rev, so angles never drift: the
// target of rotate_to(deg) is the absolute step round(deg / 360 * steps_per_rev) (mod a
// revolution), reached by the shorter way. Constant speed, no acceleration ramp.
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include <nlohmann/json_fwd.hpp>

#include "acquisition/gpio_lines.hpp"
#include "acquisition/turntable.hpp"

namespace btfkit::acquisition {

struct GpioTurntableOptions {
  std::string chip = "gpiochip0";
  std::string consumer = "btfkit-turntable";
  GpioLineSpec step_line;                  // required: one active pulse per (micro)step
  GpioLineSpec dir_line;                   // required
  std::optional<GpioLineSpec> enable_line;  // driver enable, active from construction to destruction
  bool enable_active_low = true;            // most drivers' pin is ~EN
  std::optional<GpioLineSpec> home_line;    // homing switch input; none: home() takes "here" as zero
  bool home_active_low = true;              // JSON "home_active": "low" | "high"
  int steps_per_rev = 3200;                 // of the table, microsteps and gearing included
  double speed_deg_s = 30;
  double home_speed_deg_s = 10;
  double pulse_us = 5;                      // step pulse width, and the dir-to-step setup time
  double max_homing_deg = 370;              // travel without the switch before home() fails
  int direction = 1;                        // +1: dir line active turns towards larger angles; -1
  double home_angle_deg = 0;                // the angle reported at the homing switch
  double settle_ms = 100;                   // wait after a move before rotate_to returns

  // Throws Error: missing step/dir line, non-positive counts or speeds, a speed so high that a
  // step period is shorter than two pulse widths, direction not +-1.
  void validate() const;
};

// JSON: {"chip", "consumer", "step_line", "dir_line", "enable_line", "enable_active_low",
// "home_line", "home_active", "steps_per_rev", "speed_deg_s", "home_speed_deg_s", "pulse_us",
// "max_homing_deg", "direction", "home_angle_deg", "settle_ms"}; lines are offsets (numbers) or
// names (strings). Unknown fields are errors; the result is validated.
GpioTurntableOptions parse_gpio_turntable_options(const nlohmann::json& j,
                                                  const std::string& context = "gpio turntable");
void from_json(const nlohmann::json& j, GpioTurntableOptions& options);  // context "gpio turntable"

class GpioTurntable final : public Turntable {
 public:
  // Requests the lines (step inactive, dir inactive, enable active). Throws GpioError naming the
  // chip and line, or Error for invalid options. `gpio` and `clock` must outlive the turntable.
  GpioTurntable(GpioBackend& gpio, GpioTurntableOptions options, GpioClock& clock = system_gpio_clock());
  ~GpioTurntable() override;  // disables the driver (enable line), releases the lines

  // With a home line: if the switch is active, steps backwards until it is not; then steps
  // forwards at home_speed_deg_s until it is active, which is home_angle_deg. Throws Error if the
  // switch does not change within max_homing_deg. Without one: the current position becomes
  // home_angle_deg.
  void home() override;
  // Error before home(). Checks stop_requested() (stop_signal.hpp) before every step and throws
  // Error when a stop was asked for; the position stays exact.
  void rotate_to(double deg) override;
  double angle_deg() const override;

  bool homed() const { return homed_; }
  std::int64_t position_steps() const { return position_; }  // 0 .. steps_per_rev-1
  // The step count rotate_to(deg) aims at: round(deg / 360 * steps_per_rev) mod steps_per_rev.
  std::int64_t target_steps(double deg) const;
  const GpioTurntableOptions& options() const { return options_; }

 private:
  void step(int sign, double speed_deg_s);
  bool home_active();
  void settle();

  GpioTurntableOptions options_;
  GpioClock& clock_;
  std::unique_ptr<GpioChip> chip_;
  std::unique_ptr<GpioOutput> step_, dir_, enable_;
  std::unique_ptr<GpioInput> home_;
  std::int64_t position_ = 0;
  bool homed_ = false;
  int dir_sign_ = 0;              // the sign the dir line is set for; 0: not yet set
  std::int64_t next_step_ns_ = 0;  // earliest start of the next step pulse
};

}  // namespace btfkit::acquisition
