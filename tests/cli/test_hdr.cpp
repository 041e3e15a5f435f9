// btfkit hdr as a user meets it: a simulated bracket as 16-bit TIFFs in, a float EXR and its count
// image out, the summary and its JSON; bad brackets as one-line errors that write nothing.
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <random>

#include "core/image.hpp"
#include "support/run_btfkit.hpp"
#include "support/temp_dir.hpp"

using Catch::Matchers::Contains;
using Catch::Matchers::StartsWith;
namespace fs = std::filesystem;
using btfkit::Image;
using btfkit::test::run_btfkit;

namespace {

constexpr int kWidth = 160, kHeight = 80;
constexpr double kElectronsPerValue = 21000, kBlack = 0.03, kFullWell = 20000;

// Radiance (value per us) rising over 4 decades from left to right; a 4x4 light source at top left.
double truth(int x, int y) {
  if (x < 4 && y < 4) return 1.0;
  return 3.6e-7 * std::pow(10.0, 4.0 * x / (kWidth - 1));
}

// Writes a.tif, b.tif, c.tif at 250, 1000, 4000 us (Poisson shot noise, 3 e- read noise, black 0.03);
// with `srgb_png`, a.png, b.png, c.png, 8-bit sRGB-encoded.
void write_bracket(const btfkit::test::TempDir& dir, bool srgb_png = false) {
  std::mt19937 rng(1);
  std::normal_distribution<double> read(0, 3);
  const char* names[] = {"a.tif", "b.tif", "c.tif"};
  const char* png_names[] = {"a.png", "b.png", "c.png"};
  const double t_us[] = {250, 1000, 4000};
  for (int i = 0; i < 3; ++i) {
    Image im(kWidth, kHeight, 1);
    for (int y = 0; y < kHeight; ++y)
      for (int x = 0; x < kWidth; ++x) {
        double e = std::min(kFullWell, double(std::poisson_distribution<long>(truth(x, y) * t_us[i] * kElectronsPerValue)(rng)));
        im.at(x, y) = float(std::clamp(kBlack + (e + read(rng)) / kElectronsPerValue, 0.0, 1.0));
      }
    if (srgb_png) {
      btfkit::ImageWriteOptions w;
      w.depth = btfkit::PixelDepth::U8;
      w.transfer = btfkit::Transfer::SRGB;
      btfkit::save_image(im, dir / png_names[i], w);
    } else {
      btfkit::save_image(im, dir / names[i]);
    }
  }
}

std::string bracket_args(const btfkit::test::TempDir& dir) {
  return "hdr --images " + (dir / "a.tif").string() + " " + (dir / "b.tif").string() + " " + (dir / "c.tif").string();
}

}  // namespace

TEST_CASE("btfkit hdr merges a bracket into a float EXR with its sample count", "[cli][hdr]") {
  btfkit::test::TempDir dir("cli-hdr");
  write_bracket(dir);
  const fs::path out = dir / "merged.exr";
  // 0.03 of 16-bit full scale is 1966 DN.
  const auto r = run_btfkit(bracket_args(dir) + " --exposures-us 250,1000,4000 --black-level 1966.05 --out " +
                                out.string() + " --json",
                            dir.path);
  INFO(r.err);
  REQUIRE(r.code == 0);
  const auto j = nlohmann::json::parse(r.out);
  CHECK(j["width"] == kWidth);
  CHECK(j["all_saturated"] == 16);  // the light source
  CHECK(j["no_valid_sample"] == 0);
  CHECK(j["exposures"].size() == 3);
  CHECK(j["exposures"][0]["saturated_pixels"].get<long>() == 16);
  CHECK(j["exposures"][2]["saturated_pixels"].get<long>() > j["exposures"][1]["saturated_pixels"].get<long>());
  CHECK(j["noise"]["estimated"] == true);
  CHECK(j["noise"]["gain"].get<double>() == Approx(1 / kElectronsPerValue).epsilon(0.15));

  const Image merged = btfkit::load_image(out);
  REQUIRE(merged.width == kWidth);
  REQUIRE(merged.channels == 1);
  // Mean over each column against the truth: linear over the 4 decades, to the noise of 80 pixels.
  for (int x = 8; x < kWidth; x += 16) {
    double sum = 0;
    for (int y = 8; y < kHeight; ++y) sum += merged.at(x, y);
    INFO("column " << x);
    CHECK(sum / (kHeight - 8) / truth(x, 8) == Approx(1).epsilon(0.05));
  }
  for (float v : merged.pixels) REQUIRE(std::isfinite(v));
  const Image counts = btfkit::load_image(dir / "merged.samples.png", {btfkit::Transfer::Linear});
  CHECK(std::lround(counts.at(0, 0) * 255) == 0);            // saturated in every exposure
  CHECK(std::lround(counts.at(kWidth / 2, 40) * 255) == 3);  // mid-range: every exposure used

  // The plain summary names the saturated pixels per exposure and the noise parameters.
  const auto s = run_btfkit(bracket_args(dir) + " --exposures-us 250,1000,4000 --black-level 1966 --gain 3.12 "
                                                "--read-noise 9.4 --out " + out.string(),
                            dir.path);
  INFO(s.err);
  REQUIRE(s.code == 0);
  CHECK_THAT(s.out, Contains("a.tif") && Contains("16 pixels saturated") && Contains("sensor noise given") &&
                        Contains("masked 16 pixels"));
}

