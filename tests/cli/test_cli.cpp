// The btfkit command as a user meets it: help, one-line errors, exit codes, and nothing damaged
// by a command that fails. What build, eval and synth print or write is recomputed here from the
// files they wrote (the model file, the rectified textures and masks, read back), to a tight
// tolerance.
#include <cmath>
#include <cstdio>
#include <fstream>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "core/direction.hpp"
#include "core/image.hpp"
#include "model/model_file.hpp"
#include "model/synthesis.hpp"
#include "model/tensortextures.hpp"
#include "support/run_btfkit.hpp"
#include "support/synthesis_gap.hpp"
#include "support/temp_dir.hpp"
#include "support/zip_writer.hpp"

using Catch::Matchers::Contains;
using Catch::Matchers::StartsWith;
namespace fs = std::filesystem;

namespace {

using Result = btfkit::test::CommandResult;
Result run(const std::string& args, const fs::path& scratch) { return btfkit::test::run_btfkit(args, scratch); }

const char* kSmall = "--views 2 --lights 2 --width 200 --height 150 --supersampling 2 --texels-per-mm 1 -q";

}  // namespace

TEST_CASE("every command has --help", "[cli]") {
  btfkit::test::TempDir dir("cli-help");
  for (const char* cmd : {"", "sim", "capture", "devices", "dome", "dome test", "dome off", "calibrate", "detect",
                          "calibrate camera", "hdr", "rectify", "build", "synth", "eval", "render", "report", "info"}) {
    const Result r = run(std::string(cmd) + " --help", dir.path);
    INFO(cmd);
    CHECK(r.code == 0);
    CHECK_THAT(r.out, Contains("Usage:"));
  }
  const Result none = run("", dir.path);
  CHECK(none.code != 0);
  CHECK_THAT(none.err + none.out, Contains("sim") && Contains("info"));
}

TEST_CASE("btfkit sim then btfkit info", "[cli]") {
  btfkit::test::TempDir dir("cli-sim");
  const Result sim = run("sim --out " + (dir.path / "s").string() + " --material cloth " + kSmall, dir.path);
  REQUIRE(sim.code == 0);
  CHECK_THAT(sim.out, Contains("4 frames") && Contains("cloth"));
  const Result info = run("info " + (dir.path / "s").string() + " --verify", dir.path);
  CHECK(info.code == 0);
  CHECK_THAT(info.out, Contains("4 of 4 planned (complete)") && Contains("checksums verified") &&
                           Contains("material cloth"));
  const Result j = run("info --json " + (dir.path / "s").string(), dir.path);
  REQUIRE(j.code == 0);
  const auto summary = nlohmann::json::parse(j.out);
  CHECK(summary["frames"] == 4);
  CHECK(summary["complete"] == true);
  CHECK(summary["ground_truth"] == true);
}

TEST_CASE("sim takes a config file, and options given on the command line win", "[cli]") {
  btfkit::test::TempDir dir("cli-config");
  std::ofstream(dir.path / "c.json") << R"({"material": "coins", "views": {"count": 3}, "lights": {"count": 1}})";
  const Result r = run("sim --config " + (dir.path / "c.json").string() + " --out " +
                       (dir.path / "s").string() + " --views 1 --width 160 --height 120 --supersampling 1 --texels-per-mm 1 -q",
                       dir.path);
  REQUIRE(r.code == 0);
  CHECK_THAT(r.out, Contains("1 frames") && Contains("coins"));
}

