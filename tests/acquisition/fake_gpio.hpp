#pragma once
// An in-process GPIO backend that behaves as the kernel's GPIO character device does, for tests
// of the dome and the turntable at the line boundary:
// - chips "gpiochip0", "gpiochip1", ... with named (or unnamed) lines, opened by name, /dev path,
//   number or label (as gpiod_chip_open_lookup);
// - a line can be requested once; a second request fails with EBUSY, also when another process
//   holds it (hold_line); release returns it, and the line keeps its last physical level;
// - values are logical, the level physical: active-low inverts, as the kernel does; values can be
//   set only on requested outputs (EPERM otherwise);
// - inputs read the level driven from outside (drive_input, or schedule_input at a simulated
//   time) and queue edge events of the logical value when requested with edges.
// Every change of a physical level is recorded with the simulated time, so tests can check that
// two LEDs were never on together, count pulses and read directions.
//
// set_from_signal is async-signal-safe, as the kernel's line-value ioctl is: it sets the level
// and notes the change in a fixed buffer, without allocating or calling on_change; the change
// joins the history when the history is next read (ThreadSanitizer checks this).
#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "acquisition/gpio_lines.hpp"

namespace btfkit::test {

// Simulated CLOCK_MONOTONIC: sleeping advances it, nothing else does.
class FakeClock : public acquisition::GpioClock {
 public:
  std::int64_t t_ns = 1'000'000'000;
  std::int64_t now_ns() override { return t_ns; }
  void sleep_ns(std::int64_t ns) override {
    if (ns > 0) t_ns += ns;
  }
};

struct FakeLevelChange {
  std::int64_t t_ns = 0;
  std::string chip;
  unsigned offset = 0;
  int level = 0;  // physical: 0 low, 1 high
};

class FakeGpio : public acquisition::GpioBackend {
 public:
  explicit FakeGpio(acquisition::GpioClock& clock) : clock_(clock) {}

  // Adds the next chip, "gpiochip<N>", with one line per name ("" for an unnamed line); every
  // line starts as an unrequested input at level 0. Returns the chip's name.
  std::string add_chip(const std::string& label, const std::vector<std::string>& line_names) {
    const std::string name = "gpiochip" + std::to_string(chips_.size());
    auto chip = std::make_shared<ChipState>();
    chip->name = name;
    chip->label = label;
    for (const auto& n : line_names) {
      LineState l;
      l.name = n;
      chip->lines.push_back(l);
    }
    chips_.push_back(chip);
    return name;
  }

  // Another process (or a kernel driver) holds the line.
  void hold_line(const std::string& chip, unsigned offset, const std::string& consumer) {
    LineState& l = line(chip, offset);
    l.requested = true;
    l.consumer = consumer;
  }
  void release_held_line(const std::string& chip, unsigned offset) { release(chip, offset); }

  // The level a line was left at by an earlier process (e.g. one killed by SIGKILL): an output,
  // unrequested, at `level`.
  void leave_output(const std::string& chip, unsigned offset, int level) {
    LineState& l = line(chip, offset);
    l.output = true;
    change_level(chip, offset, l, level);
  }

  // The level an external signal drives on a line (a switch, a camera strobe): visible to an
  // input request, with edge events.
  void drive_input(const std::string& chip, unsigned offset, int level) {
    LineState& l = line(chip, offset);
    const bool before = l.logical();
    change_level(chip, offset, l, level);
    const bool after = l.logical();
    if (!l.requested || l.output || before == after) return;
    const bool wanted = l.edges == acquisition::GpioEdges::both ||
                        (after && l.edges == acquisition::GpioEdges::rising) ||
                        (!after && l.edges == acquisition::GpioEdges::falling);
    if (wanted) l.events.push_back({after, clock_.now_ns()});
  }
  // drive_input at simulated time at_ns, applied when a wait_edge on that line reaches it.
  void schedule_input(const std::string& chip, unsigned offset, int level, std::int64_t at_ns) {
    line(chip, offset).scheduled.push_back({at_ns, level});
  }

  int level(const std::string& chip, unsigned offset) { return line(chip, offset).level; }
  bool requested(const std::string& chip, unsigned offset) { return line(chip, offset).requested; }
  bool active_low(const std::string& chip, unsigned offset) { return line(chip, offset).active_low; }
  std::string consumer(const std::string& chip, unsigned offset) { return line(chip, offset).consumer; }

  const std::vector<FakeLevelChange>& history() const {
    record_signal_changes();
    return history_;
  }
  std::vector<FakeLevelChange> history_of(const std::string& chip, unsigned offset) const {
    std::vector<FakeLevelChange> h;
    for (const auto& c : history())
      if (c.chip == chip && c.offset == offset) h.push_back(c);
    return h;
  }
  // Low-to-high transitions of the physical level.
  int rising_edges(const std::string& chip, unsigned offset) const {
    int n = 0;
    for (const auto& c : history_of(chip, offset)) n += c.level == 1;
    return n;
  }
  void clear_history() {
    record_signal_changes();
    history_.clear();
  }

