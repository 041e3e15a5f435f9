// A session's brackets and dark frames as rectification inputs, on small sessions written here
// with known values: the grouping by view and LED, the dark frames per view and exposure (never
// inputs themselves), the merge against a closed form, the single-exposure path, and bad input.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>

#include "calibration/session_brackets.hpp"
#include "core/error.hpp"
#include "support/temp_dir.hpp"

using namespace btfkit;
using namespace btfkit::calibration;
using Catch::Matchers::Contains;

namespace {

constexpr int kW = 24, kH = 16;

// Radiance (value per microsecond) of pixel (x, y), channel c: spans 3 decades over the image.
double radiance(int x, int y, int c) { return 2e-6 * std::pow(10.0, 3.0 * (x + kW * y) / (kW * kH - 1)) * (1 + 0.1 * c); }
// The dark frame's value at a pixel and exposure: a black level plus a fixed pattern of dark current.
double dark_value(int x, int y, double t_us) { return 0.01 + 1e-8 * t_us * (1 + (x * 7 + y * 3) % 5); }

struct Builder {
  test::TempDir dir{"session-brackets"};
  Session s;
  long next = 0;
  Builder() {
    s.dir = dir.path;
    std::filesystem::create_directories(dir.path / "frames");
    s.header.cameras.push_back({"cam0", CameraModel{}, 16, Transfer::Linear, 3});
    s.header.cameras.push_back({"cam1", CameraModel{}, 16, Transfer::Linear, 3});
  }
  // A frame of view `view` (camera = view % 2), LED `light` (-1: dark), noiseless: the dark plus
  // t * radiance, clipped at 1.
  void frame(int view, int light, double t_us, double offset = 0, int width = kW) {
    Image im(width, kH, 3);
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < width; ++x)
        for (int c = 0; c < 3; ++c)
          im.at(x, y, c) = float(std::min(1.0, dark_value(x, y, t_us) + offset +
                                                   (light >= 0 ? t_us * radiance(x, y, c) : 0.0)));
    FrameRecord r;
    r.frame = next++;
    char name[32];
    std::snprintf(name, sizeof name, "frames/%06ld.exr", r.frame);
    r.file = name;
    r.camera = view % 2 ? "cam1" : "cam0";
    r.view = view;
    r.light = light;
    r.exposure_us = t_us;
    ImageWriteOptions w;
    w.depth = PixelDepth::Float;
    save_image(im, s.dir / r.file, w);
    s.frames.push_back(r);
  }
  // The capture order of a plan: per view, the dark frames, then every LED at every exposure.
  void plan(int views, int lights, const std::vector<double>& exposures, int darks) {
    for (int v = 0; v < views; ++v) {
      for (int d = 0; d < darks; ++d)
        for (double t : exposures) frame(v, -1, t, d % 2 ? 1e-4 : -1e-4);  // their mean is dark_value
      for (int l = 0; l < lights; ++l)
        for (double t : exposures) frame(v, l, t);
    }
  }
};

SessionMergeOptions known_noise() {
  SessionMergeOptions o;
  o.hdr.gain = 5e-5;
  o.hdr.read_noise = 2e-4;
  return o;
}

}  // namespace

TEST_CASE("a bracketed session is one input per view and LED, with its frames and dark frames", "[brackets]") {
  Builder b;
  b.plan(2, 3, {1000, 4000, 16000}, 2);
  const SessionInputs in = session_inputs(b.s, known_noise());
  REQUIRE(in.units == "value_per_us");
  REQUIRE(in.inputs.size() == 6);  // 2 views x 3 LEDs; no dark frame is an input
  REQUIRE(in.brackets == 6);
  REQUIRE(in.dark_frames == 12);
  // View 0: frames 0-5 are its dark frames, 6-8 LED 0's bracket, 9-11 LED 1's, ...
  const rectify::BatchInput& first = in.inputs[0];
  CHECK(first.index == 6);
  CHECK(first.source == "frames/000006.exr");
  CHECK(first.camera == "cam0");
  CHECK(*first.context.light == 0);
  CHECK_FALSE(first.context.exposure_us.has_value());
  CHECK(first.truth_scale == 1000);  // the merge is compared with frame 6's ideal, at 1000 us
  REQUIRE(first.sources.size() == 3);
  CHECK(first.sources[2]["file"] == "frames/000008.exr");
  CHECK(first.sources[2]["exposure_us"] == 16000);
  CHECK(first.sources[2]["dark"] == nlohmann::json({"frames/000002.exr", "frames/000005.exr"}));
  CHECK(in.inputs[3].camera == "cam1");
  CHECK(in.inputs[3].index == 6 + 9 + 6);
  CHECK(in.radiometry["dark_frames"]["subtracted"] == true);
  CHECK(in.radiometry["merge"]["exposures_us"] == nlohmann::json({1000.0, 4000.0, 16000.0}));
}

