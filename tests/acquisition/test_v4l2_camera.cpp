#include "acquisition/v4l2_camera.hpp"

#include <linux/videodev2.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <memory>

#include "fake_v4l2_device.hpp"
#include "support/hardware_skip.hpp"
#include "support/temp_dir.hpp"

using namespace btfkit;
using namespace btfkit::acquisition;
using btfkit::test::FakeDeviceConfig;
using btfkit::test::FakeV4l2;
using btfkit::test::FakeV4l2Device;
using btfkit::test::grey_options;
using btfkit::test::kPeriodNs;
using Catch::Matchers::Contains;

namespace {

int scene_of(const Frame& frame) { return int(std::lround(frame.image.at(0, 0) * 255)); }
int exposure_code_of(const Frame& frame) { return int(std::lround(frame.image.at(1, 0) * 255)); }

struct Rig {
  FakeV4l2 kernel;
  FakeV4l2Device& device;
  explicit Rig(FakeDeviceConfig config = {}) : device(kernel.add_device("/dev/video0", std::move(config))) {}
};

}  // namespace

TEST_CASE("V4l2Camera opens with the documented ioctl sequence", "[v4l2]") {
  Rig rig;
  V4l2Camera camera(grey_options(), rig.kernel);
  const auto& dev = rig.device;

  const long querycap = dev.first_call("VIDIOC_QUERYCAP"), enum_fmt = dev.first_call("VIDIOC_ENUM_FMT"),
             s_fmt = dev.first_call("VIDIOC_S_FMT"), s_parm = dev.first_call("VIDIOC_S_PARM"),
             auto_off = dev.first_call(FakeV4l2Device::s_ctrl_entry(V4L2_CID_EXPOSURE_AUTO, V4L2_EXPOSURE_MANUAL)),
             exposure = dev.first_call(FakeV4l2Device::s_ctrl_entry(V4L2_CID_EXPOSURE_ABSOLUTE, 100)),
             reqbufs = dev.first_call("VIDIOC_REQBUFS"), querybuf = dev.first_call("VIDIOC_QUERYBUF"),
             mmap = dev.first_call("mmap"), qbuf = dev.first_call("VIDIOC_QBUF"),
             streamon = dev.first_call("VIDIOC_STREAMON");
  CHECK(dev.first_call("open") == 0);
  CHECK(querycap > 0);
  CHECK(querycap < enum_fmt);
  CHECK(enum_fmt < s_fmt);
  CHECK(s_fmt < s_parm);
  CHECK(s_parm < auto_off);
  CHECK(auto_off < exposure);  // manual mode before the absolute exposure (it is inactive otherwise)
  CHECK(exposure < reqbufs);
  CHECK(reqbufs < querybuf);
  CHECK(querybuf < mmap);
  CHECK(mmap < qbuf);
  CHECK(qbuf < streamon);
  CHECK(dev.count_calls("VIDIOC_QUERYBUF") == 4);
  CHECK(dev.count_calls("mmap") == 4);
  CHECK(dev.count_calls("VIDIOC_QBUF") == 4);

  CHECK(dev.streaming());
  CHECK(dev.mapped_buffers() == 4);
  CHECK(camera.buffer_count() == 4);
  CHECK(dev.pixel_format() == V4L2_PIX_FMT_GREY);
  CHECK(camera.width() == 64);
  CHECK(camera.height() == 48);
  CHECK(camera.frame_interval_s() == Approx(0.04));
  CHECK(dev.control(V4L2_CID_EXPOSURE_AUTO) == V4L2_EXPOSURE_MANUAL);
  CHECK(dev.control(V4L2_CID_EXPOSURE_AUTO_PRIORITY) == 0);
  CHECK(dev.control(V4L2_CID_AUTO_WHITE_BALANCE) == 0);
  CHECK(dev.control(V4L2_CID_EXPOSURE_ABSOLUTE) == 100);  // 10 ms in 100 us units
  CHECK(camera.id() == "usb-0000:00:14.0-1");            // no serial: the bus
}

TEST_CASE("V4l2Camera destructor stops streaming, unmaps every buffer, then closes", "[v4l2]") {
  Rig rig;
  { V4l2Camera camera(grey_options(), rig.kernel); }
  const auto& dev = rig.device;
  const auto& calls = dev.calls();
  const long streamoff = dev.first_call("VIDIOC_STREAMOFF"), first_munmap = dev.first_call("munmap"),
             close = dev.first_call("close");
  REQUIRE(streamoff >= 0);
  CHECK(streamoff < first_munmap);
  CHECK(dev.count_calls("munmap") == 4);
  CHECK(long(calls.size()) - 1 == close);  // the last call
  CHECK(calls[size_t(close) - 1] == "munmap");
  CHECK_FALSE(dev.streaming());
  CHECK(dev.mapped_buffers() == 0);
  CHECK(dev.open_file_handles() == 0);
}

