#include <cstdlib>
#include <filesystem>
#include <set>
#include <stdexcept>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "acquisition/fake_gpio.hpp"
#include "acquisition/gpio_dome.hpp"
#include "support/hardware_skip.hpp"

using namespace btfkit::acquisition;
using btfkit::test::FakeClock;
using btfkit::test::FakeGpio;
using Catch::Matchers::Contains;
using nlohmann::json;

namespace {

// gpiochip0: LED0..LED7 at offsets 0..7, an unnamed line 8, TRIG at 9, STROBE at 10.
struct DomeRig {
  FakeClock clock;
  FakeGpio gpio{clock};
  std::string chip = gpio.add_chip("fake-dome", {"LED0", "LED1", "LED2", "LED3", "LED4", "LED5", "LED6",
                                                 "LED7", "", "TRIG", "STROBE"});
};

GpioDomeOptions four_leds(bool active_low = false) {
  GpioDomeOptions o;
  for (unsigned i = 0; i < 4; ++i) o.leds.push_back({std::string(1, 'L') += std::to_string(i), GpioLineSpec{i, ""}});
  o.active_low = active_low;
  return o;
}

bool on(FakeGpio& gpio, const std::string& chip, unsigned offset) {
  return (gpio.level(chip, offset) != 0) != gpio.active_low(chip, offset);
}

// Replays the recorded physical levels of `leds` (with their active-low flag): the most LEDs on at
// any recorded instant.
int most_on_at_once(const FakeGpio& gpio, const std::set<unsigned>& leds, bool active_low) {
  std::set<unsigned> lit;
  size_t most = 0;
  for (const auto& c : gpio.history()) {
    if (!leds.count(c.offset)) continue;
    if ((c.level != 0) != active_low)
      lit.insert(c.offset);
    else
      lit.erase(c.offset);
    most = std::max(most, lit.size());
  }
  return int(most);
}

}  // namespace

TEST_CASE("GPIO dome maps LEDs by offset and by line name", "[gpio]") {
  DomeRig rig;
  GpioDomeOptions o;
  o.leds = {{"by-offset", GpioLineSpec{2, ""}}, {"by-name", GpioLineSpec{std::nullopt, "LED5"}}};
  GpioDome dome(rig.gpio, o, rig.clock);
  CHECK(dome.size() == 2);
  CHECK(dome.label(1) == "by-name");
  CHECK(dome.lines_of(1) == std::vector<std::string>{"gpiochip0 line 5 \"LED5\""});
  dome.switch_on(0);
  CHECK(rig.gpio.level(rig.chip, 2) == 1);
  CHECK(rig.gpio.level(rig.chip, 5) == 0);
  CHECK(dome.lit() == 0);
  dome.switch_on(1);
  CHECK(rig.gpio.level(rig.chip, 2) == 0);
  CHECK(rig.gpio.level(rig.chip, 5) == 1);
  CHECK(rig.gpio.consumer(rig.chip, 5) == "btfkit-dome");
  CHECK_THROWS_WITH(dome.switch_on(2), Contains("no LED 2"));
}

TEST_CASE("GPIO dome drives active-low LEDs low when on and high when off", "[gpio]") {
  DomeRig rig;
  GpioDome dome(rig.gpio, four_leds(true), rig.clock);
  for (unsigned i = 0; i < 4; ++i) CHECK(rig.gpio.level(rig.chip, i) == 1);
  dome.switch_on(2);
  CHECK(rig.gpio.level(rig.chip, 2) == 0);
  CHECK(rig.gpio.level(rig.chip, 1) == 1);
  dome.all_off();
  CHECK(dome.lit() == -1);
  for (unsigned i = 0; i < 4; ++i) CHECK(rig.gpio.level(rig.chip, i) == 1);
}

TEST_CASE("GPIO dome never has two LEDs on at any recorded instant", "[gpio]") {
  for (bool active_low : {false, true}) {
    DomeRig rig;
    GpioDome dome(rig.gpio, four_leds(active_low), rig.clock);
    for (int led : {0, 3, 1, 2, 0, 2, 3}) {
      dome.switch_on(led);
      CHECK(on(rig.gpio, rig.chip, unsigned(led)));
    }
    CHECK(most_on_at_once(rig.gpio, {0, 1, 2, 3}, active_low) == 1);
    // Seven switches: each LED switched on is recorded, and every one before it was switched off.
    int ons = 0;
    for (const auto& c : rig.gpio.history()) ons += (c.level != 0) != active_low;
    CHECK(ons == 7);
  }
}

