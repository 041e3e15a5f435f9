#include <csignal>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "acquisition/fake_gpio.hpp"
#include "acquisition/gpio_turntable.hpp"
#include "acquisition/stop_signal.hpp"

using namespace btfkit::acquisition;
using btfkit::test::FakeClock;
using btfkit::test::FakeGpio;
using btfkit::test::FakeLevelChange;
using Catch::Matchers::Contains;
using nlohmann::json;

namespace {

constexpr unsigned kStep = 0, kDir = 1, kEnable = 2, kHome = 3;

// A stepper driver and table behind the fake lines: every rising step edge moves the table one
// step, forwards when the dir line is high; the homing switch (active low) closes over
// [switch_at, switch_at + switch_width) steps of the table's mechanical position.
struct TableRig {
  FakeClock clock;
  FakeGpio gpio{clock};
  std::string chip = gpio.add_chip("fake-table", {"STEP", "DIR", "EN", "HOME"});
  int steps_per_rev = 3600;
  std::int64_t mech = 0;  // net steps since the start
  int forward = 0, backward = 0;
  bool has_switch = true;
  std::int64_t switch_at = 500, switch_width = 20;

  explicit TableRig(std::int64_t start = 0, bool with_switch = true) : mech(start), has_switch(with_switch) {
    update_switch();
    gpio.on_change = [this](const FakeLevelChange& c) {
      if (c.offset != kStep || c.level != 1) return;
      if (gpio.level(chip, kDir)) {
        ++mech;
        ++forward;
      } else {
        --mech;
        ++backward;
      }
      update_switch();
    };
  }
  void update_switch() {
    const std::int64_t p = ((mech % steps_per_rev) + steps_per_rev) % steps_per_rev;
    const bool closed = has_switch && p >= switch_at && p < switch_at + switch_width;
    gpio.drive_input(chip, kHome, closed ? 0 : 1);
  }
  GpioTurntableOptions options() const {
    GpioTurntableOptions o;
    o.step_line = GpioLineSpec{std::nullopt, "STEP"};
    o.dir_line = GpioLineSpec{kDir, ""};
    o.enable_line = GpioLineSpec{kEnable, ""};
    o.home_line = GpioLineSpec{std::nullopt, "HOME"};
    o.steps_per_rev = steps_per_rev;
    o.speed_deg_s = 90;
    o.home_speed_deg_s = 45;
    return o;
  }
  void reset_counts() { forward = backward = 0; }
};

}  // namespace

TEST_CASE("GPIO turntable homes forwards onto the switch", "[gpio]") {
  TableRig rig(100);
  GpioTurntable table(rig.gpio, rig.options(), rig.clock);
  CHECK_FALSE(table.homed());
  CHECK_THROWS_WITH(table.rotate_to(10), Contains("before home()"));
  table.home();
  CHECK(table.homed());
  CHECK(rig.mech == 500);  // the switch's first step
  CHECK(rig.forward == 400);
  CHECK(rig.backward == 0);
  CHECK(table.angle_deg() == 0);
}

TEST_CASE("GPIO turntable backs off a switch already active, then homes onto its edge", "[gpio]") {
  TableRig rig(505);
  auto o = rig.options();
  o.home_angle_deg = 12.5;  // the switch sits at 12.5 deg
  GpioTurntable table(rig.gpio, o, rig.clock);
  table.home();
  CHECK(rig.backward == 6);  // to 499, just off the switch
  CHECK(rig.forward == 1);   // back onto it at 500
  CHECK(rig.mech == 500);
  CHECK(table.position_steps() == 125);
  CHECK(table.angle_deg() == Approx(12.5));
}

TEST_CASE("GPIO turntable homing fails when the switch is never found", "[gpio]") {
  TableRig rig(0, false);
  auto o = rig.options();
  o.max_homing_deg = 90;
  GpioTurntable table(rig.gpio, o, rig.clock);
  CHECK_THROWS_WITH(table.home(), Contains("the home switch (gpiochip0 line 3 \"HOME\") was not found within 90"));
  CHECK(rig.forward == 900);  // exactly the homing travel, not a step more
  CHECK_FALSE(table.homed());
  CHECK_THROWS_WITH(table.rotate_to(10), Contains("before home()"));
}

TEST_CASE("GPIO turntable without a home line takes its position as the home angle", "[gpio]") {
  TableRig rig(0, false);
  auto o = rig.options();
  o.home_line.reset();
  o.home_angle_deg = 30;
  GpioTurntable table(rig.gpio, o, rig.clock);
  table.home();
  CHECK(rig.forward + rig.backward == 0);
  CHECK(table.angle_deg() == Approx(30));
  CHECK_FALSE(rig.gpio.requested(rig.chip, kHome));
}