TEST_CASE("errors are one line, exit non-zero, and leave existing data alone", "[cli]") {
  btfkit::test::TempDir dir("cli-errors");
  SECTION("info on a directory that is not a dataset") {
    const Result r = run("info " + dir.path.string(), dir.path);
    CHECK(r.code == 1);
    CHECK_THAT(r.err, StartsWith("btfkit: error: ") && Contains("not a btfkit dataset"));
    CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
  }
  SECTION("sim over an existing session") {
    REQUIRE(run("sim --out " + (dir.path / "s").string() + " " + kSmall, dir.path).code == 0);
    const std::string journal = btfkit::test::slurp(dir.path / "s" / "journal.jsonl");
    const Result r = run("sim --out " + (dir.path / "s").string() + " " + kSmall, dir.path);
    CHECK(r.code == 1);
    CHECK_THAT(r.err, StartsWith("btfkit: error: ") && Contains("already holds a capture session"));
    CHECK(btfkit::test::slurp(dir.path / "s" / "journal.jsonl") == journal);
    CHECK(run("info --verify " + (dir.path / "s").string(), dir.path).code == 0);
  }
  SECTION("a config file with a typo") {
    std::ofstream(dir.path / "c.json") << R"({"camera": {"hieght": 100}})";
    const Result r = run("sim --config " + (dir.path / "c.json").string() + " --out " + (dir.path / "s").string(), dir.path);
    CHECK(r.code == 1);
    CHECK_THAT(r.err, Contains("unknown field 'camera.hieght'"));
    CHECK_FALSE(fs::exists(dir.path / "s"));
  }
  SECTION("an unknown material") {
    const Result r = run("sim --material velvet --out " + (dir.path / "s").string(), dir.path);
    CHECK(r.code == 1);
    CHECK_THAT(r.err, Contains("unknown material 'velvet'") && Contains("pebbles"));
    CHECK_FALSE(fs::exists(dir.path / "s"));
  }
  SECTION("a damaged journal") {
    REQUIRE(run("sim --out " + (dir.path / "s").string() + " " + kSmall, dir.path).code == 0);
    std::ofstream(dir.path / "s" / "journal.jsonl", std::ios::app) << "{\"frame\": 9";
    const Result r = run("info " + (dir.path / "s").string(), dir.path);
    CHECK(r.code == 1);
    CHECK_THAT(r.err, Contains("journal.jsonl:5:") && Contains("truncated"));
  }
}

TEST_CASE("btfkit rectify on a session, again to resume, and info on the result", "[cli][rectify]") {
  btfkit::test::TempDir dir("cli-rectify");
  const std::string s = (dir.path / "s").string(), r = (dir.path / "r").string();
  REQUIRE(run("sim --out " + s + " --views 2 --lights 1 --width 640 --height 480 --supersampling 2 -q", dir.path).code == 0);
  const Result first = run("rectify " + s + " --out " + r + " -q", dir.path);
  REQUIRE(first.code == 0);
  CHECK_THAT(first.out, Contains("2 images") && Contains("2 accepted") && Contains("vs ground truth"));
  const Result again = run("rectify " + s + " --out " + r + " -q --json", dir.path);
  REQUIRE(again.code == 0);
  const auto j = nlohmann::json::parse(again.out);
  CHECK(j["skipped"] == 2);
  CHECK(j["accepted"] == 2);
  CHECK(j["images"][0]["truth"]["homography_error_px"].get<double>() < 0.1);
  const Result info = run("info " + r, dir.path);
  CHECK(info.code == 0);
  CHECK_THAT(info.out, Contains("rectified set") && Contains("2 accepted"));
}

TEST_CASE("btfkit rectify: bad arguments and a bad board file are one-line errors, nothing written", "[cli][rectify]") {
  btfkit::test::TempDir dir("cli-rectify-bad");
  const std::string out = (dir.path / "r").string();
  SECTION("neither a session nor --images") {
    const Result r = run("rectify --out " + out, dir.path);
    CHECK(r.code == 1);
    CHECK_THAT(r.err, StartsWith("btfkit: error: ") && Contains("either a SESSION_DIR or --images"));
  }
  SECTION("--images without --board") {
    fs::create_directories(dir.path / "photos");
    const Result r = run("rectify --images " + (dir.path / "photos").string() + " --out " + out, dir.path);
    CHECK(r.code == 1);
    CHECK_THAT(r.err, Contains("--images needs --board"));
  }
  SECTION("a board file with an error") {
    fs::create_directories(dir.path / "photos");
    std::ofstream(dir.path / "photos" / "a.png") << "x";
    std::ofstream(dir.path / "board.json") << R"({"family": "tag36h11", "sample": {"x0": -20, "y0": -20, "x1": 20, "y1": 20},
      "tags": [{"id": 0, "corners": [[-38, -38], [-28, -38], [-28, -28]]}]})";
    const Result r = run("rectify --images " + (dir.path / "photos").string() + " --board " +
                         (dir.path / "board.json").string() + " --out " + out, dir.path);
    CHECK(r.code == 1);
    CHECK_THAT(r.err, StartsWith("btfkit: error: ") && Contains("board.json") && Contains("tags[0]") && Contains("4 points"));
    CHECK_FALSE(fs::exists(out));
  }
}

