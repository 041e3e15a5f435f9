// The radiometric calibration against the simulator's truth: a dome whose LEDs differ in intensity
// and colour and have a beam, a camera with vignetting, a sensor with a black level and dark
// current. Fitted from one white-tile session, it recovers the LEDs' relative intensities, and a
// second white session (the same rig, its own noise) normalised with it is flat within 1 % under
// every LED, which it is not without; a material's reflectance matches the truth's.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "calibration/radiometry_fit.hpp"
#include "calibration/session_rectification.hpp"
#include "core/error.hpp"
#include "rectify/batch.hpp"
#include "sim/sim_capture.hpp"
#include "support/sim_fixture.hpp"

using namespace btfkit;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

sim::SimConfig rig(const std::string& material, std::uint64_t noise_seed) {
  sim::SimConfig c = test::small_sim_config();
  c.material.name = material;
  c.noise_seed = noise_seed;
  c.camera.width = 480;
  c.camera.height = 360;
  c.camera.vignetting_power = 4;
  c.views = {3, 45, {}};
  c.dome.layout = {6, 70, {}};
  c.dome.intensity_spread = 0.1;
  c.dome.colour_spread = 0.03;
  c.dome.beam_exponent = 1;
  c.sensor.black_level = 0.01;
  c.sensor.dark_current_e_per_s = 50;
  c.sensor.dark_current_spread = 0.5;
  c.truth_white = true;
  return c;
}

// Captures a session with dark frames and rectifies it (with `radiometry`, as reflectance).
rectify::RectifiedSet capture_and_rectify(const sim::SimConfig& c, const fs::path& dir, const std::string& name,
                                          const RadiometryModel* radiometry = nullptr, double texels_per_mm = 2) {
  sim::SimRunOptions run;
  run.dark_frames = 2;
  sim::run_sim_capture(c, dir / name, {.enabled = false}, run);
  calibration::SessionRectificationOptions o;
  o.texels_per_mm = texels_per_mm;
  const auto job = calibration::prepare_session_rectification(dir / name, o);
  if (radiometry) job->header.units = "reflectance";
  rectify::BatchOptions b;
  b.progress.enabled = false;
  b.radiometry = radiometry;
  const auto summary = rectify::rectify_batch(job->inputs, job->header, dir / (name + ".r"), {}, b,
                                              job->truth ? &*job->truth : nullptr);
  REQUIRE(summary.rejected == 0);
  return rectify::read_rectified_set(dir / (name + ".r"));
}

// The largest deviation, over 8 x 8-texel blocks (4 mm: the noise of a block is then 0.1 %) (1 mm from the edge inward), of a block's mean from
// the image's mean, relative, in the worst channel: how far from flat a texture of a uniform tile is.
double non_flatness(const rectify::RectifiedSet& set, const rectify::RectifiedRecord& r, double scale) {
  const Image t = load_image(set.dir / r.texture), m = load_image(set.dir / r.mask);
  const int B = 8, margin = int(std::ceil(set.header.texture.texels_per_mm));
  double worst = 0;
  for (int c = 0; c < 3; ++c) {
    std::vector<double> means;
    for (int by = margin; by + B <= t.height - margin; by += B)
      for (int bx = margin; bx + B <= t.width - margin; bx += B) {
        double s = 0;
        int n = 0;
        for (int y = by; y < by + B; ++y)
          for (int x = bx; x < bx + B; ++x)
            if (m.at(x, y) > 0.5f) s += t.at(x, y, c) * scale, ++n;
        if (n == B * B) means.push_back(s / n);
      }
    REQUIRE(means.size() > 20);
    double mean = 0;
    for (double v : means) mean += v / double(means.size());
    for (double v : means) worst = std::max(worst, std::abs(v / mean - 1));
  }
  return worst;
}

}  // namespace