TEST_CASE("V4l2Camera checks what the driver granted and names the device", "[v4l2]") {
  Rig rig;
  SECTION("a size the device does not have is adjusted by the driver, which is an error") {
    auto options = grey_options();
    options.width = 100;
    options.height = 80;
    CHECK_THROWS_WITH(V4l2Camera(options, rig.kernel),
                      Contains("/dev/video0") && Contains("asked for GREY 100 x 80") && Contains("granted GREY 64 x 48"));
  }
  SECTION("a pixel format the device does not offer") {
    auto options = grey_options();
    options.pixel_format = "MJPG";
    CHECK_THROWS_WITH(V4l2Camera(options, rig.kernel),
                      Contains("does not offer pixel format 'MJPG'") && Contains("offers: GREY, YUYV, H264"));
  }
  SECTION("an offered format that cannot be converted") {
    auto options = grey_options();
    options.pixel_format = "H264";
    options.width = 320;
    options.height = 240;
    CHECK_THROWS_WITH(V4l2Camera(options, rig.kernel), Contains("cannot be converted") && Contains("GREY, YUYV"));
  }
  SECTION("YUYV at another size streams colour frames") {
    auto options = grey_options();
    options.pixel_format = "YUYV";
    options.width = 160;
    options.height = 120;
    V4l2Camera camera(options, rig.kernel);
    CHECK(rig.device.width() == 160);
    rig.device.set_scene(235);
    const Frame frame = camera.fresh_frame(rig.device.now_ns());
    CHECK(frame.image.width == 160);
    CHECK(frame.image.channels == 3);
    CHECK(frame.image.at(5, 5, 1) == Approx(1.0f).margin(1e-5));  // Y 235, neutral chroma: white
  }
  // Each failed construction released everything it had taken.
  CHECK(rig.device.mapped_buffers() == 0);
  CHECK(rig.device.open_file_handles() == 0);
}

TEST_CASE("V4l2Camera refuses nodes that are not single-planar streaming capture devices", "[v4l2]") {
  FakeDeviceConfig config;
  SECTION("metadata node") {
    config.device_caps = V4L2_CAP_META_CAPTURE | V4L2_CAP_STREAMING;
    Rig rig(config);
    CHECK_THROWS_WITH(V4l2Camera(grey_options(), rig.kernel), Contains("not a video capture device"));
  }
  SECTION("multi-planar") {
    config.device_caps = V4L2_CAP_VIDEO_CAPTURE_MPLANE | V4L2_CAP_STREAMING;
    Rig rig(config);
    CHECK_THROWS_WITH(V4l2Camera(grey_options(), rig.kernel), Contains("multi-planar"));
  }
  SECTION("read() only") {
    config.device_caps = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_READWRITE;
    Rig rig(config);
    CHECK_THROWS_WITH(V4l2Camera(grey_options(), rig.kernel), Contains("streaming I/O"));
  }
  SECTION("timestamps that are not CLOCK_MONOTONIC") {
    config.timestamp_flags = V4L2_BUF_FLAG_TIMESTAMP_COPY;
    Rig rig(config);
    CHECK_THROWS_WITH(V4l2Camera(grey_options(), rig.kernel), Contains("not CLOCK_MONOTONIC"));
  }
  SECTION("a missing node") {
    FakeV4l2 empty;
    CHECK_THROWS_WITH(V4l2Camera(grey_options(), empty), Contains("/dev/video0: cannot open"));
  }
}

TEST_CASE("V4l2Camera refuses a device another handle is streaming from", "[v4l2]") {
  Rig rig;
  V4l2Camera first(grey_options(), rig.kernel);
  CHECK_THROWS_WITH(V4l2Camera(grey_options(), rig.kernel), Contains("another program"));
  CHECK(rig.device.streaming());
}