namespace {

// A small simulated capture, rectified: made once and shared by the sections below (Catch runs
// the test case again for each section).
std::string rectified_capture() {
  static btfkit::test::TempDir data("cli-model-data");
  static const bool made =
      run("sim --out " + (data.path / "s").string() + " --views 5 --lights 8 --width 640 --height 480 --supersampling 2 --texels-per-mm 1 -q",
          data.path).code == 0 &&
      run("rectify " + (data.path / "s").string() + " --out " + (data.path / "r").string() + " --texels-per-mm 1 -q", data.path).code == 0;
  REQUIRE(made);
  return (data.path / "r").string();
}

// A rectified set's accepted textures and masks, read here with the image reader only (not the
// model's data assembly), on the (light, view) grid of its records: the independent truth the
// CLI's figures are recomputed against.
struct MeasuredSet {
  int lights = 0, views = 0;
  size_t values = 0;                         // per texture: height x width x channels, image order
  std::vector<std::vector<float>> texture;   // per cell light + lights * view; empty: no image
  std::vector<std::vector<char>> valid;      // per cell and value: the mask said valid
  size_t cell(long light, long view) const { return size_t(light + long(lights) * view); }
};

MeasuredSet read_measured(const fs::path& set, int lights, int views) {
  MeasuredSet m;
  m.lights = lights;
  m.views = views;
  m.texture.resize(size_t(lights * views));
  m.valid.resize(size_t(lights * views));
  std::ifstream records(set / "records.jsonl");
  for (std::string line; std::getline(records, line);) {
    const auto r = nlohmann::json::parse(line);
    if (r["verdict"] != "accepted") continue;
    const btfkit::Image tex = btfkit::load_image(set / r["texture"].get<std::string>());
    const btfkit::Image mask = btfkit::load_image(set / r["mask"].get<std::string>());
    REQUIRE(mask.width == tex.width);
    REQUIRE(mask.height == tex.height);
    const size_t c = m.cell(r["light"].get<long>(), r["view"].get<long>());
    REQUIRE(m.texture.at(c).empty());
    m.values = tex.pixels.size();
    m.texture[c] = tex.pixels;
    m.valid[c].resize(tex.pixels.size());
    for (size_t k = 0; k < tex.pixels.size(); ++k)
      m.valid[c][k] = mask.pixels[(k / size_t(tex.channels)) * size_t(mask.channels)] > 0.5f;
  }
  return m;
}

struct Figures {
  double relative_error = 0;  // ||D - R|| / ||D||, D with its holes filled (docs: each value's mean)
  double rmse = 0;            // over the measured values
  long measured = 0, filled = 0;
};

// The model's reconstruction against the measured set, computed here. D's holes (masked values,
// cells without an image) are filled as docs/formats.md and model/btf_data.hpp say: with that
// value's mean over the images where it is valid, 0 where it never is.
Figures figures(const btfkit::model::Tensor& R, const MeasuredSet& m) {
  REQUIRE(R.dim(0) == btfkit::model::Index(m.values));
  REQUIRE(R.dim(1) == m.lights);
  REQUIRE(R.dim(2) == m.views);
  Figures f;
  double residual = 0, total = 0, measured_squares = 0;
  for (size_t t = 0; t < m.values; ++t) {
    double sum = 0;
    long n = 0;
    for (size_t c = 0; c < m.texture.size(); ++c)
      if (!m.texture[c].empty() && m.valid[c][t]) sum += m.texture[c][t], ++n;
    const double mean = n > 0 ? sum / double(n) : 0.0;
    for (size_t c = 0; c < m.texture.size(); ++c) {
      const bool measured = !m.texture[c].empty() && m.valid[c][t];
      const double d = measured ? double(m.texture[c][t]) : mean;
      const double r = R.data()[t + m.values * c];
      residual += (r - d) * (r - d);
      total += d * d;
      if (measured) measured_squares += (r - d) * (r - d), ++f.measured;
      else ++f.filled;
    }
  }
  f.relative_error = std::sqrt(residual / total);
  f.rmse = std::sqrt(measured_squares / double(f.measured));
  return f;
}

// Bounds on the error of predicting the images of one light (or one view) left out of the model,
// from outside the model: the full model's fit of those images (it saw them: a model without them
// does not predict them better), and the values' own RMS (the error of predicting zero).
struct HeldOutBounds {
  double fit_rmse = 0, rms = 0;
  long measured = 0;
};

HeldOutBounds held_out_bounds(const btfkit::model::Tensor& R, const MeasuredSet& m, bool light, long index) {
  HeldOutBounds b;
  double fit = 0, squares = 0;
  for (long a = 0; a < (light ? m.views : m.lights); ++a) {
    const size_t c = light ? m.cell(index, a) : m.cell(a, index);
    if (m.texture[c].empty()) continue;
    for (size_t t = 0; t < m.values; ++t) {
      if (!m.valid[c][t]) continue;
      const double d = m.texture[c][t];
      fit += std::pow(R.data()[t + m.values * c] - d, 2);
      squares += d * d;
      ++b.measured;
    }
  }
  b.fit_rmse = std::sqrt(fit / double(b.measured));
  b.rms = std::sqrt(squares / double(b.measured));
  return b;
}

// Largest absolute difference between an image and values in the same order, and the peak.
std::pair<double, double> max_difference(const btfkit::Image& image, const std::vector<float>& values) {
  REQUIRE(image.pixels.size() == values.size());
  double worst = 0, peak = 0;
  for (size_t k = 0; k < values.size(); ++k) {
    worst = std::max(worst, double(std::abs(image.pixels[k] - values[k])));
    peak = std::max(peak, double(std::abs(values[k])));
  }
  return {worst, peak};
}

// "theta,phi" in degrees, precise enough to name a sampled direction again.
std::string angles(const Eigen::Vector3d& d) {
  const btfkit::Spherical s = btfkit::spherical_from_direction(d);
  char text[80];
  std::snprintf(text, sizeof text, "%.10f,%.10f", s.theta * 180 / M_PI, s.phi * 180 / M_PI);
  return text;
}

}  // namespace

