// The V4L2 camera's freshness rule against what the kernel reports: the timestamp source of the
// buffer (start of exposure or end of frame), a rolling shutter whose exposure spans more than a
// frame interval, and controls a camera applies frames late (docs/camera-v4l2.md, "Fresh frames").
// The truth is the fake device's: each frame's first pixel shows the scene when its first row
// began exposing, its last pixel the scene when its last row finished, and pixels 1 and 2 the
// exposure and gain control values it was taken with.
#include <linux/videodev2.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <nlohmann/json.hpp>

#include "acquisition/v4l2_camera.hpp"
#include "fake_v4l2_device.hpp"

using namespace btfkit;
using namespace btfkit::acquisition;
using btfkit::test::FakeDeviceConfig;
using btfkit::test::FakeV4l2;
using btfkit::test::FakeV4l2Device;
using btfkit::test::grey_options;
using btfkit::test::kPeriodNs;
using Catch::Matchers::Contains;

namespace {

int code_at(const Frame& frame, int x, int y) { return int(std::lround(frame.image.at(x, y) * 255)); }
int first_row_scene(const Frame& f) { return code_at(f, 0, 0); }
int last_row_scene(const Frame& f) { return code_at(f, f.image.width - 1, f.image.height - 1); }
int exposure_code(const Frame& f) { return code_at(f, 1, 0); }
int gain_code(const Frame& f) { return code_at(f, 2, 0); }

// A rolling-shutter camera: rows read out over 30 ms of the 40 ms interval, stamped as `source`.
FakeDeviceConfig rolling_shutter(std::uint32_t source) {
  FakeDeviceConfig config;
  config.timestamp_flags = V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC | source;
  config.rolling_readout_ns = 30'000'000;
  return config;
}

// Lets time pass until `phase_ns` into the next frame slot.
void advance_to_phase(FakeV4l2Device& dev, std::int64_t phase_ns) {
  dev.advance_ns(dev.next_frame_start_ns() + phase_ns - dev.now_ns());
}

}  // namespace