TEST_CASE("radiometric calibration: LED intensities recovered, a second white tile flat within 1 % under every LED, "
          "reflectance as the truth's", "[radiometry][sim][heavy]") {
  test::TempDir dir("radiometry-sim");
  const rectify::RectifiedSet white = capture_and_rectify(rig("white", 0), dir.path, "white");
  const calibration::RadiometryFitResult fit = calibration::fit_radiometry(white);
  const RadiometryModel& model = fit.model;
  REQUIRE(model.leds.size() == 6);
  CHECK(fit.report.rms_percent < 0.5);

  // The truth's LED intensities, relative to their mean per channel, against the fit's.
  const nlohmann::json truth_leds = truth::read_ground_truth(dir.path / "white").header.extra["led_intensity_rgb"];
  Eigen::Vector3d mean_fit = Eigen::Vector3d::Zero(), mean_true = Eigen::Vector3d::Zero();
  for (const auto& l : model.leds)
    for (int c = 0; c < 3; ++c)
      mean_fit[c] += l.rgb[c] / 6, mean_true[c] += truth_leds[size_t(l.index)][size_t(c)].get<double>() / 6;
  double worst_led = 0, spread = 0;
  for (const auto& l : model.leds)
    for (int c = 0; c < 3; ++c) {
      const double t = truth_leds[size_t(l.index)][size_t(c)].get<double>() / mean_true[c];
      worst_led = std::max(worst_led, std::abs(l.rgb[c] / mean_fit[c] / t - 1));
      spread = std::max(spread, std::abs(t - 1));
    }
  std::printf("radiometry: LED intensities within %.3f %% of the truth's (which spread by %.1f %%)\n",
              100 * worst_led, 100 * spread);
  CHECK(spread > 0.05);  // the LEDs do differ
  CHECK(worst_led < 0.005);

  // A second white session on the same rig, its own noise: flat after normalisation, not before.
  const rectify::RectifiedSet normalised = capture_and_rectify(rig("white", 7), dir.path, "white2", &model);
  REQUIRE(normalised.header.units == "reflectance");
  double worst_after = 0, least_before = 1;
  const rectify::RectifiedSet plain = [&] {
    calibration::SessionRectificationOptions o;
    o.texels_per_mm = 2;
    const auto job = calibration::prepare_session_rectification(dir.path / "white2", o);
    rectify::BatchOptions b;
    b.progress.enabled = false;
    rectify::rectify_batch(job->inputs, job->header, dir.path / "white2.plain", {}, b);
    return rectify::read_rectified_set(dir.path / "white2.plain");
  }();
  double albedo_error = 0;
  for (size_t i = 0; i < normalised.records.size(); ++i) {
    const auto& r = normalised.records[i];
    worst_after = std::max(worst_after, non_flatness(normalised, r, 1));
    least_before = std::min(least_before, non_flatness(plain, plain.records[i], 1));
    // The level: the tile's albedo (0.99) over the model's (0.99): 1 within the noise.
    const Image t = load_image(normalised.dir / r.texture), m = load_image(normalised.dir / r.mask);
    double s = 0;
    long n = 0;
    for (int y = 0; y < t.height; ++y)
      for (int x = 0; x < t.width; ++x)
        if (m.at(x, y) > 0.5f) s += t.at(x, y, 1), ++n;
    albedo_error = std::max(albedo_error, std::abs(s / double(n) / 0.99 - 1));
  }
  std::printf("radiometry: white tile non-flatness, worst image: %.2f %% normalised; least of the images without: %.2f %%; "
              "level within %.2f %% of the albedo\n",
              100 * worst_after, 100 * least_before, 100 * albedo_error);
  CHECK(worst_after < 0.01);
  CHECK(least_before > 0.01);
  CHECK(albedo_error < 0.01);

  // A material's reflectance (the truth's ideal over its ideal white diffuser), at the truth's density.
  const rectify::RectifiedSet pebbles = capture_and_rectify(rig("pebbles", 9), dir.path, "pebbles", &model, 2);
  double ratio_sum = 0;
  long ratios = 0;
  const truth::GroundTruth truth = truth::read_ground_truth(dir.path / "pebbles");
  for (const auto& r : pebbles.records) {
    const truth::FrameTruth& ft = truth.frame(r.index);
    const Image ideal = load_image(truth.dir / ft.texture_file), w = load_image(truth.dir / ft.white_file);
    const Image t = load_image(pebbles.dir / r.texture), m = load_image(pebbles.dir / r.mask);
    REQUIRE(t.width == ideal.width);
    double s_est = 0, s_true = 0;
    for (int y = 0; y < t.height; ++y)
      for (int x = 0; x < t.width; ++x)
        if (m.at(x, y) > 0.5f && w.at(x, y, 1) > 0) s_est += t.at(x, y, 1), s_true += ideal.at(x, y, 1) / w.at(x, y, 1);
    ratio_sum += s_est / s_true;
    ++ratios;
  }
  const double ratio = ratio_sum / double(ratios);
  std::printf("radiometry: pebbles' mean reflectance over the truth's: %.4f\n", ratio);
  CHECK(ratio == Approx(1).margin(0.01));

  SECTION("a session the calibration does not cover is refused, naming what is missing") {
    Session s = read_session(dir.path / "pebbles");
    s.header.lights[2].position_mm.x() += 10;
    REQUIRE_THROWS_WITH(calibration::check_radiometry_covers(model, s.header), Contains("LED 2") && Contains("moved LED"));
    s = read_session(dir.path / "pebbles");
    s.header.cameras.push_back({"cam9", CameraModel{}, 16, Transfer::Linear, 3});
    REQUIRE_THROWS_WITH(calibration::check_radiometry_covers(model, s.header), Contains("camera 'cam9'"));
  }
}