TEST_CASE("GPIO turntable rotate_to counts steps and sets the direction", "[gpio]") {
  TableRig rig(500);
  GpioTurntable table(rig.gpio, rig.options(), rig.clock);
  table.home();
  rig.reset_counts();
  table.rotate_to(90);
  CHECK(rig.forward == 900);
  CHECK(rig.backward == 0);
  CHECK(rig.gpio.level(rig.chip, kDir) == 1);
  rig.reset_counts();
  table.rotate_to(45);
  CHECK(rig.backward == 450);
  CHECK(rig.forward == 0);
  CHECK(rig.gpio.level(rig.chip, kDir) == 0);
  CHECK(table.position_steps() == 450);
  CHECK(table.angle_deg() == Approx(45));
  CHECK(rig.mech == 500 + 450);
}

TEST_CASE("GPIO turntable takes the shorter way across 0 and 360", "[gpio]") {
  TableRig rig(500);
  GpioTurntable table(rig.gpio, rig.options(), rig.clock);
  table.home();
  table.rotate_to(10);
  rig.reset_counts();
  table.rotate_to(350);  // 20 deg backwards through 0, not 340 forwards
  CHECK(rig.backward == 200);
  CHECK(rig.forward == 0);
  CHECK(table.angle_deg() == Approx(350));
  rig.reset_counts();
  table.rotate_to(-730);  // = 350 deg: nothing to do
  CHECK(rig.forward + rig.backward == 0);
  table.rotate_to(20);  // 30 deg forwards through 360
  CHECK(rig.forward == 300);
  CHECK(rig.backward == 0);
  rig.reset_counts();
  table.rotate_to(200);  // exactly half a turn: forwards
  CHECK(rig.forward == 1800);
  CHECK(rig.backward == 0);
}

TEST_CASE("GPIO turntable direction -1 inverts the dir line", "[gpio]") {
  TableRig rig(0, false);
  auto o = rig.options();
  o.home_line.reset();
  o.direction = -1;
  GpioTurntable table(rig.gpio, o, rig.clock);
  table.home();
  table.rotate_to(90);
  CHECK(rig.gpio.level(rig.chip, kDir) == 0);
  CHECK(rig.mech == -900);
  CHECK(table.angle_deg() == Approx(90));
}

TEST_CASE("GPIO turntable keeps the position in whole steps without drift", "[gpio]") {
  TableRig rig(500);
  auto o = rig.options();
  o.steps_per_rev = 3200;  // 0.1125 deg per step: most angles below are not whole steps
  rig.steps_per_rev = 3200;
  GpioTurntable table(rig.gpio, o, rig.clock);
  table.home();
  const std::int64_t home_mech = rig.mech;
  double deg = 0;
  for (int i = 0; i < 250; ++i) {
    deg += 7.3;
    table.rotate_to(deg);
    CHECK(table.position_steps() == table.target_steps(deg));
    CHECK(((rig.mech - home_mech) % 3200 + 3200) % 3200 == table.target_steps(deg));
  }
  CHECK(table.target_steps(deg) == std::llround(std::fmod(deg, 360.0) / 360 * 3200) % 3200);
  table.rotate_to(0);
  CHECK((rig.mech - home_mech) % 3200 == 0);
  CHECK(table.position_steps() == 0);
}