TEST_CASE("btfkit build, synth and eval on a rectified simulated capture", "[cli][model]") {
  btfkit::test::TempDir dir("cli-model");
  const std::string r = rectified_capture(), m = (dir.path / "m.btfm").string();
  const Result b = run("build " + r + " --out " + m + " --ranks 0,5,4 --json", dir.path);
  REQUIRE(b.code == 0);
  const auto j = nlohmann::json::parse(b.out);
  CHECK(j["ranks"]["illum"] == 5);
  CHECK(j["ranks"]["view"] == 4);
  CHECK(j["singular_values"]["illum"].size() == 8);  // all of them, not only the kept ones
  CHECK(j["singular_values"]["view"].size() == 5);
  CHECK(j["storage_bytes"].get<double>() < j["data_bytes"].get<double>());
  // The model file and the textures read back here, the reconstruction's error computed here.
  const btfkit::model::Model model = btfkit::model::load_model(m);
  REQUIRE(model.light_dirs.size() == 8);
  REQUIRE(model.view_dirs.size() == 5);
  const MeasuredSet measured = read_measured(r, 8, 5);
  const btfkit::model::Tensor R = btfkit::model::reconstruct(model.tt);
  const Figures truth = figures(R, measured);
  INFO("relative error " << truth.relative_error << ", RMSE " << truth.rmse << " over " << truth.measured << " values");
  CHECK(j["filled_values"].get<long>() == truth.filled);
  CHECK(j["relative_error"].get<double>() == Approx(truth.relative_error).epsilon(1e-4));
  CHECK(truth.relative_error > 1e-3);  // ranks 5 of 8 and 4 of 5 do drop something
  const Result e = run("eval " + m + " " + r + " --json --holdout 2", dir.path);
  REQUIRE(e.code == 0);
  const auto ev = nlohmann::json::parse(e.out);
  CHECK(ev["images"] == 40);
  CHECK(ev["tensortextures"]["measured_values"].get<long>() == truth.measured);
  CHECK(ev["tensortextures"]["rmse"].get<double>() == Approx(truth.rmse).epsilon(1e-4));
  // Each left-out light (view) is predicted by a model that never saw it: its figure is above the
  // full model's fit of the same images and, where it was interpolated, below their RMS (the
  // error of predicting zero), counted over its measured values; the summary pools the rows. A
  // direction outside the others' hull is clamped to its edge, with no such bound: here a low LED,
  // predicted as its brighter neighbours, is further off than zero (0.124 against an RMS of 0.079).
  int interpolated = 0;
  for (const bool light : {true, false}) {
    const std::string mode = light ? "lights" : "views";
    const auto& held = ev["held_out_" + mode];
    REQUIRE(held[mode].size() == 2);
    double squares = 0;
    long n = 0;
    for (const auto& row : held[mode]) {
      const long index = row[light ? "light" : "view"];
      const HeldOutBounds bounds = held_out_bounds(R, measured, light, index);
      const double rmse = row["rmse"];
      INFO(mode << " " << index << ": held out " << rmse << ", full fit " << bounds.fit_rmse << ", RMS " << bounds.rms);
      CHECK(row["measured_values"] == bounds.measured);
      CHECK(rmse > bounds.fit_rmse);
      if (!row["clamped"].get<bool>()) {
        CHECK(rmse < bounds.rms);
        ++interpolated;
      }
      squares += rmse * rmse * double(bounds.measured);
      n += bounds.measured;
    }
    CHECK(held["measured_values"] == n);
    CHECK(held["rmse"].get<double>() == Approx(std::sqrt(squares / double(n))).epsilon(1e-6));
  }
  CHECK(interpolated >= 1);
  const Result y = run("synth " + m + " --view 30,45 --light 20,100 --out " + (dir.path / "t.exr").string(), dir.path);
  REQUIRE(y.code == 0);
  {
    // Between sampled directions: the library's synthesis at the same directions.
    const btfkit::model::Synthesizer synth(model);
    const btfkit::Image expected = synth.render(btfkit::direction_from_spherical({30 * M_PI / 180, 45 * M_PI / 180}),
                                                btfkit::direction_from_spherical({20 * M_PI / 180, 100 * M_PI / 180}));
    const btfkit::Image written = btfkit::load_image(dir.path / "t.exr");
    CHECK(written.width == model.width);
    CHECK(written.height == model.height);
    CHECK(written.channels == model.channels);
    const auto [worst, peak] = max_difference(written, expected.pixels);
    CHECK(worst <= 1e-6 * peak);
    // At a sampled pair (light 3, view 2): weight 1 on itself, so the model's reconstruction of
    // that image, and as far from the measured texture as eval says that image is.
    const long l = 3, v = 2;
    const fs::path sampled = dir.path / "sampled.exr";
    REQUIRE(run("synth " + m + " --view " + angles(model.view_dirs[v]) + " --light " + angles(model.light_dirs[l]) +
                " --out " + sampled.string(), dir.path).code == 0);
    const btfkit::Image at_sample = btfkit::load_image(sampled);
    const size_t c = measured.cell(l, v);
    const std::vector<float> slice(R.data() + measured.values * c, R.data() + measured.values * (c + 1));
    const auto [gap, top] = max_difference(at_sample, slice);
    CHECK(gap <= 1e-5 * top);
    double squares = 0;
    long n = 0;
    for (size_t k = 0; k < measured.values; ++k)
      if (measured.valid[c][k]) squares += std::pow(double(at_sample.pixels[k]) - measured.texture[c][k], 2), ++n;
    REQUIRE(n > 0);
    bool found = false;
    for (const auto& row : ev["per_image"])
      if (row["light"] == l && row["view"] == v) {
        found = true;
        CHECK(row["tensortextures_rmse"].get<double>() == Approx(std::sqrt(squares / double(n))).epsilon(1e-4));
      }
    CHECK(found);
  }
  SECTION("out of core: the scratch file's blocks build the in-memory model") {
    const Result o = run("build " + r + " --out " + (dir.path / "o.btfm").string() + " --ranks 0,5,4 --out-of-core --json", dir.path);
    REQUIRE(o.code == 0);
    const auto jo = nlohmann::json::parse(o.out);
    CHECK(jo["memory"]["out_of_core"] == true);
    CHECK(j["memory"]["out_of_core"] == false);
    CHECK(jo["memory"]["block_rows"].get<long>() > 0);
    for (const char* mode : {"illum", "view"})
      for (size_t k = 0; k < j["singular_values"][mode].size(); ++k)
        CHECK(jo["singular_values"][mode][k].get<double>() == Approx(j["singular_values"][mode][k].get<double>()).epsilon(1e-9));
    // Both residuals are computed directly, block by block out of core (summed in another order).
    CHECK(jo["relative_error"].get<double>() == Approx(j["relative_error"].get<double>()).epsilon(1e-7));
    CHECK(jo["filled_values"] == j["filled_values"]);
    CHECK(jo["missing_images"] == j["missing_images"]);
    // The same textures synthesised from both models.
    CHECK(btfkit::test::synthesis_gap(m, dir.path / "o.btfm", dir.path) <= 1e-5);
    // What an out-of-core build cannot do is refused before anything is written.
    const Result small = run("build " + r + " --out " + (dir.path / "x.btfm").string() + " --memory-limit 20M", dir.path);
    CHECK(small.code == 1);
    CHECK_THAT(small.err, Contains("the memory limit of 20 MiB is too small for this build even out of core: it needs at least"));
    const Result fill = run("build " + r + " --out " + (dir.path / "x.btfm").string() + " --out-of-core --fill complete", dir.path);
    CHECK_THAT(fill.err, Contains("--fill complete needs the data tensor in memory"));
    const Result inside = run("build " + r + " --out " + (dir.path / "x.btfm").string() + " --out-of-core --scratch " + r + "/textures", dir.path);
    CHECK(inside.code == 1);
    const Result size = run("build " + r + " --out " + (dir.path / "x.btfm").string() + " --memory-limit 8Q", dir.path);
    CHECK_THAT(size.err, Contains("--memory-limit: '8Q' is not a size (such as 8G, 512M, 1.5T or a number of bytes)"));
    CHECK_FALSE(fs::exists(dir.path / "x.btfm"));
  }
  SECTION("new directions: the training set itself is predicted exactly as reconstructed, a second capture by interpolation") {
    const Result same = run("eval " + m + " " + r + " --json --holdout 0 --novel " + r, dir.path);
    REQUIRE(same.code == 0);
    const auto js = nlohmann::json::parse(same.out);
    CHECK(js["novel_directions"]["images"] == 40);
    CHECK(js["novel_directions"]["clamped"] == 0);
    CHECK(js["novel_directions"]["rmse"].get<double>() == Approx(js["tensortextures"]["rmse"].get<double>()).epsilon(1e-4));
    CHECK(js["novel_directions"]["nearest_rmse"].get<double>() == Approx(js["novel_directions"]["rmse"].get<double>()).epsilon(1e-4));
    std::ofstream(dir.path / "novel.json") << R"({"views": {"rings": [{"theta_deg": 20, "count": 1, "phi_offset_deg": 70}]},
      "lights": {"rings": [{"theta_deg": 30, "count": 2, "phi_offset_deg": 20}]}})";
    const std::string ns = (dir.path / "ns").string(), nr = (dir.path / "nr").string();
    REQUIRE(run("sim --config " + (dir.path / "novel.json").string() + " --out " + ns +
                " --width 640 --height 480 --supersampling 2 --texels-per-mm 1 -q", dir.path).code == 0);
    REQUIRE(run("rectify " + ns + " --out " + nr + " --texels-per-mm 1 -q", dir.path).code == 0);
    const Result novel = run("eval " + m + " " + r + " --json --holdout 0 --novel " + nr, dir.path);
    REQUIRE(novel.code == 0);
    const auto jn = nlohmann::json::parse(novel.out)["novel_directions"];
    CHECK(jn["images"] == 2);
    CHECK(jn["clamped"] == 0);
    // Its one view: measured (the default) within 0.05 degrees of the simulator's true direction,
    // which the rig's jitter moved off the nominal 20 degrees; --directions nominal gives those.
    std::ifstream truth_frames(fs::path(ns) / "truth" / "frames.jsonl");
    std::string first_truth;
    std::getline(truth_frames, first_truth);
    const auto true_dir = nlohmann::json::parse(first_truth)["view_dir"];
    double dot = 0;
    for (int k = 0; k < 3; ++k) dot += jn["per_image"][0]["view_dir"][k].get<double>() * true_dir[k].get<double>();
    CHECK(std::acos(std::min(1.0, dot)) * 180 / M_PI < 0.05);
    const Result nominal = run("eval " + m + " " + r + " --json --holdout 0 --directions nominal --novel " + nr, dir.path);
    REQUIRE(nominal.code == 0);
    CHECK(nlohmann::json::parse(nominal.out)["novel_directions"]["per_image"][0]["view_dir"][2].get<double>() ==
          Approx(std::cos(20 * M_PI / 180)).margin(1e-6));
    // Each new image predicted by the library's synthesis at the directions eval reports using,
    // scored here against the second capture's textures.
    const MeasuredSet second = read_measured(nr, 2, 1);
    const btfkit::model::Synthesizer synth(model);
    double squares = 0;
    long n = 0;
    for (const auto& row : jn["per_image"]) {
      Eigen::Vector3d vd, ld;
      for (int k = 0; k < 3; ++k) vd[k] = row["view_dir"][k].get<double>(), ld[k] = row["light_dir"][k].get<double>();
      const size_t c = second.cell(row["light"].get<long>(), row["view"].get<long>());
      REQUIRE_FALSE(second.texture.at(c).empty());
      const btfkit::Image predicted = synth.render(vd, ld);
      REQUIRE(predicted.pixels.size() == second.values);
      double image_squares = 0;
      long image_n = 0;
      for (size_t k = 0; k < second.values; ++k)
        if (second.valid[c][k]) image_squares += std::pow(double(predicted.pixels[k]) - second.texture[c][k], 2), ++image_n;
      CHECK(row["measured_values"].get<long>() == image_n);
      CHECK(row["rmse"].get<double>() == Approx(std::sqrt(image_squares / double(image_n))).epsilon(1e-4));
      squares += image_squares;
      n += image_n;
    }
    REQUIRE(n > 0);
    CHECK(jn["measured_values"].get<long>() == n);
    CHECK(jn["rmse"].get<double>() == Approx(std::sqrt(squares / double(n))).epsilon(1e-4));
    const Result text = run("eval " + m + " " + r + " --holdout 0 --novel " + nr, dir.path);
    CHECK_THAT(text.out, Contains("TensorTextures, new directions") && Contains("nearest sampled pair instead"));
  }
  CHECK(fs::exists(dir.path / "t.exr"));
  SECTION("the texel mode truncated as well: smaller, builds, evaluates and synthesises") {
    const std::string m2 = (dir.path / "m2.btfm").string();
    const Result b2 = run("build " + r + " --out " + m2 + " --ranks 12,5,4 --json", dir.path);
    REQUIRE(b2.code == 0);
    const auto j2 = nlohmann::json::parse(b2.out);
    CHECK(j2["ranks"]["texel"] == 12);
    CHECK(j2["singular_values"]["texel"].size() == 20);  // all R_illum R_view of them
    CHECK(j2["storage_bytes"].get<double>() < j["storage_bytes"].get<double>());
    CHECK(j2["relative_error"].get<double>() >= j["relative_error"].get<double>());
    const Result e2 = run("eval " + m2 + " " + r + " --json --holdout 1", dir.path);
    REQUIRE(e2.code == 0);
    CHECK(nlohmann::json::parse(e2.out)["tensortextures"]["rmse"].get<double>() >= ev["tensortextures"]["rmse"].get<double>());
    CHECK(run("synth " + m2 + " --view 30,45 --light 20,100 --out " + (dir.path / "t2.exr").string(), dir.path).code == 0);
    const Result alone = run("build " + r + " --out " + m2 + " --truncate-texels", dir.path);
    CHECK(alone.code == 1);
    CHECK_THAT(alone.err, Contains("--truncate-texels goes with --target-error"));
  }
  SECTION("bad ranks and directions are one-line errors") {
    const Result bad = run("build " + r + " --out " + m + " --ranks 5,3", dir.path);
    CHECK(bad.code == 1);
    CHECK_THAT(bad.err, StartsWith("btfkit: error: ") && Contains("texel,illum,view"));
    const Result dir_bad = run("synth " + m + " --view 95,0 --light 0,0 --out " + (dir.path / "u.exr").string(), dir.path);
    CHECK(dir_bad.code == 1);
    CHECK_THAT(dir_bad.err, Contains("theta,phi"));
    CHECK_FALSE(fs::exists(dir.path / "u.exr"));
  }
}

