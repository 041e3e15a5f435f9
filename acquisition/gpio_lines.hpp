#pragma once
// The GPIO line boundary: the thinnest seam between the dome/turntable drivers and the kernel's
// GPIO character device. The drivers (gpio_dome.hpp, gpio_turntable.hpp) talk only to these
// interfaces; system_gpio() implements them with libgpiod 1.6 (the v1 API, Debian 12), and
// tests/acquisition/fake_gpio.hpp implements them in process.
//
// Values are logical throughout, as in the kernel: true = active. A line requested active-low is
// driven low when active. Requested lines are released when their handle is destroyed; a handle
// keeps its chip open, so handles and chips may be destroyed in any order.
#include <cstdint>
#include <initializer_list>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "core/error.hpp"

namespace btfkit::acquisition {

// A GPIO failure; the message names the chip and the line and carries the errno text, e.g.
// "gpiochip0 line 17 \"LED3\": request as output: Device or resource busy (used by \"other\")".
class GpioError : public Error {
 public:
  using Error::Error;
};

// "gpiochip0 line 17 \"LED3\"" (the name only when the line has one).
std::string gpio_line_description(const std::string& chip, unsigned offset,
                                  const std::string& line_name);
// GpioError "<where>: <what>: <strerror(errnum)>".
GpioError gpio_error(const std::string& where, const std::string& what, int errnum);

// A line of a chip as a configuration names it: by offset (JSON: a number) or by the name the
// kernel / device tree gives it (JSON: a string).
struct GpioLineSpec {
  std::optional<unsigned> offset;
  std::string name;  // used when offset is empty
  std::string to_string() const;  // "17" or "\"LED3\""
};
void from_json(const nlohmann::json& j, GpioLineSpec& spec);
void to_json(nlohmann::json& j, const GpioLineSpec& spec);

enum class GpioEdges { none, rising, falling, both };

struct GpioOutputRequest {
  std::string consumer = "btfkit";  // shown by gpioinfo and `btfkit devices`
  bool active_low = false;
  bool initial = false;             // logical value from the moment of the request
};

struct GpioInputRequest {
  std::string consumer = "btfkit";
  bool active_low = false;
  GpioEdges edges = GpioEdges::none;  // edge events to queue for wait_edge
};

struct GpioEdge {
  bool rising = true;          // of the logical value
  std::int64_t t_ns = 0;       // kernel timestamp (CLOCK_MONOTONIC on Linux >= 5.7)
};

class GpioOutput {
 public:
  virtual ~GpioOutput() = default;  // releases the line (the kernel keeps its last level)
  virtual void set(bool active) = 0;  // throws GpioError
  // Sets the value from a signal handler: no allocation, no locks, no exceptions; failures are
  // ignored (there is nobody to tell). See stop_signal.hpp for what the real backend relies on.
  virtual void set_from_signal(bool active) noexcept = 0;
  virtual std::string description() const = 0;  // as gpio_line_description
};

class GpioInput {
 public:
  virtual ~GpioInput() = default;
  virtual bool get() = 0;  // logical value; throws GpioError
  // The next queued edge, waiting at most timeout_ns; empty on timeout. Only for a line requested
  // with edges. Throws GpioError.
  virtual std::optional<GpioEdge> wait_edge(std::int64_t timeout_ns) = 0;
  virtual std::string description() const = 0;
};

class GpioChip {
 public:
  virtual ~GpioChip() = default;
  virtual std::string name() const = 0;   // "gpiochip0"
  virtual std::string label() const = 0;  // the driver's label, e.g. "pinctrl-bcm2711"
  virtual unsigned num_lines() const = 0;
  virtual std::string line_name(unsigned offset) const = 0;  // "" when unnamed
  virtual std::optional<unsigned> find_line(const std::string& name) const = 0;
  // A line may be requested once (by anyone): a second request fails with EBUSY.
  virtual std::unique_ptr<GpioOutput> request_output(unsigned offset, const GpioOutputRequest& r) = 0;
  virtual std::unique_ptr<GpioInput> request_input(unsigned offset, const GpioInputRequest& r) = 0;
};

struct GpioLineInfo {
  unsigned offset = 0;
  std::string name;      // "" when unnamed
  std::string consumer;  // "" when unused or unnamed consumer
  bool output = false;
  bool active_low = false;
  bool used = false;     // requested by someone (this or another process, or a kernel driver)
};

struct GpioChipInfo {
  std::string name;   // "gpiochip0"
  std::string label;
  std::vector<GpioLineInfo> lines;
};

class GpioBackend {
 public:
  virtual ~GpioBackend() = default;
  // `chip` as gpiod_chip_open_lookup takes it: a name ("gpiochip0"), a path ("/dev/gpiochip0"),
  // a number ("0") or a label. Throws GpioError naming it.
  virtual std::unique_ptr<GpioChip> open_chip(const std::string& chip) = 0;
  virtual std::vector<GpioChipInfo> list_chips() = 0;
};

// The kernel's GPIO character devices through libgpiod 1.6.
GpioBackend& system_gpio();
// Every chip with its lines (for `btfkit devices`): system_gpio().list_chips().
std::vector<GpioChipInfo> list_gpio_chips();

// The offset `spec` names on `chip`; throws GpioError for an offset beyond the chip or a name the
// chip does not have. `role` says what the line is for ("LED \"L3\"", "step line").
unsigned resolve_line(const GpioChip& chip, const GpioLineSpec& spec, const std::string& role);

// Resolves the lines of one device's options on its chip, refusing a line used twice (two LEDs
// on one line, a step line that is also the dir line).
class DistinctLineResolver {
 public:
  DistinctLineResolver(const GpioChip& chip, std::string device) : chip_(chip), device_(std::move(device)) {}
  // As resolve_line, and GpioError "<line>: <role>: the line is used twice in the <device> options".
  unsigned operator()(const GpioLineSpec& spec, const std::string& role);

 private:
  const GpioChip& chip_;
  std::string device_;
  std::vector<unsigned> used_;
};

// options.validate(), with an Error's message prefixed by "<context>: ".
template <typename Options>
void validate_in_context(const Options& options, const std::string& context) {
  try {
    options.validate();
  } catch (const Error& e) {
    throw Error(context + ": " + e.what());
  }
}

// Time for pulses, settle waits and step rates, injectable so tests run in simulated time.
class GpioClock {
 public:
  virtual ~GpioClock() = default;
  virtual std::int64_t now_ns() = 0;           // CLOCK_MONOTONIC
  virtual void sleep_ns(std::int64_t ns) = 0;  // no-op for ns <= 0
  void sleep_until_ns(std::int64_t t_ns) { sleep_ns(t_ns - now_ns()); }
};
// CLOCK_MONOTONIC and clock_nanosleep (resumed after a signal interrupts it).
GpioClock& system_gpio_clock();

}  // namespace btfkit::acquisition