TEST_CASE("an end-of-frame timestamp: a rolling-shutter frame is fresh only when its first row began after the change", "[v4l2]") {
  FakeV4l2 kernel;
  FakeV4l2Device& dev = kernel.add_device("/dev/video0", rolling_shutter(V4L2_BUF_FLAG_TSTAMP_SRC_EOF));
  auto options = grey_options();
  options.exposure_us = 40'000;  // a whole interval: the first row starts 70 ms before the frame's end
  V4l2Camera camera(options, kernel);

  SECTION("a change late in a frame slot") {
    // The first frame ending one interval after the change began exposing 30 ms before it.
    dev.advance_ns(3 * kPeriodNs);
    advance_to_phase(dev, 35'000'000);
    dev.set_scene(7);
    const std::int64_t changed = dev.now_ns();
    const Frame frame = camera.fresh_frame(changed);
    CHECK(first_row_scene(frame) == 7);
    CHECK(last_row_scene(frame) == 7);
    CHECK(exposure_code(frame) == 400 % 256);
    CHECK(frame.exposure_us == 40'000);
    // Recorded as the (conservatively early) start of exposure, not the end of the frame.
    CHECK(frame.t_monotonic_ns >= changed + kPeriodNs);
  }
  SECTION("changes at every phase of the slot") {
    for (int light = 1; light <= 16; ++light) {
      advance_to_phase(dev, (light - 1) * 2'500'000);
      dev.set_scene(light);
      const std::int64_t changed = dev.now_ns();
      const Frame frame = camera.fresh_frame(changed);
      INFO("light " << light << ", changed " << (light - 1) * 2.5 << " ms into the slot");
      CHECK(first_row_scene(frame) == light);
      CHECK(last_row_scene(frame) == light);
      CHECK(frame.t_monotonic_ns >= changed + kPeriodNs);
      CHECK(frame.t_monotonic_ns < changed + 2 * kPeriodNs + 1000);  // the first frame the rule allows
    }
  }
}

TEST_CASE("a start-of-exposure timestamp is taken as the start of the exposure", "[v4l2]") {
  // The same rolling shutter stamped at the start of exposure: no readout or exposure margin is
  // needed, so the first frame starting one interval after the change is returned.
  FakeV4l2 kernel;
  FakeV4l2Device& dev = kernel.add_device("/dev/video0", rolling_shutter(V4L2_BUF_FLAG_TSTAMP_SRC_SOE));
  auto options = grey_options();
  options.exposure_us = 40'000;
  V4l2Camera camera(options, kernel);
  for (int light = 1; light <= 16; ++light) {
    advance_to_phase(dev, (light - 1) * 2'500'000);
    dev.set_scene(light);
    const std::int64_t changed = dev.now_ns();
    const Frame frame = camera.fresh_frame(changed);
    INFO("light " << light);
    CHECK(first_row_scene(frame) == light);
    CHECK(frame.t_monotonic_ns >= changed + kPeriodNs);
    CHECK(frame.t_monotonic_ns < changed + 2 * kPeriodNs + 1000);
  }
}

TEST_CASE("a frame is recorded with the exposure and gain it was taken with", "[v4l2]") {
  FakeV4l2 kernel;
  FakeV4l2Device& dev = kernel.add_device("/dev/video0");

  SECTION("a change time older than the exposure write: frames queued before the write are not returned") {
    V4l2Camera camera(grey_options(), kernel);  // 10 ms
    dev.set_scene(3);
    const std::int64_t lit = dev.now_ns();
    dev.advance_ns(5 * kPeriodNs);  // the queue fills with 10 ms frames of this light
    camera.set_exposure_us(20'000);
    const Frame frame = camera.fresh_frame(lit);
    CHECK(exposure_code(frame) == 200);
    CHECK(frame.exposure_us == 20'000);
    CHECK(frame.image.meta.exposure_s == Approx(0.02));
  }
  SECTION("the same for a gain write") {
    V4l2Camera camera(grey_options(), kernel);  // gain 32 = 1x
    const std::int64_t lit = dev.now_ns();
    dev.advance_ns(5 * kPeriodNs);
    camera.set_gain(2);
    const Frame frame = camera.fresh_frame(lit);
    CHECK(gain_code(frame) == 64);
    CHECK(frame.gain == 2);
  }
  SECTION("a camera that applies controls two frames late, with control_latency_frames 2") {
    auto options = grey_options();
    options.control_latency_frames = 2;
    V4l2Camera camera(options, kernel);
    dev.set_exposure_delay_frames(2);
    const double bracket_us[] = {5'000, 20'000, 10'000, 40'000, 2'000};
    for (size_t i = 0; i < std::size(bracket_us); ++i) {
      dev.advance_ns(kPeriodNs / 3 + std::int64_t(i) * 7'000'000);
      camera.set_exposure_us(bracket_us[i]);
      camera.set_gain(i % 2 ? 1.0 : 1.5);
      const Frame frame = camera.fresh_frame(dev.now_ns());
      INFO("exposure " << bracket_us[i] << " us");
      CHECK(exposure_code(frame) == int(std::lround(bracket_us[i] / 100)) % 256);
      CHECK(frame.exposure_us == bracket_us[i]);
      CHECK(gain_code(frame) == (i % 2 ? 32 : 48));
      CHECK(frame.gain == (i % 2 ? 1.0 : 1.5));
    }
  }
}

TEST_CASE("control_latency_frames is read from the rig file's v4l2 object and checked", "[v4l2]") {
  V4l2CameraOptions options;
  from_json(nlohmann::json{{"control_latency_frames", 3}}, options);
  CHECK(options.control_latency_frames == 3);
  CHECK(V4l2CameraOptions{}.control_latency_frames == 1);
  FakeV4l2 kernel;
  kernel.add_device("/dev/video0");
  auto bad = grey_options();
  bad.control_latency_frames = -1;
  CHECK_THROWS_WITH(V4l2Camera(bad, kernel), Contains("control_latency_frames must be in 0..100, got -1"));
}