TEST_CASE("exposure is written in 100 us units, rounded, clamped, and bounded by the frame interval", "[v4l2]") {
  Rig rig;
  auto options = grey_options();
  options.frame_interval_s = 1.0;
  V4l2Camera camera(options, rig.kernel);
  camera.set_exposure_us(12'345);
  CHECK(rig.device.control(V4L2_CID_EXPOSURE_ABSOLUTE) == 123);
  CHECK(camera.exposure_us() == 12'300);
  camera.set_exposure_us(400'000);  // the control's maximum is 2500 (250 ms)
  CHECK(rig.device.control(V4L2_CID_EXPOSURE_ABSOLUTE) == 2500);
  CHECK(camera.exposure_us() == 250'000);
  const Frame frame = camera.fresh_frame(rig.device.now_ns());
  CHECK(frame.exposure_us == 250'000);
  CHECK(frame.image.meta.exposure_s == Approx(0.25));

  CHECK_THROWS_WITH(camera.set_exposure_us(1.5e6), Contains("longer than the frame interval"));
  CHECK_THROWS_WITH(camera.set_exposure_us(0), Contains("must be > 0"));

  Rig fast;
  auto at_25fps = grey_options();  // 40 ms frames
  at_25fps.exposure_us = 50'000;
  CHECK_THROWS_WITH(V4l2Camera(at_25fps, fast.kernel), Contains("set frame_interval_s to at least 0.05 s"));
}

TEST_CASE("gain maps linearly to the gain control through its value at unity", "[v4l2]") {
  Rig rig;
  auto options = grey_options();
  options.gain = 2.0;
  V4l2Camera camera(options, rig.kernel);  // default 32 means 1x
  CHECK(rig.device.control(V4L2_CID_GAIN) == 64);
  CHECK(camera.gain() == 2.0);
  camera.set_gain(100);  // clamped to the maximum, 255
  CHECK(rig.device.control(V4L2_CID_GAIN) == 255);
  CHECK(camera.gain() == Approx(255.0 / 32));
  CHECK(camera.fresh_frame(rig.device.now_ns()).gain == Approx(255.0 / 32));

  Rig other;
  options.gain_control_at_unity = 16;
  V4l2Camera calibrated(options, other.kernel);
  CHECK(other.device.control(V4L2_CID_GAIN) == 32);
}

TEST_CASE("frame interval is set with VIDIOC_S_PARM and the granted value checked", "[v4l2]") {
  SECTION("granted") {
    Rig rig;
    auto options = grey_options();
    options.frame_interval_s = 0.5;
    V4l2Camera camera(options, rig.kernel);
    CHECK(rig.device.frame_interval_ns() == 500'000'000);
    CHECK(camera.frame_interval_s() == Approx(0.5));
    const std::int64_t changed = rig.device.now_ns();
    CHECK(camera.fresh_frame(changed).t_monotonic_ns >= changed + 500'000'000);
  }
  SECTION("not offered") {
    Rig rig;
    auto options = grey_options();
    options.frame_interval_s = 0.4;
    CHECK_THROWS_WITH(V4l2Camera(options, rig.kernel), Contains("frame interval 0.4 s") && Contains("granted 0.5 s"));
  }
  SECTION("a device without V4L2_CAP_TIMEPERFRAME needs the interval stated") {
    FakeDeviceConfig config;
    config.timeperframe = false;
    Rig rig(config);
    auto options = grey_options();
    options.frame_interval_s = 0;
    CHECK_THROWS_WITH(V4l2Camera(options, rig.kernel), Contains("set frame_interval_s"));
    options.frame_interval_s = 0.04;
    V4l2Camera camera(options, rig.kernel);
    CHECK(camera.frame_interval_s() == Approx(0.04));
  }
}

TEST_CASE("buffer count requests are adjusted by the driver", "[v4l2]") {
  Rig rig;
  auto options = grey_options();
  options.buffer_count = 20;
  V4l2Camera camera(options, rig.kernel);
  CHECK(camera.buffer_count() == 8);  // the fake's maximum
  CHECK(rig.device.mapped_buffers() == 8);
}

TEST_CASE("fresh_frame never returns a frame of the previous light", "[v4l2]") {
  Rig rig;
  V4l2Camera camera(grey_options(), rig.kernel);
  auto& dev = rig.device;

  SECTION("frames queued before the change are drained, even when the queue overflowed") {
    dev.set_scene(1);
    dev.advance_ns(20 * kPeriodNs);  // 4 buffers filled with light 1, 16 frames lost
    dev.set_scene(2);
    const std::int64_t changed = dev.now_ns();
    const Frame frame = camera.fresh_frame(changed);
    CHECK(scene_of(frame) == 2);
    CHECK(frame.t_monotonic_ns >= changed + kPeriodNs);
    CHECK(dev.count_calls("VIDIOC_DQBUF") >= 5);  // 4 drained, then the fresh one
  }
  SECTION("changes in the middle of a frame, many times over") {
    for (int light = 1; light <= 12; ++light) {
      dev.advance_ns(kPeriodNs * (light % 3) + 7'000'000 * light % kPeriodNs);  // various phases
      dev.set_scene(light);
      const std::int64_t changed = dev.now_ns();
      const Frame frame = camera.fresh_frame(changed);
      INFO("light " << light);
      CHECK(scene_of(frame) == light);
      CHECK(frame.t_monotonic_ns >= changed + kPeriodNs);
      // The first such frame: the one before it started before changed + one period.
      CHECK(frame.t_monotonic_ns < changed + 2 * kPeriodNs + 1000);
    }
  }
  SECTION("a stale frame completed after the change, stamped before it, is skipped") {
    dev.set_scene(1);
    dev.advance_ns(3 * kPeriodNs);
    const std::int64_t before_change = dev.now_ns() - 10'000'000;
    camera.fresh_frame(dev.now_ns());  // empties the queue of done frames
    dev.set_scene(2);
    const std::int64_t changed = dev.now_ns();
    REQUIRE(dev.inject_stale_frame(before_change));  // shows light 1
    const Frame frame = camera.fresh_frame(changed);
    CHECK(scene_of(frame) == 2);
    CHECK(frame.t_monotonic_ns >= changed + kPeriodNs);
  }
  SECTION("a frame already fresh in the queue is returned without waiting") {
    dev.set_scene(5);
    const std::int64_t changed = dev.now_ns();
    dev.advance_ns(3 * kPeriodNs + kPeriodNs / 2);
    const std::int64_t before_call = dev.now_ns();
    const Frame frame = camera.fresh_frame(changed);
    CHECK(scene_of(frame) == 5);
    CHECK(dev.now_ns() == before_call);  // no poll: no simulated time passed
    CHECK(dev.count_calls("poll") == 0);
  }
}

TEST_CASE("skip_frames covers an exposure or a scene that the camera applies frames late", "[v4l2]") {
  Rig rig;
  auto& dev = rig.device;
  auto options = grey_options();
  SECTION("without skipping, the late exposure shows (the trap is real)") {
    // (With control_latency_frames 2 the camera waits it out and records the right exposure:
    // test_v4l2_timestamps.cpp.)
    V4l2Camera camera(options, rig.kernel);
    dev.set_exposure_delay_frames(2);
    dev.advance_ns(5 * kPeriodNs);  // 10 ms has been in effect for a while
    camera.set_exposure_us(20'000);
    const Frame frame = camera.fresh_frame(dev.now_ns());
    CHECK(exposure_code_of(frame) == 100);  // still 10 ms
  }
  SECTION("skip_frames 2 waits it out") {
    options.skip_frames = 2;
    V4l2Camera camera(options, rig.kernel);
    dev.set_exposure_delay_frames(2);
    dev.advance_ns(5 * kPeriodNs);
    const std::uint32_t before = dev.next_sequence();
    camera.set_exposure_us(20'000);
    const Frame frame = camera.fresh_frame(dev.now_ns());
    CHECK(exposure_code_of(frame) == 200);
    CHECK(frame.exposure_us == 20'000);
    // The in-progress frame, the first fresh one, and two skipped: the fourth from here.
    CHECK(frame.sequence == before + 3);
  }
  SECTION("a camera pipeline two frames deep, with skip_frames 1") {
    // One frame of delay is covered by the one-period margin of the timestamp rule; the second
    // needs the skip.
    options.skip_frames = 1;
    V4l2Camera camera(options, rig.kernel);
    dev.set_scene_delay_frames(2);
    for (int light = 1; light <= 5; ++light) {
      dev.advance_ns(kPeriodNs / 3);
      dev.set_scene(light);
      CHECK(scene_of(camera.fresh_frame(dev.now_ns())) == light);
    }
  }
}

TEST_CASE("a sequence gap while waiting is an error naming the missing frames", "[v4l2]") {
  Rig rig;
  auto& dev = rig.device;
  auto options = grey_options();
  options.skip_frames = 3;
  V4l2Camera camera(options, rig.kernel);
  const std::uint32_t n = dev.next_sequence();
  // When frame n + 1 is written, the device loses the two after it.
  dev.set_frame_writer([&dev, n](const test::FakeFrameInfo& info, std::span<std::uint8_t> bytes) {
    test::default_frame_writer(info, bytes);
    if (info.sequence == n + 1) dev.drop_next_frames(2);
  });
  const std::string missing = "sequence " + std::to_string(n + 2) + " to " + std::to_string(n + 3) + " missing";
  const std::string got = "got " + std::to_string(n + 1) + " then " + std::to_string(n + 4);
  CHECK_THROWS_WITH(camera.fresh_frame(dev.now_ns()), Contains(missing) && Contains(got) && Contains("dropped frames") &&
                                                          Contains("usb-0000:00:14.0-1 (/dev/video0)"));
  // The camera is still usable: the next call starts afresh.
  dev.set_frame_writer(test::default_frame_writer);
  dev.set_scene(9);
  CHECK(scene_of(camera.fresh_frame(dev.now_ns())) == 9);
}

TEST_CASE("EAGAIN after a wake-up and frames flagged V4L2_BUF_FLAG_ERROR are retried", "[v4l2]") {
  Rig rig;
  auto& dev = rig.device;
  V4l2Camera camera(grey_options(), rig.kernel);
  SECTION("spurious wake-ups") {
    dev.spurious_wakeups(3);
    dev.set_scene(4);
    CHECK(scene_of(camera.fresh_frame(dev.now_ns())) == 4);
    CHECK(dev.count_calls("poll") >= 5);  // 3 wake-ups for nothing, then the stale and the fresh frame
  }
  SECTION("corrupt frames") {
    const std::uint32_t n = dev.next_sequence();
    dev.corrupt_next_frames(2);  // the in-progress frame and the first fresh one
    CHECK(camera.fresh_frame(dev.now_ns()).sequence == n + 2);
  }
  SECTION("a device that only delivers corrupt frames") {
    dev.corrupt_next_frames(1000);
    CHECK_THROWS_WITH(camera.fresh_frame(dev.now_ns()), Contains("10 bad frames in a row") && Contains("V4L2_BUF_FLAG_ERROR"));
  }
}

TEST_CASE("a device that stops delivering times out with a clear error", "[v4l2]") {
  Rig rig;
  auto options = grey_options();
  options.timeout_s = 0.5;
  V4l2Camera camera(options, rig.kernel);
  rig.device.stall();
  const std::int64_t start = rig.device.now_ns();
  CHECK_THROWS_WITH(camera.fresh_frame(start), Contains("/dev/video0") && Contains("no frame within 0.58 s"));
  CHECK(rig.device.now_ns() - start == 580'000'000);  // one poll with the whole timeout
}

TEST_CASE("a device that vanishes gives device lost, and closing it still releases everything", "[v4l2]") {
  Rig rig;
  auto& dev = rig.device;
  auto camera = std::make_unique<V4l2Camera>(grey_options(), rig.kernel);
  SECTION("while waiting") {
    dev.vanish();
    CHECK_THROWS_WITH(camera->fresh_frame(dev.now_ns()), Contains("/dev/video0") && Contains("device lost"));
  }
  SECTION("with frames queued") {
    dev.advance_ns(3 * kPeriodNs);
    dev.vanish();
    CHECK_THROWS_WITH(camera->fresh_frame(dev.now_ns()), Contains("device lost") && Contains("No such device"));
    CHECK_THROWS_WITH(camera->set_exposure_us(5000), Contains("device lost"));
  }
  CHECK_NOTHROW(camera.reset());
  CHECK(dev.mapped_buffers() == 0);
  CHECK(dev.open_file_handles() == 0);
}

TEST_CASE("devices are listed and matched by card, bus and serial", "[v4l2]") {
  test::TempDir dir("v4l2");
  const auto dev_dir = dir.path / "dev", sysfs = dir.path / "sys";
  std::filesystem::create_directories(dev_dir);
  for (const char* name : {"video0", "video1", "video2", "video10", "video3", "videoX"}) std::ofstream(dev_dir / name);
  std::filesystem::create_directories(sysfs / "video2" / "device");
  std::ofstream(sysfs / "video2" / "serial") << "SN-0042\n";

  FakeV4l2 kernel;
  kernel.add_device((dev_dir / "video0").string());
  FakeDeviceConfig metadata;  // UVC's second node
  metadata.device_caps = V4L2_CAP_META_CAPTURE | V4L2_CAP_STREAMING;
  kernel.add_device((dev_dir / "video1").string(), metadata);
  FakeDeviceConfig other;
  other.card = "Bench Camera";
  other.bus_info = "usb-0000:00:14.0-2";
  kernel.add_device((dev_dir / "video2").string(), other);
  kernel.add_device((dev_dir / "video10").string(), other);
  // video3 has no device behind it: opening fails.
  const V4l2ScanOptions scan{dev_dir, sysfs};
  auto options = grey_options();
  options.scan = scan;

  SECTION("list") {
    const auto devices = list_v4l2_devices(kernel, scan);
    REQUIRE(devices.size() == 5);  // videoX is not a video node
    CHECK(devices[0].path == (dev_dir / "video0").string());
    CHECK(devices[3].path == (dev_dir / "video3").string());
    CHECK(devices[4].path == (dev_dir / "video10").string());
    CHECK(devices[0].card == "Fake UVC Camera");
    CHECK(devices[0].driver == "uvcvideo");
    CHECK(devices[0].can_capture);
    CHECK_FALSE(devices[1].can_capture);
    CHECK(devices[2].serial == "SN-0042");
    CHECK_THAT(devices[3].error, Contains("cannot open"));
    const auto& formats = devices[0].formats;
    REQUIRE(formats.size() == 3);
    CHECK(formats[1].fourcc == "YUYV");
    CHECK(formats[1].supported);
    CHECK_FALSE(formats[2].supported);
    CHECK(formats[2].compressed);
    REQUIRE(formats[0].sizes.size() == 3);
    CHECK(formats[0].sizes[2].width == 320);
    CHECK(formats[0].sizes[2].height == 240);
    CHECK(formats[0].sizes[2].intervals_s.size() == 6);
    CHECK(formats[0].sizes[2].intervals_s[0] == Approx(1.0 / 30));
    const auto exposure = std::find_if(devices[0].controls.begin(), devices[0].controls.end(),
                                       [](const V4l2ControlInfo& c) { return c.id == V4L2_CID_EXPOSURE_ABSOLUTE; });
    REQUIRE(exposure != devices[0].controls.end());
    CHECK(exposure->minimum == 1);
    CHECK(exposure->maximum == 2500);
    CHECK(exposure->value == 156);
    CHECK(devices[0].controls.size() == 6);
  }
  SECTION("match by serial, or by card skipping the metadata node") {
    auto serial = options, card = options;
    serial.match_serial = "0042";
    card.match_card = "UVC";
    card.id = "cam0";
    const V4l2Camera by_serial(serial, kernel), by_card(card, kernel);
    CHECK(by_serial.device_path() == (dev_dir / "video2").string());
    CHECK(by_serial.id() == "SN-0042");
    CHECK(by_card.device_path() == (dev_dir / "video0").string());
    CHECK(by_card.id() == "cam0");
  }
  SECTION("no match, or several") {
    options.match_card = "Nikon";
    CHECK_THROWS_WITH(V4l2Camera(options, kernel), Contains("no capture device matches") && Contains("Bench Camera"));
    options.match_card = "Bench";
    CHECK_THROWS_WITH(V4l2Camera(options, kernel), Contains("2 capture devices match"));
    options.match_bus_info = "-2";
    options.match_serial = "SN";
    CHECK_NOTHROW(V4l2Camera(options, kernel));  // every criterion must hold: only video2
  }
}

TEST_CASE("a real V4L2 device delivers a fresh frame (set BTFKIT_V4L2_DEVICE to run)", "[v4l2][.device]") {
  const char* device = test::device_or_skip("BTFKIT_V4L2_DEVICE", "BTFKIT_V4L2_DEVICE=/dev/video0");
  V4l2CameraOptions options;
  options.device = device;
  V4l2Camera camera(options);
  INFO("camera " << camera.id() << " " << fourcc_to_string(camera.pixel_format()) << " " << camera.width() << " x "
                 << camera.height() << ", frame interval " << camera.frame_interval_s() << " s");
  const std::int64_t changed = monotonic_ns();
  const Frame frame = camera.fresh_frame(changed);
  CHECK(frame.image.width == camera.width());
  CHECK(frame.image.height == camera.height());
  CHECK(frame.t_monotonic_ns >= changed + std::int64_t(camera.frame_interval_s() * 1e9) - 1000);
  CHECK(frame.t_monotonic_ns <= monotonic_ns());
  const Frame next = camera.fresh_frame(monotonic_ns());
  CHECK(next.sequence > frame.sequence);
}