TEST_CASE("btfkit hdr refuses bad brackets and writes nothing", "[cli][hdr]") {
  btfkit::test::TempDir dir("cli-hdr-bad");
  write_bracket(dir);
  btfkit::save_image(Image(kWidth, kHeight - 1, 1, 0.1f), dir / "small.tif");
  const std::string out = (dir / "merged.exr").string();
  const auto before = dir.entries();

  auto r = run_btfkit(bracket_args(dir) + " --exposures-us 250,1000 --out " + out, dir.path);
  CHECK(r.code == 1);
  CHECK_THAT(r.err, StartsWith("btfkit: error: hdr: 2 exposures for 3 images"));

  r = run_btfkit("hdr --images " + (dir / "a.tif").string() + " " + (dir / "small.tif").string() +
                     " --exposures-us 250,1000 --out " + out,
                 dir.path);
  CHECK(r.code == 1);
  CHECK_THAT(r.err, StartsWith("btfkit: error: hdr: image 1 is 160x79x1, image 0 is 160x80x1"));

  r = run_btfkit(bracket_args(dir) + " --exposures-us 250,0,4000 --out " + out, dir.path);
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Contains("exposures must be positive"));

  r = run_btfkit(bracket_args(dir) + " --exposures-us 250,1000,4000 --dark " + (dir / "small.tif").string() +
                     " --out " + out,
                 dir.path);
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Contains("the dark frame is 160x79x1"));

  r = run_btfkit(bracket_args(dir) + " --exposures-us 250,1000,4000 --out " + (dir / "merged.png").string(), dir.path);
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Contains("must be an .exr file"));

  r = run_btfkit(bracket_args(dir) + " --exposures-us 250,1000,4000 --dark " + (dir / "a.tif").string() +
                     " --black-level 10 --out " + out,
                 dir.path);
  CHECK(r.code != 0);  // --dark and --black-level exclude each other

  std::vector<std::string> after = dir.entries();
  std::erase(after, "stdout.txt");
  std::erase(after, "stderr.txt");
  CHECK(after == before);
}

TEST_CASE("btfkit hdr counts pixels where the dark frame is brighter than the photo", "[cli][hdr]") {
  btfkit::test::TempDir dir("cli-hdr-dark");
  write_bracket(dir);
  Image dark(kWidth, kHeight, 1, float(kBlack));
  for (int y = 0; y < kHeight; ++y) dark.at(20, y) = 0.9f;  // a column lit in the dark frame
  btfkit::save_image(dark, dir / "dark.tif");
  const auto r = run_btfkit(bracket_args(dir) + " --exposures-us 250,1000,4000 --dark " + (dir / "dark.tif").string() +
                                " --out " + (dir / "merged.exr").string() + " --json",
                            dir.path);
  INFO(r.err);
  REQUIRE(r.code == 0);
  const auto j = nlohmann::json::parse(r.out);
  CHECK(j["dark_brighter"] == kHeight);
  CHECK(j["no_valid_sample"] == kHeight);
  const Image merged = btfkit::load_image(dir / "merged.exr");
  CHECK(merged.at(20, 40) == 0);
}

