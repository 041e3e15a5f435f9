#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "core/error.hpp"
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
