// The fiducial board description: layout, validation and the board file.
#include <fstream>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "core/board.hpp"
#include "core/error.hpp"
#include "support/temp_dir.hpp"

using namespace btfkit;
using Catch::Matchers::Contains;

TEST_CASE("ring board: tags around the window, upright, counter-clockwise, apart", "[core][board]") {
  BoardLayoutOptions o;
  const Board b = make_ring_board(o);
  CHECK(b.sample.x0 == -20);
  CHECK(b.sample.x1 == 20);
  REQUIRE(b.tags.size() == 16);  // 5 per side at 14 mm pitch, corners shared
  for (size_t i = 0; i < b.tags.size(); ++i) {
    const auto& c = b.tags[i].corners_mm;
    CHECK(b.tags[i].id == int(i));
    // apriltag order for an upright tag: (xmin,ymin), (xmax,ymin), (xmax,ymax), (xmin,ymax).
    CHECK(c[0].x() == Approx(c[3].x()));
    CHECK(c[1].x() == Approx(c[2].x()));
    CHECK(c[0].y() == Approx(c[1].y()));
    CHECK(c[1].x() - c[0].x() == Approx(o.tag_size_mm));
    CHECK(c[2].y() - c[1].y() == Approx(o.tag_size_mm));
    // Clear of the window by the gap.
    const double gap_x = std::max(b.sample.x0 - c[1].x(), c[0].x() - b.sample.x1);
    const double gap_y = std::max(b.sample.y0 - c[2].y(), c[0].y() - b.sample.y1);
    CHECK(std::max(gap_x, gap_y) >= o.gap_mm - 1e-9);
    for (size_t j = 0; j < i; ++j) {
      const Eigen::Vector2d d = (b.tags[i].corners_mm[0] - b.tags[j].corners_mm[0]);
      CHECK(d.norm() >= o.min_pitch_mm - 1e-9);
    }
  }
}

TEST_CASE("board file round trip", "[core][board]") {
  test::TempDir dir("board");
  BoardLayoutOptions o;
  o.family = "tagStandard41h12";
  o.first_id = 100;
  const Board b = make_ring_board(o);
  save_board(b, dir.path / "board.json");
  const Board r = load_board(dir.path / "board.json");
  CHECK(r.family == "tagStandard41h12");
  REQUIRE(r.tags.size() == b.tags.size());
  for (size_t i = 0; i < b.tags.size(); ++i) {
    CHECK(r.tags[i].id == b.tags[i].id);
    for (int k = 0; k < 4; ++k) CHECK(r.tags[i].corners_mm[size_t(k)] == b.tags[i].corners_mm[size_t(k)]);
  }
  CHECK(r.find_tag(103) != nullptr);
  CHECK(r.find_tag(3) == nullptr);
}

TEST_CASE("board validation names the problem", "[core][board]") {
  Board b = make_ring_board({});
  SECTION("duplicate id") {
    b.tags[3].id = b.tags[1].id;
    REQUIRE_THROWS_WITH(b.validate(), Contains("tags[3]") && Contains("duplicate id"));
  }
  SECTION("clockwise corners") {
    std::swap(b.tags[2].corners_mm[1], b.tags[2].corners_mm[3]);
    REQUIRE_THROWS_WITH(b.validate(), Contains("tags[2]") && Contains("counter-clockwise"));
  }
  SECTION("tag over the sample") {
    for (auto& c : b.tags[0].corners_mm) c += Eigen::Vector2d(15, 15);
    REQUIRE_THROWS_WITH(b.validate(), Contains("tags[0]") && Contains("overlaps the sample"));
  }
  SECTION("empty sample rectangle") {
    b.sample.x1 = b.sample.x0;
    REQUIRE_THROWS_WITH(b.validate(), Contains("sample rectangle"));
  }
}

TEST_CASE("board file errors name the file, the line or the field", "[core][board]") {
  test::TempDir dir("board-bad");
  const auto path = dir.path / "board.json";
  SECTION("syntax error") {
    std::ofstream(path) << "{\n  \"family\": \"tag36h11\",\n  \"tags\": [,]\n}\n";
    REQUIRE_THROWS_WITH(load_board(path), Contains("board.json:3:") && Contains("invalid JSON"));
  }
  SECTION("missing field") {
    nlohmann::json j = make_ring_board({});
    j["tags"][4].erase("corners");
    std::ofstream(path) << j.dump();
    REQUIRE_THROWS_WITH(load_board(path), Contains("board.json") && Contains("tags[4]") &&
                                              Contains("missing field 'corners'"));
  }
  SECTION("three corners") {
    nlohmann::json j = make_ring_board({});
    j["tags"][0]["corners"].erase(3);
    std::ofstream(path) << j.dump();
    REQUIRE_THROWS_WITH(load_board(path), Contains("tags[0]") && Contains("4 points"));
  }
  SECTION("a tag id that would wrap") {
    nlohmann::json j = make_ring_board({});
    j["tags"][2]["id"] = 4294967896u;  // became 600 when read as an int
    std::ofstream(path) << j.dump();
    REQUIRE_THROWS_WITH(load_board(path), Contains("board.json") && Contains("tags[2]") &&
                                              Contains("field 'id' must be a whole number from 0 to 1048576"));
  }
  SECTION("missing file") {
    REQUIRE_THROWS_WITH(load_board(dir.path / "nope.json"), Contains("nope.json"));
  }
}
