// The out-of-core scratch file of floats (model/float_scratch_file): what is written reads back,
// ranges outside it are refused without touching it, and it is never visible in its folder.
#include <catch2/catch.hpp>
#include <filesystem>
#include <thread>
#include <vector>

#include "core/error.hpp"
#include "model/float_scratch_file.hpp"
#include "support/temp_dir.hpp"

using namespace btfkit;
using namespace btfkit::model;

TEST_CASE("a float scratch file reads back what two threads wrote, and refuses ranges outside it", "[model][streamed]") {
  test::TempDir dir("float-scratch");
  FloatScratchFile file(dir.path, 10000, "the test's scratch file");
  CHECK(file.size() == 10000);
  CHECK(std::filesystem::is_empty(dir.path));  // unlinked at once
  std::vector<float> values(10000);
  for (size_t i = 0; i < values.size(); ++i) values[i] = float(i) * 0.5f - 7;
  std::thread a([&] { file.write(0, values.data(), 5000); });
  std::thread b([&] { file.write(5000, values.data() + 5000, 5000); });
  a.join();
  b.join();
  std::vector<float> back(10000, -1);
  file.read(0, back.data(), 10000);
  CHECK(back == values);
  std::vector<float> part(3);
  file.read(9997, part.data(), 3);
  CHECK(part == std::vector<float>(values.end() - 3, values.end()));

  const std::vector<float> junk(10, 99);
  CHECK_THROWS_WITH(file.write(9995, junk.data(), 10), Catch::Contains("the test's scratch file: floats 9995 to 10005 are not in its 10000"));
  CHECK_THROWS_WITH(file.read(-1, part.data(), 1), Catch::Contains("are not in its 10000"));
  file.read(0, back.data(), 10000);
  CHECK(back == values);  // nothing was written
}

TEST_CASE("a float scratch file in a folder that cannot take it is an error naming it", "[model][streamed]") {
  CHECK_THROWS_WITH(FloatScratchFile("/nonexistent-btfkit-folder", 10, "the build's scratch file"),
                    Catch::Contains("cannot create the build's scratch file"));
}
