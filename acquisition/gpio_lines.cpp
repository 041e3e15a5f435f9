#include "acquisition/gpio_lines.hpp"

#include <gpiod.h>
#include <time.h>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <limits>

#include <nlohmann/json.hpp>

#include "acquisition/camera.hpp"

namespace btfkit::acquisition {
using nlohmann::json;

std::string gpio_line_description(const std::string& chip, unsigned offset,
                                  const std::string& line_name) {
  std::string s = chip + " line " + std::to_string(offset);
  if (!line_name.empty()) s += " \"" + line_name + "\"";
  return s;
}

GpioError gpio_error(const std::string& where, const std::string& what, int errnum) {
  return GpioError(where + ": " + what + ": " + std::strerror(errnum));
}

std::string GpioLineSpec::to_string() const {
  return offset ? std::to_string(*offset) : "\"" + name + "\"";
}

void from_json(const json& j, GpioLineSpec& spec) {
  spec = GpioLineSpec{};
  if (j.is_number_unsigned() && j.get<std::uint64_t>() <= std::numeric_limits<unsigned>::max()) {
    spec.offset = j.get<unsigned>();
  } else if (j.is_string() && !j.get<std::string>().empty()) {
    spec.name = j.get<std::string>();
  } else {
    throw Error("a GPIO line is an offset (a number >= 0) or a line name (a string), not " + j.dump());
  }
}

void to_json(json& j, const GpioLineSpec& spec) {
  if (spec.offset)
    j = *spec.offset;
  else
    j = spec.name;
}

unsigned resolve_line(const GpioChip& chip, const GpioLineSpec& spec, const std::string& role) {
  if (spec.offset) {
    if (*spec.offset >= chip.num_lines())
      throw GpioError(chip.name() + ": " + role + ": no line " + std::to_string(*spec.offset) +
                      " (the chip has lines 0.." + std::to_string(chip.num_lines() - 1) + ")");
    return *spec.offset;
  }
  if (auto offset = chip.find_line(spec.name)) return *offset;
  throw GpioError(chip.name() + ": " + role + ": no line named \"" + spec.name +
                  "\" (`btfkit devices` lists the chips and their line names)");
}

unsigned DistinctLineResolver::operator()(const GpioLineSpec& spec, const std::string& role) {
  const unsigned offset = resolve_line(chip_, spec, role);
  for (unsigned u : used_)
    if (u == offset)
      throw GpioError(gpio_line_description(chip_.name(), offset, chip_.line_name(offset)) + ": " + role +
                      ": the line is used twice in the " + device_ + " options");
  used_.push_back(offset);
  return offset;
}

// ---- libgpiod 1.6 -------------------------------------------------------------------------

namespace {

using ChipHandle = std::shared_ptr<gpiod_chip>;

std::string str_or_empty(const char* s) { return s ? s : ""; }

// The line's current name and consumer as the kernel reports them.
std::string line_label(gpiod_chip* chip, gpiod_line* line) {
  return gpio_line_description(str_or_empty(gpiod_chip_name(chip)), gpiod_line_offset(line),
                               str_or_empty(gpiod_line_name(line)));
}

// A request failure; for EBUSY, who holds the line.
GpioError request_error(gpiod_chip* chip, gpiod_line* line, const std::string& what, int err) {
  std::string where = line_label(chip, line);
  if (err == EBUSY && gpiod_line_update(line) == 0 && gpiod_line_consumer(line))
    return GpioError(where + ": " + what + ": " + std::strerror(err) + " (used by \"" +
                     gpiod_line_consumer(line) + "\")");
  return gpio_error(where, what, err);
}

int request_flags(bool active_low) { return active_low ? GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW : 0; }

class LibgpiodOutput final : public GpioOutput {
 public:
  LibgpiodOutput(ChipHandle chip, gpiod_line* line)
      : chip_(std::move(chip)), line_(line), description_(line_label(chip_.get(), line)) {}
  ~LibgpiodOutput() override { gpiod_line_release(line_); }
  void set(bool active) override {
    if (gpiod_line_set_value(line_, active ? 1 : 0) < 0)
      throw gpio_error(description_, active ? "set active" : "set inactive", errno);
  }
  // libgpiod 1.6.3 gpiod_line_set_value: a one-line bulk on the stack, two checks of the line's
  // state, memset, one ioctl(GPIOHANDLE_SET_LINE_VALUES_IOCTL) on the request fd, a store of the
  // value. No allocation, no locks, no stdio. errno may change; the handler restores it.
  void set_from_signal(bool active) noexcept override { gpiod_line_set_value(line_, active ? 1 : 0); }
  std::string description() const override { return description_; }

