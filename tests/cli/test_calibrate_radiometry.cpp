// btfkit calibrate radiometry and rectify --radiometry as a user runs them: a white tile's session
// and a material's on one simulated rig (LEDs that differ, vignetting, black level and dark
// frames); the calibration file, reflectance textures, and what is refused.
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

std::string rig(const std::string& material, int noise_seed, int views) {
  return R"({"name": "radiometry rig", "sim": {"material": {"name": ")" + material + R"("}, "noise_seed": )" +
         std::to_string(noise_seed) + R"(,
    "camera": {"width": 480, "height": 360, "supersampling": 2, "vignetting_power": 4},
    "sensor": {"black_level": 0.01, "dark_current_e_per_s": 50, "dark_current_spread": 0.5},
    "views": {"count": )" + std::to_string(views) + R"(, "theta_max_deg": 40},
    "lights": {"count": 4, "theta_max_deg": 60, "intensity_spread": 0.1, "colour_spread": 0.03, "beam_exponent": 1},
    "truth": {"texels_per_mm": 1, "supersampling": 2}},
  "plan": {"exposures_us": [20000], "dark_frames": 1}})";
}

}  // namespace

TEST_CASE("btfkit calibrate radiometry, then rectify --radiometry gives reflectance", "[cli][radiometry]") {
  btfkit::test::TempDir dir("cli-radiometry");
  const fs::path w = dir.path / "w", p = dir.path / "p", rad = dir.path / "rad.json";
  for (const auto& [name, text] : {std::pair{"white.json", rig("white", 1, 2)}, {"pebbles.json", rig("pebbles", 2, 2)},
                                   {"other.json", rig("pebbles", 3, 3)}})
    std::ofstream(dir.path / name) << text;
  REQUIRE(run("capture --rig " + (dir.path / "white.json").string() + " --out " + w.string() + " -q", dir.path).code == 0);
  REQUIRE(run("capture --rig " + (dir.path / "pebbles.json").string() + " --out " + p.string() + " -q", dir.path).code == 0);

  const Result cal = run("calibrate radiometry " + p.string() + " --white " + w.string() + " --out " + rad.string() +
                             " --json -q", dir.path);
  INFO(cal.err);
  REQUIRE(cal.code == 0);
  const json file = json::parse(cal.out);
  CHECK(file == json::parse(std::ifstream(rad)));
  CHECK(file["format"] == "btfkit-radiometry");
  CHECK(file["leds"].size() == 4);
  CHECK(file["cameras"].size() == 2);
  CHECK(file["fit"]["images"] == 8);
  CHECK(file["fit"]["rms_percent"].get<double>() < 0.5);
  CHECK(fs::exists(dir.path / "rad.white" / "manifest.json"));  // the white tile's rectified set, beside it

  const Result rect = run("rectify " + p.string() + " --out " + (dir.path / "pr").string() + " --radiometry " +
                              rad.string() + " --json -q", dir.path);
  INFO(rect.err);
  REQUIRE(rect.code == 0);
  const json summary = json::parse(rect.out);
  CHECK(summary["units"] == "reflectance");
  CHECK(summary["accepted"] == 8);
  CHECK(summary["radiometry"]["normalisation"]["file"] == rad.string());

  SECTION("a session of another rig (a camera the calibration lacks) is refused; nothing is written") {
    REQUIRE(run("capture --rig " + (dir.path / "other.json").string() + " --out " + (dir.path / "o").string() + " -q",
                dir.path).code == 0);
    const Result bad = run("calibrate radiometry " + (dir.path / "o").string() + " --white " + w.string() + " --out " +
                               (dir.path / "bad.json").string() + " -q", dir.path);
    CHECK(bad.code != 0);
    CHECK_THAT(bad.err, Contains("camera 'cam2' is not in the radiometric calibration"));
    CHECK_FALSE(fs::exists(dir.path / "bad.json"));
    const Result bad_rect = run("rectify " + (dir.path / "o").string() + " --out " + (dir.path / "or").string() +
                                    " --radiometry " + rad.string() + " -q", dir.path);
    CHECK(bad_rect.code != 0);
    CHECK_THAT(bad_rect.err, Contains("camera 'cam2'"));
    CHECK_FALSE(fs::exists(dir.path / "or"));
  }
  SECTION("--radiometry needs a session, and a 16-bit format cannot hold reflectance") {
    CHECK_THAT(run("rectify --images " + (p / "frames").string() + " --board " + (p / "board.json").string() +
                       " --out x --radiometry " + rad.string(), dir.path).err,
               Contains("--radiometry needs a SESSION_DIR"));
    CHECK_THAT(run("rectify " + p.string() + " --out x --format png --radiometry " + rad.string(), dir.path).err,
               Contains("--format exr"));
  }
}
