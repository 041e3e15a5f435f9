#include <cmath>
#include <vector>

#include <apriltag.h>

#include <catch2/catch.hpp>

#include "core/error.hpp"
#include "core/statistics.hpp"
#include "core/tag_families.hpp"

using namespace btfkit;
using Catch::Matchers::Contains;

TEST_CASE("upper_median is element n/2 of the sorted values, if_empty for none", "[core][statistics]") {
  CHECK(upper_median({3.0}) == 3.0);
  CHECK(upper_median({5.0, 1.0, 4.0}) == 4.0);
  CHECK(upper_median({4.0, 1.0, 3.0, 2.0}) == 3.0);  // the larger middle value, not 2.5
  CHECK(upper_median({2.0, 2.0, 1.0, 2.0, 7.0}) == 2.0);
  CHECK(std::isnan(upper_median({})));
  CHECK(upper_median({}, 0.0) == 0.0);
}

TEST_CASE("tag families: the library's families by name, an unknown name listed against the known", "[core][tags]") {
  const auto names = tag_family_names();
  REQUIRE(names.size() == 9);
  CHECK(names.front() == "tag36h11");
  for (const auto& name : names) {
    INFO(name);
    const TagFamilyPtr family = create_tag_family(name);
    REQUIRE(family);
    CHECK(family->ncodes > 0);
  }
  const TagFamilyPtr t36 = create_tag_family("tag36h11");
  CHECK(t36->ncodes == 587);
  CHECK(t36->width_at_border == 8);
  CHECK_THROWS_WITH(create_tag_family("tag37h11"),
                    Contains("unknown tag family 'tag37h11'") && Contains("known: tag36h11, tag36h10,"));
}