TEST_CASE("btfkit build reads a Bonn folder and the same images zipped, to the same model", "[cli][model][bonn]") {
  btfkit::test::TempDir dir("cli-bonn");
  fs::create_directories(dir.path / "folder");
  std::vector<std::pair<std::string, std::string>> entries = {{"__MACOSX/mat/._tl000 pl000 tv000 pv000.png", "fork"}};
  const int thetas[3] = {0, 30, 60}, views[2] = {0, 45};
  for (int l = 0; l < 3; ++l)
    for (int v = 0; v < 2; ++v) {
      btfkit::Image img(16, 8, 3);
      for (size_t i = 0; i < img.pixels.size(); ++i) img.pixels[i] = float((i * (l + 1) + 5 * v) % 200) / 255.0f;
      char name[64];
      std::snprintf(name, sizeof name, "tl%03d pl%03d tv%03d pv000.png", thetas[l], 90 * l, views[v]);
      btfkit::save_image(img, dir.path / "folder" / name, {btfkit::PixelDepth::U8});
      entries.push_back({std::string("mat/") + name, btfkit::test::slurp(dir.path / "folder" / name)});
    }
  btfkit::test::write_zip(dir.path / "mat.zip", entries);
  const Result a = run("build '" + (dir.path / "folder").string() + "' --out " + (dir.path / "a.btfm").string() + " --json", dir.path);
  const Result b = run("build " + (dir.path / "mat.zip").string() + " --out " + (dir.path / "b.btfm").string() + " --json", dir.path);
  REQUIRE(a.code == 0);
  REQUIRE(b.code == 0);
  const auto ja = nlohmann::json::parse(a.out), jb = nlohmann::json::parse(b.out);
  CHECK(jb["input_kind"] == "Bonn zip");
  CHECK(jb["lights"] == 3);
  CHECK(jb["views"] == 2);
  CHECK(jb["singular_values"] == ja["singular_values"]);
  CHECK(jb["singular_values"]["illum"][0].get<double>() > 0);
  CHECK(run("eval " + (dir.path / "b.btfm").string() + " " + (dir.path / "mat.zip").string() + " --holdout 0", dir.path).code == 0);
  SECTION("a damaged zip is a one-line error and writes no model") {
    std::ofstream(dir.path / "bad.zip") << "PK this is not really a zip archive";
    const Result r = run("build " + (dir.path / "bad.zip").string() + " --out " + (dir.path / "c.btfm").string(), dir.path);
    CHECK(r.code == 1);
    CHECK_THAT(r.err, StartsWith("btfkit: error: ") && Contains("bad.zip: cannot open as a zip archive"));
    CHECK_FALSE(fs::exists(dir.path / "c.btfm"));
  }
}