TEST_CASE("GPIO dome groups are one dome index and switch their LEDs together", "[gpio]") {
  DomeRig rig;
  GpioDomeOptions o = four_leds();
  o.groups = {{"ring", {"L0", "L1"}}, {"top", {"L3"}}, {"all-but-top", {"L0", "L1", "L2"}}};
  GpioDome dome(rig.gpio, o, rig.clock);
  CHECK(dome.size() == 3);
  CHECK(dome.label(1) == "top");
  dome.switch_on(0);
  CHECK((on(rig.gpio, rig.chip, 0) && on(rig.gpio, rig.chip, 1)));
  CHECK_FALSE(on(rig.gpio, rig.chip, 2));
  CHECK_FALSE(on(rig.gpio, rig.chip, 3));
  dome.switch_on(1);
  CHECK_FALSE(on(rig.gpio, rig.chip, 0));
  CHECK_FALSE(on(rig.gpio, rig.chip, 1));
  CHECK(on(rig.gpio, rig.chip, 3));
  dome.switch_on(2);
  CHECK_FALSE(on(rig.gpio, rig.chip, 3));
  CHECK((on(rig.gpio, rig.chip, 0) && on(rig.gpio, rig.chip, 1) && on(rig.gpio, rig.chip, 2)));
  // At no instant were LEDs of "top" and of another group on together.
  std::set<unsigned> lit;
  for (const auto& c : rig.gpio.history()) {
    if (c.level) lit.insert(c.offset); else lit.erase(c.offset);
    CHECK_FALSE((lit.count(3) && lit.size() > 1));
  }
}

TEST_CASE("GPIO dome waits the settle time after switching on", "[gpio]") {
  DomeRig rig;
  GpioDomeOptions o = four_leds();
  o.settle_ms = 35;
  GpioDome dome(rig.gpio, o, rig.clock);
  dome.switch_on(1);
  const auto on_edge = rig.gpio.history().back();
  REQUIRE((on_edge.offset == 1 && on_edge.level == 1));
  CHECK(rig.clock.now_ns() - on_edge.t_ns == 35'000'000);
  const std::int64_t t = rig.clock.now_ns();
  dome.switch_on(1);  // already lit: nothing changes, nothing to wait for
  CHECK(rig.clock.now_ns() == t);
}

TEST_CASE("GPIO dome switches a line left on by a killed run off at construction", "[gpio]") {
  DomeRig rig;
  rig.gpio.leave_output(rig.chip, 3, 1);  // as after SIGKILL: unrequested, still high
  GpioDome dome(rig.gpio, four_leds(), rig.clock);
  CHECK(rig.gpio.requested(rig.chip, 3));
  CHECK(rig.gpio.level(rig.chip, 3) == 0);
  CHECK(dome.lit() == -1);
}

TEST_CASE("GPIO dome switches everything off and releases the lines on an exception", "[gpio]") {
  DomeRig rig;
  GpioDomeOptions o = four_leds(true);
  o.trigger = GpioTriggerOptions{GpioLineSpec{9, ""}, false, 100};
  try {
    GpioDome dome(rig.gpio, o, rig.clock);
    dome.switch_on(2);
    REQUIRE(rig.gpio.level(rig.chip, 2) == 0);
    throw std::runtime_error("capture failed");
  } catch (const std::runtime_error&) {
  }
  for (unsigned i = 0; i < 4; ++i) {
    CHECK(rig.gpio.level(rig.chip, i) == 1);  // active-low: off is high
    CHECK_FALSE(rig.gpio.requested(rig.chip, i));
  }
  CHECK_FALSE(rig.gpio.requested(rig.chip, 9));
  // And the lines can be requested again.
  GpioDome again(rig.gpio, o, rig.clock);
  CHECK(rig.gpio.requested(rig.chip, 0));
}

TEST_CASE("GPIO dome reports a busy line with chip, line and holder", "[gpio]") {
  DomeRig rig;
  rig.gpio.hold_line(rig.chip, 2, "other-app");
  try {
    GpioDome dome(rig.gpio, four_leds(), rig.clock);
    FAIL("a busy line must fail the dome");
  } catch (const GpioError& e) {
    CHECK_THAT(e.what(), Contains("gpiochip0 line 2 \"LED2\""));
    CHECK_THAT(e.what(), Contains("Device or resource busy"));
    CHECK_THAT(e.what(), Contains("other-app"));
  }
  // The lines requested before the busy one were released, off.
  CHECK_FALSE(rig.gpio.requested(rig.chip, 0));
  CHECK_FALSE(rig.gpio.requested(rig.chip, 1));
  CHECK(rig.gpio.level(rig.chip, 0) == 0);
  CHECK(rig.gpio.consumer(rig.chip, 2) == "other-app");
}

