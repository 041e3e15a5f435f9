// A simulated session with a 3-exposure bracket and dark frames, rectified: one texture per (view,
// LED), in radiance per microsecond, closer to the simulator's ideal textures than any single
// exposure's (dark-subtracted) textures, in the dark regions (where short exposures are noisy) and
// in the bright ones (where long exposures clip).
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "calibration/session_brackets.hpp"
#include "rectify/batch.hpp"
#include "sim/sim_capture.hpp"
#include "support/sim_fixture.hpp"
#include "truth/ground_truth.hpp"

using namespace btfkit;
namespace fs = std::filesystem;

namespace {

const std::vector<double> kBracket{2000, 16000, 128000};

sim::SimConfig bracket_config() {
  sim::SimConfig c = test::small_sim_config();
  c.material.name = "pebbles";
  c.camera.width = 480;
  c.camera.height = 360;
  c.views.rings = {{0, 1, 0}, {40, 1, 30}};
  c.dome.layout = {3, 50, {}};
  // A real sensor's dark: a black level (noise below it kept) and dark current with a fixed
  // pattern, which grows with the exposure: each exposure needs its own dark frames.
  c.sensor.black_level = 0.01;
  c.sensor.dark_current_e_per_s = 200;
  c.sensor.dark_current_spread = 0.5;
  c.sensor.read_noise_e = 10;
  return c;
}

struct Textures {
  std::map<long, rectify::RectifiedRecord> by_index;  // accepted records
  fs::path dir;
};

Textures rectify_inputs(const Session& s, const truth::GroundTruth& truth, const calibration::SessionInputs& in,
                        const fs::path& out, const rectify::RectifyOptions& options = {}) {
  rectify::RectifiedSetHeader h;
  h.source_kind = "session";
  h.source = s.dir.string();
  h.board = s.board;
  h.texture = truth.header.texture;
  h.cameras = rectify::session_camera_models(s.header);
  h.units = in.units;
  h.radiometry = in.radiometry;
  rectify::BatchOptions b;
  b.progress.enabled = false;
  const rectify::BatchSummary summary = rectify::rectify_batch(in.inputs, h, out, options, b, &truth);
  Textures t;
  t.dir = out;
  for (const auto& r : summary.records) {
    INFO(r.source << ": " << r.reason);
    REQUIRE(r.accepted);
    t.by_index[r.index] = r;
  }
  return t;
}

// The frames of one exposure and their dark frames: a session of single exposures.
Session one_exposure(const Session& s, double t_us) {
  Session out = s;
  out.frames.clear();
  for (const auto& f : s.frames)
    if (f.exposure_us == t_us) out.frames.push_back(f);
  return out;
}

struct RegionErrors {
  double dark = 0, bright = 0;  // RMS error over the region / mean ideal radiance of the region
};

}  // namespace

