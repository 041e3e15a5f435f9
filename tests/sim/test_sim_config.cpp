#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "core/error.hpp"
#include "core/json_io.hpp"
#include "sim/sim_config.hpp"

using namespace btfkit;
using namespace btfkit::sim;
using Catch::Matchers::Contains;

TEST_CASE("sim config: JSON round trip keeps every setting", "[sim][config]") {
  SimConfig c;
  c.material.name = "coins";
  c.camera.width = 1280;
  c.camera.distortion.p2 = 3e-4;
  c.sensor.bit_depth = 8;
  c.sensor.transfer = Transfer::SRGB;
  c.views.rings = {{0, 1, 0}, {40, 5, 12}};
  c.dome.radius_mm = 250;
  c.turntable_deg = {0, 90, 180};
  c.board.family = "tag25h9";
  const nlohmann::json j = c;
  SimConfig r;
  update_from_json(r, j);
  CHECK(nlohmann::json(r) == j);
  CHECK(r.frame_count() == 3 * 6 * 24);
}

TEST_CASE("sim config: absent fields keep their defaults", "[sim][config]") {
  const SimConfig defaults;
  SimConfig c;
  update_from_json(c, nlohmann::json::parse(R"({"camera": {"width": 800}, "material": "cloth"})"));
  CHECK(c.camera.width == 800);
  CHECK(c.camera.height == defaults.camera.height);
  CHECK(c.material.name == "cloth");
  CHECK(c.frame_count() == 12 * 24);
}

TEST_CASE("sim config: typos and bad values are named", "[sim][config]") {
  SimConfig c;
  CHECK_THROWS_WITH(update_from_json(c, nlohmann::json::parse(R"({"camera": {"widht": 800}})")),
                    Contains("unknown field 'camera.widht'"));
  CHECK_THROWS_WITH(update_from_json(c, nlohmann::json::parse(R"({"views": {"count": "many"}})")),
                    Contains("views.count"));
  CHECK_THROWS_WITH(update_from_json(c, nlohmann::json::parse(R"({"sensor": {"transfer": "gamma"}})")),
                    Contains("sensor.transfer"));
  SimConfig bad_depth;
  bad_depth.sensor.bit_depth = 12;
  CHECK_THROWS_WITH(bad_depth.validate(), Contains("bit_depth"));
  SimConfig bad_material;
  bad_material.material.name = "velvet";
  CHECK_THROWS_WITH(bad_material.validate(), Contains("unknown material 'velvet'"));
}

TEST_CASE("sim config: radiometric fields read, round-trip and are checked", "[sim][config][radiometry]") {
  const SimConfig defaults;
  CHECK(defaults.sensor.black_level == 0);
  CHECK(defaults.sensor.dark_current_e_per_s == 0);
  CHECK(defaults.sensor.dark_current_spread == 0);
  CHECK(defaults.dome.intensity_spread == 0);
  CHECK(defaults.dome.colour_spread == 0);
  CHECK(defaults.dome.beam_exponent == 0);
  CHECK(defaults.camera.vignetting_power == 0);
  CHECK(defaults.material.white_albedo == 0.99);
  CHECK_FALSE(defaults.truth_white);
  SimConfig c;
  update_from_json(c, nlohmann::json::parse(R"({
      "material": {"name": "white", "white_albedo": 0.95},
      "sensor": {"black_level": 0.01, "dark_current_e_per_s": 50, "dark_current_spread": 0.5},
      "lights": {"intensity_spread": 0.1, "colour_spread": 0.03, "beam_exponent": 1, "scale": [1, 0.02]},
      "camera": {"vignetting_power": 4},
      "truth": {"white": true}})"));
  CHECK(c.material.name == "white");
  CHECK(c.material.white_albedo == 0.95);
  CHECK(c.sensor.black_level == 0.01);
  CHECK(c.sensor.dark_current_e_per_s == 50);
  CHECK(c.sensor.dark_current_spread == 0.5);
  CHECK(c.dome.intensity_spread == 0.1);
  CHECK(c.dome.colour_spread == 0.03);
  CHECK(c.dome.beam_exponent == 1);
  CHECK(c.dome.scale == std::vector<double>{1, 0.02});
  CHECK(c.camera.vignetting_power == 4);
  CHECK(c.truth_white);
  c.validate();
  SimConfig r;
  update_from_json(r, nlohmann::json(c));
  CHECK(nlohmann::json(r) == nlohmann::json(c));

  auto invalid = [](const char* text) {
    SimConfig bad;
    update_from_json(bad, nlohmann::json::parse(text));
    bad.validate();
  };
  CHECK_THROWS_WITH(invalid(R"({"sensor": {"black_level": 0.5}})"), Contains("black_level"));
  CHECK_THROWS_WITH(invalid(R"({"sensor": {"black_level": -0.01}})"), Contains("black_level"));
  CHECK_THROWS_WITH(invalid(R"({"sensor": {"dark_current_e_per_s": -1}})"), Contains("dark_current_e_per_s"));
  CHECK_THROWS_WITH(invalid(R"({"sensor": {"dark_current_spread": -0.1}})"), Contains("dark_current_spread"));
  CHECK_THROWS_WITH(invalid(R"({"lights": {"intensity_spread": -0.1}})"), Contains("intensity_spread"));
  CHECK_THROWS_WITH(invalid(R"({"lights": {"colour_spread": -0.1}})"), Contains("colour_spread"));
  CHECK_THROWS_WITH(invalid(R"({"lights": {"beam_exponent": -1}})"), Contains("beam_exponent"));
  CHECK_THROWS_WITH(invalid(R"({"lights": {"scale": [1, 0]}})"), Contains("lights.scale factors must be in (0, 10]"));
  CHECK_THROWS_WITH(invalid(R"({"lights": {"count": 2, "scale": [1, 1, 1]}})"), Contains("lights.scale has 3 factors for 2 LEDs"));
  CHECK_THROWS_WITH(invalid(R"({"camera": {"vignetting_power": -2}})"), Contains("vignetting_power"));
  CHECK_THROWS_WITH(invalid(R"({"material": {"white_albedo": 1.2}})"), Contains("white_albedo"));
  CHECK_THROWS_WITH(invalid(R"({"lights": {"beam": 1}})"), Contains("unknown field 'lights.beam'"));
  CHECK_THROWS_WITH(invalid(R"({"truth": {"whte": true}})"), Contains("unknown field 'truth.whte'"));
  SimConfig unknown;
  unknown.material.name = "velvet";
  CHECK_THROWS_WITH(unknown.validate(), Contains("pebbles, coins, cloth, white"));
}

TEST_CASE("sim config: the radiometry examples load and validate", "[sim][config][examples]") {
  for (const char* name : {"white.json", "radiometry.json"}) {
    INFO(name);
    SimConfig c;
    update_from_json(c, read_json_file(std::filesystem::path(BTFKIT_SOURCE_DIR) / "examples/sim" / name));
    c.validate();
    CHECK(c.sensor.black_level > 0);
    CHECK(c.camera.vignetting_power == 4);
  }
}