TEST_CASE("GPIO dome reports an unknown line name, an offset beyond the chip and an unknown chip", "[gpio]") {
  DomeRig rig;
  GpioDomeOptions o = four_leds();
  o.leds.push_back({"ghost", GpioLineSpec{std::nullopt, "LED99"}});
  CHECK_THROWS_WITH(GpioDome(rig.gpio, o, rig.clock),
                    Contains("gpiochip0: LED \"ghost\": no line named \"LED99\""));
  CHECK_FALSE(rig.gpio.requested(rig.chip, 0));  // resolved before any request
  o.leds.back().line = GpioLineSpec{40, ""};
  CHECK_THROWS_WITH(GpioDome(rig.gpio, o, rig.clock), Contains("no line 40 (the chip has lines 0..10)"));
  o.leds.back().line = GpioLineSpec{std::nullopt, "LED1"};  // the same line as L1
  CHECK_THROWS_WITH(GpioDome(rig.gpio, o, rig.clock), Contains("line 1 \"LED1\": LED \"ghost\": the line is used twice"));
  o = four_leds();
  o.chip = "gpiochip7";
  CHECK_THROWS_WITH(GpioDome(rig.gpio, o, rig.clock), Contains("GPIO chip \"gpiochip7\": open"));
  o.chip = "fake-dome";  // by label, as gpiod_chip_open_lookup
  GpioDome by_label(rig.gpio, o, rig.clock);
  CHECK(rig.gpio.requested(rig.chip, 0));
}

TEST_CASE("GPIO dome options from JSON with defaults, shorthands and every field", "[gpio]") {
  const json j = json::parse(R"({
    "chip": "gpiochip1", "consumer": "dome-a", "active_low": true, "settle_ms": 5,
    "leds": [{"label": "north", "line": "LED0"}, 7, "LED3"],
    "groups": [{"label": "pair", "leds": ["north", "led1"]}],
    "trigger": {"line": 9, "pulse_us": 40, "active_low": true},
    "strobe": {"line": "STROBE"}
  })");
  const auto o = j.get<GpioDomeOptions>();
  CHECK(o.chip == "gpiochip1");
  CHECK(o.consumer == "dome-a");
  CHECK(o.active_low);
  CHECK(o.settle_ms == 5);
  REQUIRE(o.leds.size() == 3);
  CHECK(o.leds[0].label == "north");
  CHECK(o.leds[0].line.name == "LED0");
  CHECK(o.leds[1].label == "led1");
  CHECK(o.leds[1].line.offset == 7u);
  CHECK(o.leds[2].line.name == "LED3");
  REQUIRE(o.groups.size() == 1);
  CHECK(o.groups[0].leds == std::vector<std::string>{"north", "led1"});
  REQUIRE(o.trigger);
  CHECK(o.trigger->pulse_us == 40);
  CHECK(o.trigger->active_low);
  REQUIRE(o.strobe);
  CHECK_FALSE(o.strobe->active_low);

  const auto d = json::parse(R"({"leds": [0]})").get<GpioDomeOptions>();
  CHECK(d.chip == "gpiochip0");
  CHECK(d.settle_ms == 20);
  CHECK_FALSE(d.active_low);
  CHECK_FALSE(d.trigger);
}

TEST_CASE("GPIO dome options reject unknown fields and bad values, naming them", "[gpio]") {
  auto parse = [](const char* text) { return parse_gpio_dome_options(json::parse(text), "rig.dome"); };
  CHECK_THROWS_WITH(parse(R"({"leds": [0], "setle_ms": 5})"), Contains("rig.dome: unknown field 'setle_ms'"));
  CHECK_THROWS_WITH(parse(R"({"leds": [{"line": 0, "lable": "x"}]})"),
                    Contains("rig.dome.leds[0]: unknown field 'lable'"));
  CHECK_THROWS_WITH(parse(R"({"leds": [0], "trigger": {"line": 1, "pulse": 3}})"),
                    Contains("rig.dome.trigger: unknown field 'pulse'"));
  CHECK_THROWS_WITH(parse(R"({"leds": [-1]})"), Contains("rig.dome.leds[0]"));
  CHECK_THROWS_WITH(parse(R"({"leds": [{"label": "a"}]})"), Contains("missing field 'line'"));
  CHECK_THROWS_WITH(parse(R"({"leds": []})"), Contains("no LEDs"));
  CHECK_THROWS_WITH(parse(R"({"leds": [0, {"label": "led0", "line": 1}]})"), Contains("two LEDs labelled \"led0\""));
  CHECK_THROWS_WITH(parse(R"({"leds": [0], "groups": [{"label": "g", "leds": ["nope"]}]})"),
                    Contains("unknown LED \"nope\""));
  CHECK_THROWS_WITH(parse(R"({"leds": [0], "settle_ms": -1})"), Contains("settle_ms"));
  CHECK_THROWS_WITH(parse(R"({"leds": [0], "settle_ms": "long"})"), Contains("field 'settle_ms'"));
}

