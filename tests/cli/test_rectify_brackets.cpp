// btfkit capture, rectify, build and eval on a session with an exposure bracket and dark frames,
// as a new user runs them: one texture per (view, LED), radiance per microsecond, no dark frame
// rectified, the model built and evaluated; and what is refused.
#include <fstream>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "support/run_btfkit.hpp"
#include "support/temp_dir.hpp"

using Catch::Matchers::Contains;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

using Result = btfkit::test::CommandResult;
constexpr auto run = btfkit::test::run_btfkit;

// 2 views x 3 LEDs, a 3-exposure bracket and 2 dark frames per view and exposure, on a sensor with a
// black level and dark current.
const char* kRig = R"({"name": "bracketed sim rig",
  "sim": {"camera": {"width": 480, "height": 360, "supersampling": 2},
          "sensor": {"black_level": 0.01, "dark_current_e_per_s": 200, "dark_current_spread": 0.5},
          "views": {"count": 2, "theta_max_deg": 40}, "lights": {"count": 3, "theta_max_deg": 50},
          "truth": {"texels_per_mm": 1, "supersampling": 2}},
  "plan": {"exposures_us": [5000, 20000, 80000], "dark_frames": 2}})";

}  // namespace

TEST_CASE("btfkit rectify merges a session's brackets, and build and eval read the result", "[cli][brackets]") {
  btfkit::test::TempDir dir("cli-brackets");
  std::ofstream(dir.path / "rig.json") << kRig;
  const fs::path s = dir.path / "s", r = dir.path / "r";
  REQUIRE(run("capture --rig " + (dir.path / "rig.json").string() + " --out " + s.string() + " -q", dir.path).code == 0);

  SECTION("rectify, build, eval") {
    const Result rect = run("rectify " + s.string() + " --out " + r.string() + " --json -q", dir.path);
    INFO(rect.err);
    REQUIRE(rect.code == 0);
    const json summary = json::parse(rect.out);
    CHECK(summary["total"] == 6);  // 2 views x 3 LEDs of 2 x (6 dark + 9 lit) frames
    CHECK(summary["accepted"] == 6);
    CHECK(summary["units"] == "value_per_us");
    CHECK(summary["radiometry"]["dark_frames"]["subtracted"] == true);
    for (const auto& im : summary["images"]) {
      REQUIRE(im["sources"].size() == 3);
      CHECK(im["sources"][0]["dark"].size() == 2);
      CHECK(im["hdr"]["exposures_us"] == json({5000.0, 20000.0, 80000.0}));
    }
    const Result build = run("build " + r.string() + " --out " + (dir.path / "m.btfm").string() + " --json", dir.path);
    INFO(build.err);
    REQUIRE(build.code == 0);
    const Result eval = run("eval " + (dir.path / "m.btfm").string() + " " + r.string() + " --holdout 0 --json", dir.path);
    INFO(eval.err);
    REQUIRE(eval.code == 0);
    const json e = json::parse(eval.out);
    CHECK(e["units"] == "value_per_us");
    CHECK(e["psnr_peak"].get<double>() < 1e-3);  // the data's peak, not full scale 1
    CHECK(e["tensortextures"]["rmse"].get<double>() < 1e-3 * e["psnr_peak"].get<double>());
  }

  SECTION("16-bit textures cannot hold radiance per microsecond: refused before anything is written") {
    const Result rect = run("rectify " + s.string() + " --out " + r.string() + " --format png -q", dir.path);
    CHECK(rect.code != 0);
    CHECK_THAT(rect.err, Contains("radiance per microsecond") && Contains("--format exr"));
    CHECK_FALSE(fs::exists(r));
  }

  SECTION("--no-dark: a black level instead, and the dark frames are still not rectified") {
    // The sensor's black level left in, the noise fit fails, and says what is likely wrong.
    const Result bad = run("rectify " + s.string() + " --out " + r.string() + " --no-dark -q", dir.path);
    CHECK(bad.code != 0);
    CHECK_THAT(bad.err, Contains("camera 'cam0'") && Contains("--black-level"));
    CHECK_FALSE(fs::exists(r));
    const Result rect = run("rectify " + s.string() + " --out " + r.string() + " --no-dark --black-level 0.01 --json -q", dir.path);
    INFO(rect.err);
    REQUIRE(rect.code == 0);
    const json summary = json::parse(rect.out);
    CHECK(summary["total"] == 6);
    CHECK(summary["radiometry"]["dark_frames"]["subtracted"] == false);
    CHECK(summary["radiometry"]["black_level"] == 0.01);
    CHECK(summary["accepted"] == 6);
  }
}