TEST_CASE("a bracketed session with dark frames rectifies to one radiance texture per view and LED, "
          "better than any single exposure", "[brackets][sim]") {
  test::TempDir dir("brackets-sim");
  const sim::SimConfig config = bracket_config();
  sim::SimRunOptions run;
  run.exposures_us = kBracket;
  run.dark_frames = 2;
  sim::run_sim_capture(config, dir.path / "s", {.enabled = false}, run);
  const Session s = read_session(dir.path / "s");
  const truth::GroundTruth truth = truth::read_ground_truth(dir.path / "s");
  REQUIRE(s.frames.size() == 2 * (2 * 3 + 3 * 3));

  const calibration::SessionInputs merged_in = calibration::session_inputs(s, {});
  REQUIRE(merged_in.inputs.size() == 6);
  REQUIRE(merged_in.units == "value_per_us");
  // The gain is the variance per value: 1 / full well (20000 electrons at gain 1). The read noise
  // of a dark-subtracted sample includes the noise of the mean of N dark frames: sigma sqrt(1 + 1/N).
  for (const auto& [cam, n] : merged_in.noise) {
    CHECK(n.gain == Approx(1.0 / config.sensor.full_well_e).epsilon(0.03));
    CHECK(n.read_noise == Approx(config.sensor.read_noise_e / config.sensor.full_well_e * std::sqrt(1.5)).epsilon(0.08));
  }
  const Textures merged = rectify_inputs(s, truth, merged_in, dir.path / "merged");
  // For comparison, the same merge with equal weights (a mean of the unclipped rates): noisier in
  // the dark, where it gives the shortest exposure as much say as the longest.
  calibration::SessionMergeOptions equal_weights;
  equal_weights.hdr.weighting = calibration::HdrWeighting::Equal;
  const Textures equal = rectify_inputs(s, truth, calibration::session_inputs(s, equal_weights), dir.path / "equal");
  std::vector<Textures> single;
  for (double t : kBracket) {
    const Session one = one_exposure(s, t);
    const calibration::SessionInputs in = calibration::session_inputs(one, {});
    REQUIRE(in.units == "value");
    REQUIRE(in.inputs.size() == 6);
    // The longest exposure clips the board's white: its corners fit worse than the default limit.
    rectify::RectifyOptions lenient;
    lenient.max_rms_px = 3;
    single.push_back(rectify_inputs(one, truth, in, dir.path / ("single-" + std::to_string(int(t))), lenient));
  }

  // Per (view, LED): the ideal radiance per microsecond, the merge's, and each exposure's.
  std::vector<double> ideal, estimate_merged, estimate_equal;
  std::vector<std::vector<double>> estimate_single(kBracket.size());
  for (const auto& [index, rec] : merged.by_index) {
    const truth::FrameTruth& ft = truth.frame(index);
    double t0 = 0;  // the ideal texture is the record's frame's, at its exposure
    for (const auto& src : rec.sources)
      if (src["frame"] == index) t0 = src["exposure_us"];
    REQUIRE(t0 > 0);
    const Image ideal_tex = load_image(truth.dir / ft.texture_file);
    const Image m = load_image(merged.dir / rec.texture);
    const Image mask = load_image(merged.dir / rec.mask);
    const Image eq = load_image(equal.dir / equal.by_index.at(index).texture);
    std::vector<Image> singles;
    for (size_t e = 0; e < kBracket.size(); ++e) {
      const long frame = rec.sources[e]["frame"];
      const auto& r = single[e].by_index.at(frame);
      singles.push_back(load_image(single[e].dir / r.texture));
      for (float& v : singles.back().pixels) v = float(v / kBracket[e]);  // per microsecond
    }
    for (int y = 1; y + 1 < m.height; ++y)
      for (int x = 1; x + 1 < m.width; ++x) {
        if (mask.at(x, y) < 0.5f) continue;  // masked in the merge (clipped in every exposure)
        for (int c = 0; c < 3; ++c) {
          // Only where the ideal texture is smooth (its 3 x 3 neighbourhood within 20 %): at edges,
          // shadow borders and highlights' rims the error is the photo's blur and resampling,
          // the same in every exposure, not what the merge is for.
          float lo = INFINITY, hi = 0;
          for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) {
              lo = std::min(lo, ideal_tex.at(x + dx, y + dy, c));
              hi = std::max(hi, ideal_tex.at(x + dx, y + dy, c));
            }
          if (!(lo > 0 && hi <= 1.2f * lo)) continue;
          ideal.push_back(ideal_tex.at(x, y, c) / t0);
          estimate_merged.push_back(m.at(x, y, c));
          estimate_equal.push_back(eq.at(x, y, c));
          // A single exposure's texel as it is, clipped or not: what that exposure alone measures.
          for (size_t e = 0; e < kBracket.size(); ++e) estimate_single[e].push_back(singles[e].at(x, y, c));
        }
      }
  }
  REQUIRE(ideal.size() > 5000);
  std::vector<double> sorted = ideal;
  std::sort(sorted.begin(), sorted.end());
  // Dark: the darkest 20 % of values. Bright: values the longest exposure clips (0.98 of full
  // scale, less the black level).
  const double dark_below = sorted[sorted.size() / 5];
  const double bright_above = (0.98 - config.sensor.black_level) / kBracket.back();
  const long n_bright = long(sorted.end() - std::upper_bound(sorted.begin(), sorted.end(), bright_above));
  REQUIRE(n_bright > 1000);
  auto errors = [&](const std::vector<double>& est) {
    double sq_d = 0, sum_d = 0, sq_b = 0, sum_b = 0;
    long n_d = 0, n_b = 0;
    for (size_t k = 0; k < ideal.size(); ++k) {
      const double e = est[k] - ideal[k];
      if (ideal[k] < dark_below) sq_d += e * e, sum_d += ideal[k], ++n_d;
      if (ideal[k] > bright_above) sq_b += e * e, sum_b += ideal[k], ++n_b;
    }
    return RegionErrors{std::sqrt(sq_d / double(n_d)) / (sum_d / double(n_d)),
                        std::sqrt(sq_b / double(n_b)) / (sum_b / double(n_b))};
  };
  const RegionErrors em = errors(estimate_merged);
  std::printf("bracketed session, relative RMS error against the ideal textures (darkest 20%% / clipped at the longest exposure):\n");
  const RegionErrors ee = errors(estimate_equal);
  std::printf("  merged %.0f-%.0f us       dark %.4f  bright %.4f\n", kBracket.front(), kBracket.back(), em.dark, em.bright);
  std::printf("  merged, equal weights    dark %.4f  bright %.4f\n", ee.dark, ee.bright);
  CHECK(em.dark < ee.dark);
  for (size_t e = 0; e < kBracket.size(); ++e) {
    const RegionErrors es = errors(estimate_single[e]);
    std::printf("  single %6.0f us           dark %.4f  bright %.4f\n", kBracket[e], es.dark, es.bright);
    CHECK(em.dark < es.dark);
    CHECK(em.bright < es.bright);
  }
}
