#include "acquisition/gpio_turntable.hpp"

#include <cmath>

#include <nlohmann/json.hpp>

#include "acquisition/stop_signal.hpp"
#include "core/json_io.hpp"

namespace btfkit::acquisition {
using nlohmann::json;

namespace {

bool positive_finite(double v) { return std::isfinite(v) && v > 0; }

std::int64_t wrap_steps(std::int64_t steps, std::int64_t per_rev) {
  return ((steps % per_rev) + per_rev) % per_rev;
}

std::int64_t step_period_ns(double speed_deg_s, int steps_per_rev) {
  return std::llround(360e9 / (speed_deg_s * steps_per_rev));
}

}  // namespace

void GpioTurntableOptions::validate() const {
  if (!step_line.offset && step_line.name.empty()) throw Error("gpio turntable: step_line is required");
  if (!dir_line.offset && dir_line.name.empty()) throw Error("gpio turntable: dir_line is required");
  if (steps_per_rev < 1) throw Error("gpio turntable: steps_per_rev must be >= 1");
  if (!positive_finite(speed_deg_s) || !positive_finite(home_speed_deg_s))
    throw Error("gpio turntable: speed_deg_s and home_speed_deg_s must be > 0");
  if (!positive_finite(pulse_us)) throw Error("gpio turntable: pulse_us must be > 0");
  if (!positive_finite(max_homing_deg)) throw Error("gpio turntable: max_homing_deg must be > 0");
  if (direction != 1 && direction != -1) throw Error("gpio turntable: direction must be 1 or -1");
  if (!std::isfinite(home_angle_deg)) throw Error("gpio turntable: home_angle_deg must be finite");
  if (!(std::isfinite(settle_ms) && settle_ms >= 0)) throw Error("gpio turntable: settle_ms must be >= 0");
  const double pulse_ns = pulse_us * 1e3;
  for (double speed : {speed_deg_s, home_speed_deg_s})
    if (double(step_period_ns(speed, steps_per_rev)) < 2 * pulse_ns)
      throw Error("gpio turntable: " + std::to_string(speed) + " deg/s at " + std::to_string(steps_per_rev) +
                  " steps per revolution leaves less than two pulse widths (pulse_us) per step");
}

GpioTurntableOptions parse_gpio_turntable_options(const json& j, const std::string& context) {
  check_known_fields(j,
                        {"chip", "consumer", "step_line", "dir_line", "enable_line", "enable_active_low",
                         "home_line", "home_active", "steps_per_rev", "speed_deg_s", "home_speed_deg_s",
                         "pulse_us", "max_homing_deg", "direction", "home_angle_deg", "settle_ms"},
                        context);
  GpioTurntableOptions o;
  o.chip = json_field_or(j, "chip", o.chip, context);
  o.consumer = json_field_or(j, "consumer", o.consumer, context);
  o.step_line = json_field<GpioLineSpec>(j, "step_line", context);
  o.dir_line = json_field<GpioLineSpec>(j, "dir_line", context);
  if (j.contains("enable_line")) o.enable_line = json_field<GpioLineSpec>(j, "enable_line", context);
  o.enable_active_low = json_field_or(j, "enable_active_low", o.enable_active_low, context);
  if (j.contains("home_line")) o.home_line = json_field<GpioLineSpec>(j, "home_line", context);
  const std::string active = json_field_or<std::string>(j, "home_active", "low", context);
  if (active != "low" && active != "high")
    throw Error(context + ": field 'home_active' must be \"low\" or \"high\", not \"" + active + "\"");
  o.home_active_low = active == "low";
  o.steps_per_rev = json_field_or(j, "steps_per_rev", o.steps_per_rev, context);
  o.speed_deg_s = json_field_or(j, "speed_deg_s", o.speed_deg_s, context);
  o.home_speed_deg_s = json_field_or(j, "home_speed_deg_s", o.home_speed_deg_s, context);
  o.pulse_us = json_field_or(j, "pulse_us", o.pulse_us, context);
  o.max_homing_deg = json_field_or(j, "max_homing_deg", o.max_homing_deg, context);
  o.direction = json_field_or(j, "direction", o.direction, context);
  o.home_angle_deg = json_field_or(j, "home_angle_deg", o.home_angle_deg, context);
  o.settle_ms = json_field_or(j, "settle_ms", o.settle_ms, context);
  validate_in_context(o, context);
  return o;
}

void from_json(const json& j, GpioTurntableOptions& options) { options = parse_gpio_turntable_options(j); }

GpioTurntable::GpioTurntable(GpioBackend& gpio, GpioTurntableOptions options, GpioClock& clock)
    : options_(std::move(options)), clock_(clock) {
  options_.validate();
  chip_ = gpio.open_chip(options_.chip);
  DistinctLineResolver resolve(*chip_, "turntable");
  const unsigned step = resolve(options_.step_line, "step line");
  const unsigned dir = resolve(options_.dir_line, "dir line");
  std::optional<unsigned> enable, home;
  if (options_.enable_line) enable = resolve(*options_.enable_line, "enable line");
  if (options_.home_line) home = resolve(*options_.home_line, "home line");
  step_ = chip_->request_output(step, {options_.consumer, false, false});
  dir_ = chip_->request_output(dir, {options_.consumer, false, false});
  if (home) home_ = chip_->request_input(*home, {options_.consumer, options_.home_active_low, GpioEdges::none});
  if (enable) enable_ = chip_->request_output(*enable, {options_.consumer, options_.enable_active_low, true});
}

GpioTurntable::~GpioTurntable() {
  if (enable_) {
    try {
      enable_->set(false);
    } catch (...) {
      // Released below anyway.
    }
  }
}

std::int64_t GpioTurntable::target_steps(double deg) const {
  if (!std::isfinite(deg)) throw Error("gpio turntable: angle " + std::to_string(deg) + " is not finite");
  const std::int64_t n = options_.steps_per_rev;
  return wrap_steps(std::llround(std::fmod(deg, 360.0) / 360.0 * double(n)), n);
}

double GpioTurntable::angle_deg() const { return double(position_) * 360.0 / options_.steps_per_rev; }

bool GpioTurntable::home_active() { return home_->get(); }

void GpioTurntable::step(int sign, double speed_deg_s) {
  if (stop_requested())
    throw Error("gpio turntable: stopped by a signal at " + std::to_string(angle_deg()) + " deg");
  const std::int64_t pulse_ns = std::llround(options_.pulse_us * 1e3);
  if (sign != dir_sign_) {
    dir_->set(sign * options_.direction > 0);
    dir_sign_ = sign;
    next_step_ns_ = std::max(next_step_ns_, clock_.now_ns() + pulse_ns);  // dir setup time
  }
  clock_.sleep_until_ns(next_step_ns_);
  const std::int64_t start = clock_.now_ns();
  step_->set(true);
  clock_.sleep_ns(pulse_ns);
  step_->set(false);
  position_ = wrap_steps(position_ + sign, options_.steps_per_rev);
  next_step_ns_ = start + step_period_ns(speed_deg_s, options_.steps_per_rev);
}

void GpioTurntable::settle() {
  clock_.sleep_until_ns(next_step_ns_);  // the last step's period, then the settle time
  clock_.sleep_ns(std::llround(options_.settle_ms * 1e6));
}

void GpioTurntable::home() {
  homed_ = false;
  if (home_) {
    const auto limit = std::int64_t(std::ceil(options_.max_homing_deg / 360.0 * options_.steps_per_rev));
    const std::string limit_text = std::to_string(options_.max_homing_deg) + " deg";
    std::int64_t n = 0;
    for (; home_active(); ++n) {
      if (n == limit)
        throw Error("gpio turntable: homing: the home switch (" + home_->description() +
                    ") stayed active over " + limit_text + " backwards");
      step(-1, options_.home_speed_deg_s);
    }
    for (n = 0; !home_active(); ++n) {
      if (n == limit)
        throw Error("gpio turntable: homing: the home switch (" + home_->description() +
                    ") was not found within " + limit_text);
      step(+1, options_.home_speed_deg_s);
    }
  }
  position_ = target_steps(options_.home_angle_deg);
  homed_ = true;
  settle();
}

void GpioTurntable::rotate_to(double deg) {
  if (!homed_) throw Error("gpio turntable: rotate_to before home()");
  const std::int64_t n = options_.steps_per_rev;
  std::int64_t delta = target_steps(deg) - position_;
  if (delta > n / 2) delta -= n;
  if (delta < -((n - 1) / 2)) delta += n;  // exactly half a turn: forwards
  if (delta == 0) return;
  const int sign = delta > 0 ? 1 : -1;
  for (std::int64_t i = 0; i < std::abs(delta); ++i) step(sign, options_.speed_deg_s);
  settle();
}

}  // namespace btfkit::acquisition