  // Called after every recorded change (a simulated mechanism: a stepper, a switch).
  std::function<void(const FakeLevelChange&)> on_change;

  // ---- GpioBackend ----
  std::unique_ptr<acquisition::GpioChip> open_chip(const std::string& descr) override {
    for (size_t i = 0; i < chips_.size(); ++i) {
      const auto& c = *chips_[i];
      if (descr == c.name || descr == "/dev/" + c.name || descr == std::to_string(i) || descr == c.label)
        return std::make_unique<Chip>(*this, c.name);
    }
    throw acquisition::GpioError("GPIO chip \"" + descr + "\": open: " + std::strerror(ENOENT) +
                                 " (`btfkit devices` lists the chips)");
  }
  std::vector<acquisition::GpioChipInfo> list_chips() override {
    std::vector<acquisition::GpioChipInfo> out;
    for (const auto& c : chips_) {
      acquisition::GpioChipInfo info;
      info.name = c->name;
      info.label = c->label;
      for (unsigned i = 0; i < c->lines.size(); ++i) {
        const LineState& l = c->lines[i];
        info.lines.push_back({i, l.name, l.consumer, l.output, l.active_low, l.requested});
      }
      out.push_back(info);
    }
    return out;
  }

 private:
  struct ScheduledLevel {
    std::int64_t at_ns;
    int level;
  };
  struct LineState {
    std::string name;
    std::string consumer;
    bool requested = false;
    bool output = false;
    bool active_low = false;
    acquisition::GpioEdges edges = acquisition::GpioEdges::none;
    int level = 0;  // physical
    std::deque<acquisition::GpioEdge> events;
    std::vector<ScheduledLevel> scheduled;
    bool logical() const { return (level != 0) != active_low; }
  };
  struct ChipState {
    std::string name, label;
    std::vector<LineState> lines;
  };

  ChipState& chip_state(const std::string& chip) {
    for (auto& c : chips_)
      if (c->name == chip) return *c;
    throw std::logic_error("fake gpio: no chip " + chip);
  }
  LineState& line(const std::string& chip, unsigned offset) {
    ChipState& c = chip_state(chip);
    if (offset >= c.lines.size()) throw std::logic_error("fake gpio: no line " + std::to_string(offset));
    return c.lines[offset];
  }
  std::string describe(const std::string& chip, unsigned offset) {
    return acquisition::gpio_line_description(chip, offset, line(chip, offset).name);
  }
  void change_level(const std::string& chip, unsigned offset, LineState& l, int level) {
    record_signal_changes();
    if (l.level == level) return;
    l.level = level;
    const FakeLevelChange change{clock_.now_ns(), chip, offset, level};
    history_.push_back(change);
    if (on_change) on_change(change);  // a copy: the hook may record more changes
  }
  void release(const std::string& chip, unsigned offset) {
    LineState& l = line(chip, offset);
    l.requested = false;
    l.consumer.clear();
    l.edges = acquisition::GpioEdges::none;
    l.events.clear();
  }
  void request(const std::string& chip, unsigned offset, const std::string& consumer, bool active_low,
               bool output, const char* what) {
    LineState& l = line(chip, offset);
    if (l.requested)
      throw acquisition::GpioError(describe(chip, offset) + ": " + what + ": " + std::strerror(EBUSY) +
                                   " (used by \"" + l.consumer + "\")");
    l.requested = true;
    l.consumer = consumer;
    l.output = output;
    l.active_low = active_low;
  }

  class Output : public acquisition::GpioOutput {
   public:
    Output(FakeGpio& gpio, std::string chip, unsigned offset)
        : gpio_(gpio), chip_(std::move(chip)), offset_(offset), chip_state_(&gpio_.chip_state(chip_)),
          line_(&gpio_.line(chip_, offset_)) {}
    ~Output() override { gpio_.release(chip_, offset_); }
    void set(bool active) override {
      LineState& l = gpio_.line(chip_, offset_);
      if (!l.requested || !l.output)
        throw acquisition::gpio_error(description(), active ? "set active" : "set inactive", EPERM);
      gpio_.change_level(chip_, offset_, l, active != l.active_low ? 1 : 0);
    }
    // Only what a signal handler may do: no allocation (the line was found when requested).
    void set_from_signal(bool active) noexcept override {
      LineState& l = *line_;
      if (!l.requested || !l.output) return;
      const int level = active != l.active_low ? 1 : 0;
      if (l.level == level) return;
      l.level = level;
      const size_t n = gpio_.signal_count_.load();
      if (n < gpio_.signal_changes_.size()) {
        gpio_.signal_changes_[n] = {gpio_.clock_.now_ns(), chip_state_, offset_, level};
        gpio_.signal_count_.store(n + 1);
      }
    }
    std::string description() const override { return gpio_.describe(chip_, offset_); }