TEST_CASE("GPIO turntable step pulses follow the speed and pulse width", "[gpio]") {
  TableRig rig(500);
  auto o = rig.options();
  o.speed_deg_s = 100;  // 3600 steps per turn: 1000 steps/s, 1 ms per step
  o.pulse_us = 5;
  o.settle_ms = 100;
  GpioTurntable table(rig.gpio, o, rig.clock);
  table.home();
  table.rotate_to(10);
  rig.gpio.clear_history();
  const std::int64_t t0 = rig.clock.now_ns();
  table.rotate_to(6.4);  // 36 steps backwards
  const auto dir = rig.gpio.history_of(rig.chip, kDir);
  const auto steps = rig.gpio.history_of(rig.chip, kStep);
  REQUIRE(dir.size() == 1);  // forwards -> backwards, once
  CHECK(dir.front().level == 0);
  REQUIRE(steps.size() == 72);
  CHECK(steps.front().t_ns - dir.front().t_ns >= 5'000);  // dir setup time before the first step
  for (size_t i = 0; i + 1 < steps.size(); i += 2) {
    CHECK(steps[i].level == 1);
    CHECK(steps[i + 1].t_ns - steps[i].t_ns == 5'000);
    if (i >= 2) CHECK(steps[i].t_ns - steps[i - 2].t_ns == 1'000'000);
  }
  // Returns one step period after the last pulse began, plus the settle time.
  CHECK(rig.clock.now_ns() - steps[70].t_ns == 1'000'000 + 100'000'000);
  CHECK(rig.clock.now_ns() - t0 >= 36'000'000);
}

TEST_CASE("GPIO turntable enables the driver while it lives", "[gpio]") {
  TableRig rig(500);
  {
    GpioTurntable table(rig.gpio, rig.options(), rig.clock);
    CHECK(rig.gpio.level(rig.chip, kEnable) == 0);  // ~EN: active low
    CHECK(rig.gpio.level(rig.chip, kStep) == 0);
  }
  CHECK(rig.gpio.level(rig.chip, kEnable) == 1);
  for (unsigned l : {kStep, kDir, kEnable, kHome}) CHECK_FALSE(rig.gpio.requested(rig.chip, l));
}

TEST_CASE("GPIO turntable stops stepping when a stop signal was received", "[gpio]") {
  TableRig rig(500);
  GpioTurntable table(rig.gpio, rig.options(), rig.clock);
  table.home();
  table.rotate_to(10);
  {
    StopSignalGuard guard;
    std::raise(SIGINT);
    REQUIRE(stop_requested());
    rig.reset_counts();
    CHECK_THROWS_WITH(table.rotate_to(90), Contains("stopped by a signal at 10"));
    CHECK(rig.forward == 0);
    CHECK(table.angle_deg() == Approx(10));
  }
  table.rotate_to(20);  // the guard is gone, so is the request
  CHECK(table.angle_deg() == Approx(20));
}

TEST_CASE("GPIO turntable options from JSON and their errors", "[gpio]") {
  const auto o = json::parse(R"({"chip": "1", "step_line": 17, "dir_line": "DIR", "enable_line": 22,
      "enable_active_low": false, "home_line": 5, "home_active": "high", "steps_per_rev": 6400,
      "speed_deg_s": 20, "home_speed_deg_s": 5, "pulse_us": 3, "max_homing_deg": 400,
      "direction": -1, "home_angle_deg": 90, "settle_ms": 250, "consumer": "table"})")
                     .get<GpioTurntableOptions>();
  CHECK(o.chip == "1");
  CHECK(o.step_line.offset == 17u);
  CHECK(o.dir_line.name == "DIR");
  CHECK(o.enable_line->offset == 22u);
  CHECK_FALSE(o.enable_active_low);
  CHECK(o.home_line->offset == 5u);
  CHECK_FALSE(o.home_active_low);
  CHECK(o.steps_per_rev == 6400);
  CHECK(o.direction == -1);
  CHECK(o.settle_ms == 250);
  CHECK(o.consumer == "table");

  const auto d = json::parse(R"({"step_line": 1, "dir_line": 2})").get<GpioTurntableOptions>();
  CHECK(d.steps_per_rev == 3200);
  CHECK(d.home_active_low);
  CHECK_FALSE(d.home_line);
  CHECK(d.speed_deg_s == 30);

  auto parse = [](const char* text) { return parse_gpio_turntable_options(json::parse(text), "rig.turntable"); };
  CHECK_THROWS_WITH(parse(R"({"step_line": 1, "dir_line": 2, "stepsperrev": 10})"),
                    Contains("rig.turntable: unknown field 'stepsperrev'"));
  CHECK_THROWS_WITH(parse(R"({"dir_line": 2})"), Contains("missing field 'step_line'"));
  CHECK_THROWS_WITH(parse(R"({"step_line": 1, "dir_line": 2, "home_active": "middle"})"), Contains("home_active"));
  CHECK_THROWS_WITH(parse(R"({"step_line": 1, "dir_line": 2, "direction": 2})"), Contains("direction"));
  CHECK_THROWS_WITH(parse(R"({"step_line": 1, "dir_line": 2, "speed_deg_s": 100000, "pulse_us": 10})"),
                    Contains("less than two pulse widths"));
}

TEST_CASE("GPIO turntable rejects a line used twice and names a missing one", "[gpio]") {
  TableRig rig;
  auto o = rig.options();
  o.dir_line = GpioLineSpec{std::nullopt, "STEP"};
  CHECK_THROWS_WITH(GpioTurntable(rig.gpio, o, rig.clock), Contains("dir line: the line is used twice"));
  o = rig.options();
  o.home_line = GpioLineSpec{std::nullopt, "HOMING"};
  CHECK_THROWS_WITH(GpioTurntable(rig.gpio, o, rig.clock), Contains("home line: no line named \"HOMING\""));
}