TEST_CASE("a merged bracket is the radiance of the closed form, with each exposure's own dark frame", "[brackets]") {
  Builder b;
  b.plan(1, 1, {1000, 4000, 16000}, 2);
  const SessionInputs in = session_inputs(b.s, known_noise());
  REQUIRE(in.inputs.size() == 1);
  const rectify::PreparedPhoto p = in.inputs[0].prepare();
  REQUIRE(p.photo.width == kW);
  long all_saturated = 0;
  double worst = 0;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      // Saturated in every exposure: 1000 us reaches the 0.98 threshold (channel 2 is the brightest).
      const bool clipped = dark_value(x, y, 1000) + 1000 * radiance(x, y, 2) >= 0.98;
      CHECK(p.valid.at(x, y) == (clipped ? 0.0f : 1.0f));
      all_saturated += clipped;
      if (clipped) continue;
      for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(p.photo.at(x, y, c) / radiance(x, y, c) - 1));
    }
  // Noiseless values in float32 files: exact to float precision. The dark current of the pattern
  // is up to 5e-8 per us, 2.5 % of the darkest pixel: a dark frame of another exposure, or none,
  // would be far outside this.
  CHECK(worst < 2e-4);
  CHECK(all_saturated > 0);
  CHECK(p.hdr["all_saturated"] == all_saturated);
}

TEST_CASE("the noise model is fitted once per camera from its first bracket", "[brackets]") {
  Builder b;
  b.plan(2, 1, {1000, 4000, 16000}, 1);
  // Noiseless frames have no noise to fit: the error says which camera and what to give.
  REQUIRE_THROWS_WITH(session_inputs(b.s, {}), Contains("camera 'cam0'") && Contains("--gain, --read-noise"));
  const SessionInputs in = session_inputs(b.s, known_noise());
  REQUIRE(in.noise.size() == 2);
  CHECK(in.noise.at("cam1").gain == 5e-5);
  CHECK_FALSE(in.noise.at("cam1").estimated);
}

TEST_CASE("one exposure with dark frames: the value less the mean dark, saturation judged as stored", "[brackets]") {
  Builder b;
  b.plan(1, 2, {4000}, 2);
  const SessionInputs in = session_inputs(b.s, {});
  REQUIRE(in.units == "value");
  REQUIRE(in.inputs.size() == 2);
  CHECK(in.inputs[0].context.exposure_us == 4000);
  CHECK(in.inputs[0].truth_scale == 1);
  const rectify::PreparedPhoto p = in.inputs[1].prepare();
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const double raw = std::min(1.0, dark_value(x, y, 4000) + 4000 * radiance(x, y, 2));
      CHECK(p.valid.at(x, y) == (raw >= 0.98 ? 0.0f : 1.0f));
      CHECK(p.photo.at(x, y, 2) == Approx(raw - dark_value(x, y, 4000)).margin(1e-6));
    }
}

TEST_CASE("one exposure and no dark frames: the frames as stored, dark frames left out", "[brackets]") {
  Builder b;
  b.plan(1, 2, {4000}, 0);
  const SessionInputs plain = session_inputs(b.s, {});
  REQUIRE(plain.inputs.size() == 2);
  CHECK_FALSE(plain.inputs[0].prepare);
  CHECK(plain.radiometry.is_null());
  Builder d;
  d.plan(1, 2, {4000}, 1);
  SessionMergeOptions no_dark;
  no_dark.use_dark_frames = false;
  const SessionInputs in = session_inputs(d.s, no_dark);
  REQUIRE(in.inputs.size() == 2);  // the dark frame is not an input
  CHECK(in.inputs[0].index == 1);
  CHECK_FALSE(in.inputs[0].prepare);
}

TEST_CASE("bad brackets and dark frames are refused with what is wrong", "[brackets]") {
  SECTION("two frames of one view and LED at the same exposure") {
    Builder b;
    b.plan(1, 2, {1000, 4000}, 0);
    b.frame(0, 1, 4000);
    REQUIRE_THROWS_WITH(session_inputs(b.s, known_noise()),
                        Contains("frames 3 and 4 are both of view 0, LED 1 at 4000 us"));
  }
  SECTION("a view with dark frames, but none at a frame's exposure") {
    Builder b;
    b.frame(0, -1, 1000);
    b.frame(0, 0, 1000);
    b.frame(0, 0, 4000);
    REQUIRE_THROWS_WITH(session_inputs(b.s, known_noise()),
                        Contains("000002.exr") && Contains("has dark frames, but none at 4000 us"));
  }
  SECTION("a dark frame of another size fails that input, naming the file") {
    Builder b;
    b.frame(0, -1, 1000, 0, kW / 2);
    b.frame(0, 0, 1000);
    b.frame(0, 1, 1000);
    const SessionInputs in = session_inputs(b.s, {});
    REQUIRE(in.inputs.size() == 2);
    REQUIRE_THROWS_WITH(in.inputs[0].prepare(), Contains("000001.exr") && Contains("dark frames are 12x16"));
  }
  SECTION("a bracket whose frames differ in size fails that input, saying so") {
    Builder b;
    b.frame(0, 0, 1000);
    b.frame(0, 0, 4000, 0, kW / 2);
    const SessionInputs in = session_inputs(b.s, known_noise());
    REQUIRE_THROWS_WITH(in.inputs[0].prepare(), Contains("image 1 is 12x16x3, image 0 is 24x16x3"));
  }
  SECTION("a dark frame brighter than the photo: masked and counted, not a NaN") {
    Builder b;
    b.frame(0, -1, 1000, 0.5);  // far brighter than any photo's dark
    b.frame(0, -1, 4000, 0.5);
    b.frame(0, 0, 1000);
    b.frame(0, 0, 4000);
    const rectify::PreparedPhoto p = session_inputs(b.s, known_noise()).inputs[0].prepare();
    long masked = 0;
    for (float v : p.valid.pixels) masked += v == 0;
    for (float v : p.photo.pixels) REQUIRE(std::isfinite(v));
    CHECK(masked > kW * kH / 2);
    CHECK(p.hdr["dark_brighter"].get<long>() > kW * kH / 2);
  }
}