TEST_CASE("btfkit hdr decodes 8-bit sRGB brackets to linear before merging", "[cli][hdr]") {
  btfkit::test::TempDir dir("cli-hdr-srgb");
  write_bracket(dir, true);
  const auto r = run_btfkit("hdr --images " + (dir / "a.png").string() + " " + (dir / "b.png").string() + " " +
                                (dir / "c.png").string() + " --exposures-us 250,1000,4000 --transfer srgb --bits 8 " +
                                "--black-level 7.65 --out " + (dir / "merged.exr").string() + " --json",
                            dir.path);
  INFO(r.err);
  REQUIRE(r.code == 0);
  const Image merged = btfkit::load_image(dir / "merged.exr");
  // 8-bit steps limit the deepest shadows; from the second decade up the merge is linear to a few %.
  for (int x = 48; x < kWidth; x += 16) {
    double sum = 0;
    for (int y = 8; y < kHeight; ++y) sum += merged.at(x, y);
    INFO("column " << x);
    CHECK(sum / (kHeight - 8) / truth(x, 8) == Approx(1).epsilon(0.05));
  }
}

TEST_CASE("btfkit hdr --darks: each exposure less its own dark frame (dark current grows with t)", "[cli][hdr]") {
  btfkit::test::TempDir dir("cli-hdr-darks");
  const double t_us[] = {250, 1000, 4000};
  std::string images, darks;
  btfkit::ImageWriteOptions exr;
  exr.depth = btfkit::PixelDepth::Float;
  for (int i = 0; i < 3; ++i) {
    // Noiseless: black 0.03 plus 2e-6 per us of dark current, plus t X.
    const double black = kBlack + 2e-6 * t_us[i];
    Image photo(kWidth, kHeight, 1), dark(kWidth, kHeight, 1, float(black));
    for (int y = 0; y < kHeight; ++y)
      for (int x = 0; x < kWidth; ++x) photo.at(x, y) = float(std::min(1.0, black + t_us[i] * truth(x, y)));
    const char* photo_names[] = {"p0.exr", "p1.exr", "p2.exr"};
    const char* dark_names[] = {"d0.exr", "d1.exr", "d2.exr"};
    const std::string p = (dir / photo_names[i]).string(), d = (dir / dark_names[i]).string();
    btfkit::save_image(photo, p, exr);
    btfkit::save_image(dark, d, exr);
    images += " " + p;
    if (i > 0) darks += ",";
    darks += d;
  }
  const std::string common = "hdr --images" + images + " --exposures-us 250,1000,4000 --gain 0.6 --read-noise 3 --json --out ";
  auto r = run_btfkit(common + (dir / "m.exr").string() + " --darks " + darks, dir.path);
  INFO(r.err);
  REQUIRE(r.code == 0);
  const Image merged = btfkit::load_image(dir / "m.exr");
  double worst = 0;
  for (int x = 4; x < kWidth; ++x) worst = std::max(worst, std::abs(merged.at(x, 40) / truth(x, 40) - 1));
  CHECK(worst < 1e-3);
  // One dark frame (the longest's) for all: the short exposures' black is off by 7.5e-3, 30 times
  // the darkest pixels' signal at 250 us; the merge is then off far more than the test allows.
  r = run_btfkit(common + (dir / "one.exr").string() + " --dark " + (dir / "d2.exr").string(), dir.path);
  REQUIRE(r.code == 0);
  const Image wrong = btfkit::load_image(dir / "one.exr");
  double worst_wrong = 0;
  for (int x = 4; x < kWidth; ++x) worst_wrong = std::max(worst_wrong, std::abs(wrong.at(x, 40) / truth(x, 40) - 1));
  CHECK(worst_wrong > 0.01);
  r = run_btfkit(common + (dir / "bad.exr").string() + " --darks " + darks.substr(0, darks.rfind(',')), dir.path);
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Contains("2 dark frames for 3 images"));
  CHECK_FALSE(fs::exists(dir / "bad.exr"));
}
