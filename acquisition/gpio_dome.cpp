#include "acquisition/gpio_dome.hpp"

#include <cmath>
#include <set>

#include <nlohmann/json.hpp>

#include "core/json_io.hpp"

namespace btfkit::acquisition {
using nlohmann::json;

void GpioDomeOptions::validate() const {
  if (leds.empty()) throw Error("gpio dome: no LEDs (\"leds\" is empty)");
  std::set<std::string> labels;
  for (const auto& led : leds)
    if (!labels.insert(led.label).second) throw Error("gpio dome: two LEDs labelled \"" + led.label + "\"");
  std::set<std::string> group_labels;
  for (const auto& g : groups) {
    if (!group_labels.insert(g.label).second)
      throw Error("gpio dome: two groups labelled \"" + g.label + "\"");
    if (g.leds.empty()) throw Error("gpio dome: group \"" + g.label + "\" has no LEDs");
    for (const auto& l : g.leds)
      if (!labels.count(l))
        throw Error("gpio dome: group \"" + g.label + "\" names an unknown LED \"" + l + "\"");
  }
  if (!(std::isfinite(settle_ms) && settle_ms >= 0)) throw Error("gpio dome: settle_ms must be >= 0");
  if (trigger && !(std::isfinite(trigger->pulse_us) && trigger->pulse_us > 0))
    throw Error("gpio dome: trigger.pulse_us must be > 0");
}

GpioDomeOptions parse_gpio_dome_options(const json& j, const std::string& context) {
  check_known_fields(j, {"chip", "consumer", "leds", "groups", "active_low", "settle_ms", "trigger", "strobe"},
                        context);
  GpioDomeOptions o;
  o.chip = json_field_or(j, "chip", o.chip, context);
  o.consumer = json_field_or(j, "consumer", o.consumer, context);
  o.active_low = json_field_or(j, "active_low", o.active_low, context);
  o.settle_ms = json_field_or(j, "settle_ms", o.settle_ms, context);
  const json& leds = j.contains("leds") ? j.at("leds") : json::array();
  if (!leds.is_array()) throw Error(context + ": field 'leds' must be an array");
  for (size_t i = 0; i < leds.size(); ++i) {
    const std::string where = context + ".leds[" + std::to_string(i) + "]";
    GpioDomeLed led;
    led.label = "led" + std::to_string(i);
    if (leds[i].is_object()) {
      check_known_fields(leds[i], {"label", "line"}, where);
      led.label = json_field_or(leds[i], "label", led.label, where);
      led.line = json_field<GpioLineSpec>(leds[i], "line", where);
    } else {
      try {
        led.line = leds[i].get<GpioLineSpec>();
      } catch (const Error& e) {
        throw Error(where + ": " + e.what());
      }
    }
    o.leds.push_back(led);
  }
  const json& groups = j.contains("groups") ? j.at("groups") : json::array();
  if (!groups.is_array()) throw Error(context + ": field 'groups' must be an array");
  for (size_t i = 0; i < groups.size(); ++i) {
    const std::string where = context + ".groups[" + std::to_string(i) + "]";
    check_known_fields(groups[i], {"label", "leds"}, where);
    o.groups.push_back({json_field<std::string>(groups[i], "label", where),
                        json_field<std::vector<std::string>>(groups[i], "leds", where)});
  }
  if (j.contains("trigger")) {
    const std::string where = context + ".trigger";
    const json& t = j.at("trigger");
    check_known_fields(t, {"line", "active_low", "pulse_us"}, where);
    GpioTriggerOptions trig;
    trig.line = json_field<GpioLineSpec>(t, "line", where);
    trig.active_low = json_field_or(t, "active_low", trig.active_low, where);
    trig.pulse_us = json_field_or(t, "pulse_us", trig.pulse_us, where);
    o.trigger = trig;
  }
  if (j.contains("strobe")) {
    const std::string where = context + ".strobe";
    const json& s = j.at("strobe");
    check_known_fields(s, {"line", "active_low"}, where);
    GpioStrobeOptions strobe;
    strobe.line = json_field<GpioLineSpec>(s, "line", where);
    strobe.active_low = json_field_or(s, "active_low", strobe.active_low, where);
    o.strobe = strobe;
  }
  validate_in_context(o, context);
  return o;
}

void from_json(const json& j, GpioDomeOptions& options) { options = parse_gpio_dome_options(j); }

GpioDome::GpioDome(GpioBackend& gpio, GpioDomeOptions options, GpioClock& clock)
    : options_(std::move(options)), clock_(clock) {
  options_.validate();
  chip_ = gpio.open_chip(options_.chip);

  // Resolve every line first, so a typo fails before any line is touched.
  DistinctLineResolver resolve(*chip_, "dome");
  std::vector<unsigned> led_offsets;
  for (const auto& led : options_.leds) led_offsets.push_back(resolve(led.line, "LED \"" + led.label + "\""));
  std::optional<unsigned> trigger_offset, strobe_offset;
  if (options_.trigger) trigger_offset = resolve(options_.trigger->line, "trigger line");
  if (options_.strobe) strobe_offset = resolve(options_.strobe->line, "strobe line");

  // Requesting with the initial value "off" drives the line off at once: this is the all-off at
  // start. A failure releases the lines already requested, each left off.
  for (unsigned offset : led_offsets)
    leds_.push_back(chip_->request_output(offset, {options_.consumer, options_.active_low, false}));
  if (trigger_offset)
    trigger_ = chip_->request_output(*trigger_offset, {options_.consumer, options_.trigger->active_low, false});
  if (strobe_offset)
    strobe_ = chip_->request_input(*strobe_offset, {options_.consumer, options_.strobe->active_low, GpioEdges::rising});

  if (options_.groups.empty()) {
    for (int i = 0; i < int(leds_.size()); ++i) members_.push_back({i});
  } else {
    for (const auto& g : options_.groups) {
      std::vector<int> m;
      for (const auto& l : g.leds)
        for (int i = 0; i < int(options_.leds.size()); ++i)
          if (options_.leds[size_t(i)].label == l) m.push_back(i);
      members_.push_back(std::move(m));
    }
  }
  registration_.emplace(*this);
}

GpioDome::~GpioDome() {
  all_off();
  registration_.reset();
}

int GpioDome::size() const { return int(members_.size()); }

void GpioDome::check_index(int led) const {
  if (led < 0 || led >= size())
    throw Error("gpio dome: no LED " + std::to_string(led) + " (the dome has " + std::to_string(size()) +
                (options_.groups.empty() ? " LEDs)" : " groups)"));
}

std::string GpioDome::label(int led) const {
  check_index(led);
  return options_.groups.empty() ? options_.leds[size_t(led)].label : options_.groups[size_t(led)].label;
}

std::vector<std::string> GpioDome::lines_of(int led) const {
  check_index(led);
  std::vector<std::string> lines;
  for (int i : members_[size_t(led)]) lines.push_back(leds_[size_t(i)]->description());
  return lines;
}

void GpioDome::switch_on(int led) {
  check_index(led);
  if (lit_.load() == led) return;
  try {
    if (const int old = lit_.load(); old >= 0) {
      for (int i : members_[size_t(old)]) leds_[size_t(i)]->set(false);
      lit_.store(-1);
    }
    for (int i : members_[size_t(led)]) leds_[size_t(i)]->set(true);
    lit_.store(led);
  } catch (...) {
    all_off();
    throw;
  }
  clock_.sleep_ns(std::llround(options_.settle_ms * 1e6));
}

void GpioDome::all_off() noexcept {
  for (auto& line : leds_) {
    try {
      line->set(false);
    } catch (...) {
      // Carry on with the other lines; the failed one was reported when it was last set.
    }
  }
  if (trigger_) {
    try {
      trigger_->set(false);
    } catch (...) {
    }
  }
  lit_.store(-1);
}

void GpioDome::signal_off() noexcept {
  for (auto& line : leds_) line->set_from_signal(false);
  if (trigger_) trigger_->set_from_signal(false);
  lit_.store(-1);
}

int GpioDome::lit() const { return lit_.load(); }

void GpioDome::trigger() {
  if (!trigger_) throw Error("gpio dome: no trigger line configured");
  trigger_->set(true);
  clock_.sleep_ns(std::llround(options_.trigger->pulse_us * 1e3));
  trigger_->set(false);
}

std::optional<std::int64_t> GpioDome::wait_strobe(std::int64_t timeout_ns) {
  if (!strobe_) throw Error("gpio dome: no strobe line configured");
  const std::int64_t deadline = clock_.now_ns() + timeout_ns;
  for (;;) {
    auto edge = strobe_->wait_edge(deadline - clock_.now_ns());
    if (!edge) return std::nullopt;
    if (edge->rising) return edge->t_ns;
    if (clock_.now_ns() >= deadline) return std::nullopt;
  }
}

}  // namespace btfkit::acquisition