TEST_CASE("GPIO dome trigger pulses its line and wait_strobe returns the strobe edge time", "[gpio]") {
  DomeRig rig;
  GpioDomeOptions o = four_leds();
  o.trigger = GpioTriggerOptions{GpioLineSpec{std::nullopt, "TRIG"}, true, 50};
  o.strobe = GpioStrobeOptions{GpioLineSpec{std::nullopt, "STROBE"}, false};
  GpioDome dome(rig.gpio, o, rig.clock);
  CHECK(rig.gpio.level(rig.chip, 9) == 1);  // active-low trigger idles high
  rig.gpio.clear_history();
  dome.trigger();
  const auto pulse = rig.gpio.history_of(rig.chip, 9);
  REQUIRE(pulse.size() == 2);
  CHECK(pulse[0].level == 0);
  CHECK(pulse[1].level == 1);
  CHECK(pulse[1].t_ns - pulse[0].t_ns == 50'000);

  const std::int64_t t0 = rig.clock.now_ns();
  rig.gpio.schedule_input(rig.chip, 10, 1, t0 + 2'000'000);
  rig.gpio.schedule_input(rig.chip, 10, 0, t0 + 3'000'000);
  rig.gpio.schedule_input(rig.chip, 10, 1, t0 + 4'000'000);
  CHECK(dome.wait_strobe(10'000'000) == t0 + 2'000'000);
  CHECK(dome.wait_strobe(10'000'000) == t0 + 4'000'000);  // the falling edge is not a strobe
  const std::int64_t t1 = rig.clock.now_ns();
  CHECK_FALSE(dome.wait_strobe(1'000'000));
  CHECK(rig.clock.now_ns() - t1 == 1'000'000);

  GpioDome plain_dome(rig.gpio, [] {
    GpioDomeOptions p;
    p.leds = {{"x", GpioLineSpec{7, ""}}};
    return p;
  }(), rig.clock);
  CHECK_FALSE(plain_dome.has_trigger());
  CHECK_THROWS_WITH(plain_dome.trigger(), Contains("no trigger line"));
  CHECK_THROWS_WITH(plain_dome.wait_strobe(1), Contains("no strobe line"));
}

TEST_CASE("GPIO chip listing shows the dome's lines as used outputs with their consumer", "[gpio]") {
  DomeRig rig;
  GpioDome dome(rig.gpio, four_leds(true), rig.clock);
  const auto chips = rig.gpio.list_chips();
  REQUIRE(chips.size() == 1);
  CHECK(chips[0].label == "fake-dome");
  REQUIRE(chips[0].lines.size() == 11);
  const auto& l1 = chips[0].lines[1];
  CHECK((l1.name == "LED1" && l1.used && l1.output && l1.active_low && l1.consumer == "btfkit-dome"));
  CHECK_FALSE(chips[0].lines[8].used);
}

TEST_CASE("libgpiod backend names a chip it cannot open and lists the chips in dev", "[gpio]") {
  CHECK_THROWS_WITH(system_gpio().open_chip("no-such-gpiochip"),
                    Contains("GPIO chip \"no-such-gpiochip\": open: No such file or directory"));
  size_t in_dev = 0;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator("/dev", ec))
    in_dev += e.path().filename().string().rfind("gpiochip", 0) == 0;
  CHECK(list_gpio_chips().size() == in_dev);
}

TEST_CASE("libgpiod backend toggles the real line named by BTFKIT_GPIO_CHIP and BTFKIT_GPIO_LINE", "[gpio][.device]") {
  const char* chip_env = btfkit::test::device_or_skip("BTFKIT_GPIO_CHIP", "BTFKIT_GPIO_CHIP=gpiochip0 BTFKIT_GPIO_LINE=17");
  const char* line_env = std::getenv("BTFKIT_GPIO_LINE");
  const unsigned offset = line_env ? unsigned(std::stoul(line_env)) : 0u;
  auto chip = system_gpio().open_chip(chip_env);
  REQUIRE(offset < chip->num_lines());
  auto find_info = [&] {
    for (const auto& c : list_gpio_chips())
      if (c.name == chip->name()) return c.lines.at(offset);
    FAIL("chip " << chip->name() << " missing from list_gpio_chips()");
    return GpioLineInfo{};
  };
  {
    auto out = chip->request_output(offset, {"btfkit-test", false, false});
    const auto info = find_info();
    CHECK(info.used);
    CHECK(info.output);
    CHECK(info.consumer == "btfkit-test");
    for (int i = 0; i < 4; ++i) out->set(i % 2 == 0);
    out->set(false);
    // The line is now held: a second request is refused with EBUSY.
    CHECK_THROWS_WITH(chip->request_output(offset, {"btfkit-test-2", false, false}), Contains("busy"));
  }
  CHECK_FALSE(find_info().used);
}
