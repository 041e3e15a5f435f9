#include <catch2/catch.hpp>

#include "sim/tag_family.hpp"

using namespace btfkit::sim;
using Catch::Matchers::Contains;

TEST_CASE("tag bitmaps come from the library's code words, with their borders", "[sim][tags]") {
  const TagBitmap t = render_tag("tag36h11", 0);
  REQUIRE(t.total_width == 10);
  REQUIRE(t.width_at_border == 8);
  for (int i = 0; i < 10; ++i) {  // white outer ring, black border ring inside it
    CHECK_FALSE(t.black(i, 0));
    CHECK_FALSE(t.black(0, i));
    CHECK_FALSE(t.black(i, 9));
    CHECK_FALSE(t.black(9, i));
  }
  for (int i = 1; i < 9; ++i) {
    CHECK(t.black(i, 1));
    CHECK(t.black(1, i));
    CHECK(t.black(i, 8));
    CHECK(t.black(8, i));
  }
  // Different ids differ in their data bits.
  CHECK(render_tag("tag36h11", 0).cells != render_tag("tag36h11", 1).cells);
  // Families with a reversed border: the detected square is not the bitmap's outer edge.
  const TagBitmap s = render_tag("tagStandard41h12", 3);
  CHECK(s.total_width == 9);
  CHECK(s.width_at_border == 5);
}

TEST_CASE("unknown families and ids are errors that say what exists", "[sim][tags]") {
  CHECK_THROWS_WITH(render_tag("tag99h1", 0), Contains("unknown tag family 'tag99h1'") && Contains("tag36h11"));
  CHECK_THROWS_WITH(render_tag("tag36h11", 587), Contains("ids 0..586"));
  CHECK_THROWS_WITH(render_tag("tag36h11", -1), Contains("does not exist"));
}
