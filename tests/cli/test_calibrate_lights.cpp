// btfkit calibrate lights as a user runs it: a simulated sphere capture in, lights.json and a
// relight .lp out, the LEDs where the truth has them; bad input refused with what is wrong and
// nothing written.
#include <algorithm>
#include <cmath>
#include <fstream>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "support/run_btfkit.hpp"
#include "support/temp_dir.hpp"

using Catch::Matchers::Contains;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

constexpr auto run = btfkit::test::run_btfkit;

const char* kRig = R"({"camera": {"width": 960, "height": 720, "supersampling": 6},
  "sensor": {"exposure_us": 30000, "noise": true, "black_level": 0.01},
  "views": {"count": 1, "theta_max_deg": 0},
  "lights": {"count": 8, "theta_max_deg": 60, "position_jitter_mm": 3},
  "spheres": {"radius_mm": 12.7}, "truth": {"texels_per_mm": 1, "supersampling": 1}})";

double angle_deg(const json& a, const json& b) {
  double dot = 0, na = 0, nb = 0;
  for (int i = 0; i < 3; ++i) dot += double(a[i]) * double(b[i]), na += double(a[i]) * double(a[i]), nb += double(b[i]) * double(b[i]);
  return std::acos(std::clamp(dot / std::sqrt(na * nb), -1.0, 1.0)) * 180 / M_PI;
}

}  // namespace

TEST_CASE("calibrate lights: a session's sphere photos give lights.json and a .lp with the true directions", "[cli][lights]") {
  btfkit::test::TempDir dir("cli-lights");
  std::ofstream(dir.path / "rig.json") << kRig;
  std::ofstream(dir.path / "balls.json") << R"({"radius_mm": 12.7, "count": 2})";
  const fs::path s = dir.path / "s";
  REQUIRE(run("sim --config " + (dir.path / "rig.json").string() + " --out " + s.string() + " -q", dir.path).code == 0);

  const auto r = run("calibrate lights --images " + s.string() + " --spheres " + (dir.path / "balls.json").string() +
                         " --out " + (dir.path / "lights.json").string() + " --lp " + (dir.path / "lights.lp").string() +
                         " --json",
                     dir.path);
  INFO(r.out << r.err);
  REQUIRE(r.code == 0);
  const json printed = json::parse(r.out);
  std::ifstream in(dir.path / "lights.json");
  const json written = json::parse(in);
  CHECK(printed == written);
  CHECK(written["format"] == "btfkit-lights");
  CHECK(written["version"] == 1);
  CHECK(written["spheres"].size() == 2);
  CHECK(written["spheres_left_out"].empty());
  std::ifstream truth_file(s / "truth" / "truth.json");
  const json truth = json::parse(truth_file);
  REQUIRE(written["leds"].size() == 8);
  for (const auto& l : written["leds"]) {
    INFO(l.dump());
    REQUIRE(l["located"] == true);
    REQUIRE(l["position_mm"].is_array());
    const json& t = truth["extra"]["led_positions_mm"][l["led"].get<size_t>()];
    CHECK(angle_deg(l["direction"], t) < 0.5);
    CHECK(l["highlights_px"].size() == 2);
  }
  // The .lp: the count, then one "image dx dy dz" line per LED, the same unit directions.
  std::ifstream lp(dir.path / "lights.lp");
  int count = 0;
  lp >> count;
  CHECK(count == 8);
  for (int i = 0; i < count; ++i) {
    std::string name;
    double x = 0, y = 0, z = 0;
    lp >> name >> x >> y >> z;
    CHECK(name == written["leds"][size_t(i)]["image"]);
    CHECK(std::abs(std::sqrt(x * x + y * y + z * z) - 1) < 1e-6);
    // Component by component: an angle from acos has a floor of about 1e-6 degrees.
    const json& d = written["leds"][size_t(i)]["direction"];
    CHECK(std::abs(x - d[0].get<double>()) + std::abs(y - d[1].get<double>()) + std::abs(z - d[2].get<double>()) < 1e-8);
  }

  // The summary a person reads.
  const auto text = run("calibrate lights --images " + s.string() + " --spheres " + (dir.path / "balls.json").string() +
                            " --out " + (dir.path / "again.json").string(),
                        dir.path);
  CHECK(text.code == 0);
  CHECK_THAT(text.out, Contains("8 LEDs located (8 positions, 0 directions only), 0 not"));
  CHECK_THAT(text.out, Contains("sphere 1"));

  // A radius the silhouettes contradict: refused, with the radius named, and nothing written.
  std::ofstream(dir.path / "wrong.json") << R"({"radius_mm": 9, "count": 2})";
  const auto wrong = run("calibrate lights --images " + s.string() + " --spheres " + (dir.path / "wrong.json").string() +
                             " --out " + (dir.path / "wrong-lights.json").string() + " --lp " +
                             (dir.path / "wrong.lp").string(),
                         dir.path);
  CHECK(wrong.code != 0);
  CHECK_THAT(wrong.err, Contains("no sphere could be measured") && Contains("radius"));
  CHECK_FALSE(fs::exists(dir.path / "wrong-lights.json"));
  CHECK_FALSE(fs::exists(dir.path / "wrong.lp"));

  // Photos without a session need the board and the camera; unknown sphere-file fields are named.
  fs::create_directories(dir.path / "photos");
  fs::copy_file(s / "frames" / fs::directory_iterator(s / "frames")->path().filename(), dir.path / "photos" / "a.png");
  const auto bare = run("calibrate lights --images " + (dir.path / "photos").string() + " --spheres " +
                            (dir.path / "balls.json").string() + " --out " + (dir.path / "x.json").string(),
                        dir.path);
  CHECK(bare.code != 0);
  CHECK_THAT(bare.err, Contains("--board and --camera"));
  std::ofstream(dir.path / "typo.json") << R"({"radius_mm": 12.7, "cuont": 2})";
  const auto typo = run("calibrate lights --images " + s.string() + " --spheres " + (dir.path / "typo.json").string() +
                            " --out " + (dir.path / "x.json").string(),
                        dir.path);
  CHECK(typo.code != 0);
  CHECK_THAT(typo.err, Contains("cuont"));
}