 private:
  ChipHandle chip_;
  gpiod_line* line_;
  std::string description_;
};

class LibgpiodInput final : public GpioInput {
 public:
  LibgpiodInput(ChipHandle chip, gpiod_line* line, bool edges)
      : chip_(std::move(chip)), line_(line), edges_(edges),
        description_(line_label(chip_.get(), line)) {}
  ~LibgpiodInput() override { gpiod_line_release(line_); }
  bool get() override {
    const int v = gpiod_line_get_value(line_);
    if (v < 0) throw gpio_error(description_, "read value", errno);
    return v != 0;
  }
  std::optional<GpioEdge> wait_edge(std::int64_t timeout_ns) override {
    if (!edges_) throw GpioError(description_ + ": wait for an edge: the line was requested without edge events");
    if (timeout_ns < 0) timeout_ns = 0;
    const timespec timeout{static_cast<time_t>(timeout_ns / 1'000'000'000),
                           static_cast<long>(timeout_ns % 1'000'000'000)};
    const int r = gpiod_line_event_wait(line_, &timeout);
    if (r == 0 || (r < 0 && errno == EINTR)) return std::nullopt;  // EINTR: let the caller poll
    if (r < 0) throw gpio_error(description_, "wait for an edge", errno);
    gpiod_line_event event{};
    if (gpiod_line_event_read(line_, &event) < 0) throw gpio_error(description_, "read an edge event", errno);
    return GpioEdge{event.event_type == GPIOD_LINE_EVENT_RISING_EDGE,
                    std::int64_t(event.ts.tv_sec) * 1'000'000'000 + event.ts.tv_nsec};
  }
  std::string description() const override { return description_; }

 private:
  ChipHandle chip_;
  gpiod_line* line_;
  bool edges_;
  std::string description_;
};

class LibgpiodChip final : public GpioChip {
 public:
  explicit LibgpiodChip(ChipHandle chip) : chip_(std::move(chip)) {}
  std::string name() const override { return str_or_empty(gpiod_chip_name(chip_.get())); }
  std::string label() const override { return str_or_empty(gpiod_chip_label(chip_.get())); }
  unsigned num_lines() const override { return gpiod_chip_num_lines(chip_.get()); }
  std::string line_name(unsigned offset) const override {
    return str_or_empty(gpiod_line_name(line(offset)));
  }
  std::optional<unsigned> find_line(const std::string& line_name) const override {
    gpiod_line* l = gpiod_chip_find_line(chip_.get(), line_name.c_str());
    if (!l) {
      if (errno == ENOENT) return std::nullopt;
      throw gpio_error(name(), "find line \"" + line_name + "\"", errno);
    }
    return gpiod_line_offset(l);
  }
  std::unique_ptr<GpioOutput> request_output(unsigned offset, const GpioOutputRequest& r) override {
    gpiod_line* l = line(offset);
    if (gpiod_line_request_output_flags(l, r.consumer.c_str(), request_flags(r.active_low),
                                        r.initial ? 1 : 0) < 0)
      throw request_error(chip_.get(), l, "request as output", errno);
    return std::make_unique<LibgpiodOutput>(chip_, l);
  }
  std::unique_ptr<GpioInput> request_input(unsigned offset, const GpioInputRequest& r) override {
    gpiod_line* l = line(offset);
    const char* consumer = r.consumer.c_str();
    const int flags = request_flags(r.active_low);
    int rv = 0;
    switch (r.edges) {
      case GpioEdges::none: rv = gpiod_line_request_input_flags(l, consumer, flags); break;
      case GpioEdges::rising: rv = gpiod_line_request_rising_edge_events_flags(l, consumer, flags); break;
      case GpioEdges::falling: rv = gpiod_line_request_falling_edge_events_flags(l, consumer, flags); break;
      case GpioEdges::both: rv = gpiod_line_request_both_edges_events_flags(l, consumer, flags); break;
    }
    if (rv < 0) throw request_error(chip_.get(), l, "request as input", errno);
    return std::make_unique<LibgpiodInput>(chip_, l, r.edges != GpioEdges::none);
  }

 private:
  gpiod_line* line(unsigned offset) const {
    gpiod_line* l = gpiod_chip_get_line(chip_.get(), offset);
    if (!l) throw gpio_error(gpio_line_description(name(), offset, ""), "get line", errno);
    return l;
  }
  ChipHandle chip_;
};

GpioChipInfo chip_info(gpiod_chip* chip) {
  GpioChipInfo info;
  info.name = str_or_empty(gpiod_chip_name(chip));
  info.label = str_or_empty(gpiod_chip_label(chip));
  const unsigned n = gpiod_chip_num_lines(chip);
  for (unsigned offset = 0; offset < n; ++offset) {
    gpiod_line* l = gpiod_chip_get_line(chip, offset);
    if (!l) throw gpio_error(gpio_line_description(info.name, offset, ""), "get line info", errno);
    GpioLineInfo li;
    li.offset = offset;
    li.name = str_or_empty(gpiod_line_name(l));
    li.consumer = str_or_empty(gpiod_line_consumer(l));
    li.output = gpiod_line_direction(l) == GPIOD_LINE_DIRECTION_OUTPUT;
    li.active_low = gpiod_line_active_state(l) == GPIOD_LINE_ACTIVE_STATE_LOW;
    li.used = gpiod_line_is_used(l);
    info.lines.push_back(std::move(li));
  }
  return info;
}

class LibgpiodBackend final : public GpioBackend {
 public:
  std::unique_ptr<GpioChip> open_chip(const std::string& chip) override {
    gpiod_chip* c = gpiod_chip_open_lookup(chip.c_str());
    if (!c) {
      const int err = errno;
      throw GpioError("GPIO chip \"" + chip + "\": open: " + std::strerror(err) +
                      (err == ENOENT ? " (`btfkit devices` lists the chips)" : ""));
    }
    return std::make_unique<LibgpiodChip>(ChipHandle(c, gpiod_chip_close));
  }
  std::vector<GpioChipInfo> list_chips() override {
    std::vector<GpioChipInfo> chips;
    errno = 0;
    gpiod_chip_iter* iter = gpiod_chip_iter_new();
    if (!iter) {
      if (errno == ENOENT || errno == 0) return chips;  // no /dev/gpiochip*: no chips
      throw gpio_error("GPIO chips", "list", errno);
    }
    gpiod_chip* chip = nullptr;
    try {
      gpiod_foreach_chip(iter, chip) chips.push_back(chip_info(chip));
    } catch (...) {
      gpiod_chip_iter_free(iter);
      throw;
    }
    gpiod_chip_iter_free(iter);
    return chips;
  }
};

class SystemClock final : public GpioClock {
 public:
  std::int64_t now_ns() override { return monotonic_ns(); }
  void sleep_ns(std::int64_t ns) override {
    if (ns <= 0) return;
    const std::int64_t until = monotonic_ns() + ns;
    const timespec t{static_cast<time_t>(until / 1'000'000'000), static_cast<long>(until % 1'000'000'000)};
    // Absolute, so a signal that interrupts the sleep does not shorten or lengthen it.
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &t, nullptr) == EINTR) {
    }
  }
};

}  // namespace

GpioBackend& system_gpio() {
  static LibgpiodBackend backend;
  return backend;
}

std::vector<GpioChipInfo> list_gpio_chips() { return system_gpio().list_chips(); }

GpioClock& system_gpio_clock() {
  static SystemClock clock;
  return clock;
}

}  // namespace btfkit::acquisition