   private:
    FakeGpio& gpio_;
    std::string chip_;
    unsigned offset_;
    const ChipState* chip_state_;
    LineState* line_;
  };

  class Input : public acquisition::GpioInput {
   public:
    Input(FakeGpio& gpio, std::string chip, unsigned offset)
        : gpio_(gpio), chip_(std::move(chip)), offset_(offset) {}
    ~Input() override { gpio_.release(chip_, offset_); }
    bool get() override { return gpio_.line(chip_, offset_).logical(); }
    std::optional<acquisition::GpioEdge> wait_edge(std::int64_t timeout_ns) override {
      LineState& l = gpio_.line(chip_, offset_);
      if (l.edges == acquisition::GpioEdges::none)
        throw acquisition::gpio_error(description(), "wait for an edge", EPERM);
      const std::int64_t deadline = gpio_.clock_.now_ns() + std::max<std::int64_t>(timeout_ns, 0);
      for (;;) {
        if (!l.events.empty()) {
          const auto e = l.events.front();
          l.events.pop_front();
          return e;
        }
        auto next = std::min_element(l.scheduled.begin(), l.scheduled.end(),
                                     [](const auto& a, const auto& b) { return a.at_ns < b.at_ns; });
        if (next == l.scheduled.end() || next->at_ns > deadline) {
          gpio_.clock_.sleep_ns(deadline - gpio_.clock_.now_ns());
          return std::nullopt;
        }
        const ScheduledLevel s = *next;
        l.scheduled.erase(next);
        gpio_.clock_.sleep_ns(s.at_ns - gpio_.clock_.now_ns());
        gpio_.drive_input(chip_, offset_, s.level);
      }
    }
    std::string description() const override { return gpio_.describe(chip_, offset_); }

   private:
    FakeGpio& gpio_;
    std::string chip_;
    unsigned offset_;
  };

  class Chip : public acquisition::GpioChip {
   public:
    Chip(FakeGpio& gpio, std::string name) : gpio_(gpio), name_(std::move(name)) {}
    std::string name() const override { return name_; }
    std::string label() const override { return gpio_.chip_state(name_).label; }
    unsigned num_lines() const override { return unsigned(gpio_.chip_state(name_).lines.size()); }
    std::string line_name(unsigned offset) const override { return gpio_.line(name_, offset).name; }
    std::optional<unsigned> find_line(const std::string& n) const override {
      const auto& lines = gpio_.chip_state(name_).lines;
      for (unsigned i = 0; i < lines.size(); ++i)
        if (lines[i].name == n) return i;
      return std::nullopt;
    }
    std::unique_ptr<acquisition::GpioOutput> request_output(unsigned offset,
                                                           const acquisition::GpioOutputRequest& r) override {
      check_offset(offset);
      gpio_.request(name_, offset, r.consumer, r.active_low, true, "request as output");
      LineState& l = gpio_.line(name_, offset);
      gpio_.change_level(name_, offset, l, r.initial != r.active_low ? 1 : 0);
      return std::make_unique<Output>(gpio_, name_, offset);
    }
    std::unique_ptr<acquisition::GpioInput> request_input(unsigned offset,
                                                         const acquisition::GpioInputRequest& r) override {
      check_offset(offset);
      gpio_.request(name_, offset, r.consumer, r.active_low, false, "request as input");
      gpio_.line(name_, offset).edges = r.edges;
      return std::make_unique<Input>(gpio_, name_, offset);
    }

   private:
    void check_offset(unsigned offset) const {
      if (offset >= num_lines())
        throw acquisition::gpio_error(acquisition::gpio_line_description(name_, offset, ""), "get line", EINVAL);
    }
    FakeGpio& gpio_;
    std::string name_;
  };

  // Changes made from a signal handler, recorded in order once read (record_signal_changes).
  struct SignalChange {
    std::int64_t t_ns;
    const ChipState* chip;
    unsigned offset;
    int level;
  };
  void record_signal_changes() const {
    for (size_t i = 0; i < signal_count_.load(); ++i) {
      const SignalChange& c = signal_changes_[i];
      history_.push_back({c.t_ns, c.chip->name, c.offset, c.level});
    }
    signal_count_.store(0);
  }

  acquisition::GpioClock& clock_;
  std::vector<std::shared_ptr<ChipState>> chips_;
  mutable std::vector<FakeLevelChange> history_;
  std::array<SignalChange, 256> signal_changes_{};
  mutable std::atomic<size_t> signal_count_{0};
};

}  // namespace btfkit::test
