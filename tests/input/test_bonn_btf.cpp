#include <fstream>

#include <catch2/catch.hpp>

#include "core/direction.hpp"
#include "core/error.hpp"
#include "input/bonn_btf.hpp"
#include "support/temp_dir.hpp"

using namespace btfkit;

TEST_CASE("Bonn file names: spaces or underscores, jpg/png/exr", "[input][bonn]") {
  const auto a = input::parse_bonn_name("tl015 pl000 tv030 pv060.jpg");
  REQUIRE(a);
  CHECK(a->theta_light == 15);
  CHECK(a->phi_light == 0);
  CHECK(a->theta_view == 30);
  CHECK(a->phi_view == 60);
  CHECK(input::parse_bonn_name("tl075_pl330_tv000_pv000.png"));
  CHECK(input::parse_bonn_name("tl075 pl330 tv000 pv000.EXR"));
  CHECK_FALSE(input::parse_bonn_name("tl075 pl330 tv000.jpg"));
  CHECK_FALSE(input::parse_bonn_name("tl075-pl330-tv000-pv000.jpg"));
  CHECK_FALSE(input::parse_bonn_name("tl095 pl330 tv000 pv000.jpg"));
  CHECK_FALSE(input::parse_bonn_name("tl075 pl330 tv000 pv000.jpg.bak"));
}

TEST_CASE("Bonn folder: a light x view grid with directions from the names", "[input][bonn]") {
  test::TempDir dir("bonn");
  for (const char* n : {"tl000 pl000 tv000 pv000.jpg", "tl030 pl090 tv000 pv000.jpg", "tl000 pl000 tv045 pv180.jpg",
                        "tl030 pl090 tv045 pv180.jpg", "readme.txt"})
    std::ofstream(dir / n) << "x";
  const input::BonnSet s = input::read_bonn_folder(dir.path);
  REQUIRE(s.entries.size() == 4);
  REQUIRE(s.light_dirs.size() == 2);
  REQUIRE(s.view_dirs.size() == 2);
  CHECK(rad_to_deg(spherical_from_direction(s.light_dirs[1]).theta) == Approx(30));
  CHECK(rad_to_deg(spherical_from_direction(s.light_dirs[1]).phi) == Approx(90));
  CHECK(rad_to_deg(spherical_from_direction(s.view_dirs[1]).phi) == Approx(180));
  test::TempDir empty("bonn-empty");
  CHECK_THROWS_WITH(input::read_bonn_folder(empty.path), Catch::Matchers::Contains("no Bonn BTF images"));
}

TEST_CASE("Bonn zip: entries in a folder of the archive, resource forks skipped", "[input][bonn][zip]") {
  const std::vector<std::string> names = {"wool/", "wool/tl000 pl000 tv000 pv000.jpg", "wool/tl030 pl090 tv000 pv000.jpg",
                                          "__MACOSX/wool/tl030 pl090 tv000 pv000.jpg", "wool/readme.txt"};
  const input::BonnSet s = input::read_bonn_zip("wool.zip", names);
  CHECK(s.archive == "wool.zip");
  REQUIRE(s.entries.size() == 2);
  CHECK(s.entries[1].file == "wool/tl030 pl090 tv000 pv000.jpg");
  CHECK(s.entries[1].light == 1);
  CHECK(s.light_dirs.size() == 2);
  CHECK(s.view_dirs.size() == 1);
  CHECK_THROWS_WITH(input::read_bonn_zip("x.zip", {"readme.txt"}), Catch::Matchers::Contains("x.zip: no Bonn BTF images"));
}
