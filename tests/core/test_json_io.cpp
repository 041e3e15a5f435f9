#include <fstream>
#include <limits>

#include <catch2/catch.hpp>

#include "core/error.hpp"
#include "core/json_io.hpp"
#include "core/texture_frame.hpp"
#include "support/temp_dir.hpp"

using namespace btfkit;
using Catch::Matchers::Contains;
using Catch::Matchers::StartsWith;

TEST_CASE("JSON Lines: records with line numbers, truncation and bad records reported", "[core][json]") {
  test::TempDir dir("jsonl");
  const auto path = dir.path / "r.jsonl";
  std::ofstream(path) << "{\"a\": 1}\n{\"a\": 2}\n";
  std::vector<long> lines;
  for_each_jsonl_record(path, [&](long line, const nlohmann::json& j) {
    lines.push_back(line);
    CHECK(j["a"] == line);
  });
  CHECK(lines == std::vector<long>{1, 2});
  std::ofstream(path, std::ios::app) << "{\"a\": 3";
  CHECK_THROWS_WITH(for_each_jsonl_record(path, [](long, const nlohmann::json&) {}),
                    Contains("r.jsonl:3:") && Contains("truncated"));
  std::ofstream(path, std::ios::trunc) << "{\"a\": 1}\n[1,\n";
  CHECK_THROWS_WITH(for_each_jsonl_record(path, [](long, const nlohmann::json&) {}),
                    Contains("r.jsonl:2:") && Contains("invalid JSON"));
  std::ofstream(path, std::ios::trunc) << "{\"a\": 1}\n";
  CHECK_THROWS_WITH(for_each_jsonl_record(path, [](long, const nlohmann::json& j) {
                      json_field<std::string>(j, "b", "record");
                    }),
                    Contains("r.jsonl:1:") && Contains("missing field 'b'"));
}

TEST_CASE("JSON nested too deep is refused with the file named, at any reader", "[core][json][hostile]") {
  test::TempDir dir("json-deep");
  // A million levels overflowed the stack when the value was copied; 257 is one past the limit.
  for (size_t depth : {size_t(kMaxJsonDepth + 1), size_t(1000000)}) {
    const std::string deep = std::string(depth, '[') + std::string(depth, ']');
    std::ofstream(dir / "deep.json") << "{\"a\": " << deep << "}";
    CHECK_THROWS_WITH(read_json_file(dir / "deep.json"), Contains("deep.json") && Contains("nested deeper than 256"));
    std::ofstream(dir / "r.jsonl") << "{\"a\": 1}\n{\"truth\": " << deep << "}\n";
    CHECK_THROWS_WITH(for_each_jsonl_record(dir / "r.jsonl", [](long, const nlohmann::json&) {}),
                      Contains("r.jsonl:2:") && Contains("nested deeper"));
  }
  // The limit itself is accepted: the whole document, object included, is 256 deep.
  const size_t ok = kMaxJsonDepth - 1;
  std::ofstream(dir / "ok.json") << "{\"a\": " << std::string(ok, '[') << std::string(ok, ']') << "}";
  CHECK(read_json_file(dir / "ok.json").contains("a"));
}

TEST_CASE("a number beyond a double is a clean error naming the file, at any reader", "[core][json][hostile]") {
  // Found by fuzz_json_readers: nlohmann's out_of_range (not a parse_error) escaped every reader.
  test::TempDir dir("json-overflow");
  std::ofstream(dir / "big.json") << "{\"a\": 9.8e68286929}";
  CHECK_THROWS_AS(read_json_file(dir / "big.json"), FileError);
  CHECK_THROWS_WITH(read_json_file(dir / "big.json"), StartsWith((dir / "big.json").string() + ": invalid JSON: ") &&
                                                          Contains("number overflow"));
  std::ofstream(dir / "r.jsonl") << "{\"a\": 1}\n{\"a\": -1e400}\n";
  CHECK_THROWS_WITH(for_each_jsonl_record(dir / "r.jsonl", [](long, const nlohmann::json&) {}),
                    Contains("r.jsonl:2: invalid JSON: ") && Contains("number overflow"));
}

TEST_CASE("whole numbers are read strictly: no fractions, signs, booleans or wrap-around", "[core][json][hostile]") {
  const auto j = nlohmann::json::parse(R"({"i": 7, "f": 0.7, "neg": -1, "b": true, "s": "3", "big": 4294967296})");
  CHECK(json_whole_field(j, "i", 10, "rec") == 7);
  for (const char* key : {"f", "neg", "b", "s"})
    CHECK_THROWS_WITH(json_whole_field(j, key, 10, "rec"), Contains(std::string("rec: field '") + key + "' must be a whole number from 0 to 10"));
  CHECK_THROWS_WITH(json_whole_field(j, "big", 4294967295u, "rec"), Contains("not 4294967296"));
  CHECK_THROWS_WITH(json_whole_field(j, "absent", 10, "rec"), Contains("missing field 'absent'"));
}

TEST_CASE("integer fields refuse what does not fit: 1e300, a negative count, a fraction", "[core][json][hostile]") {
  // 1e300 into an int64 was undefined behaviour (found by the json_readers fuzzer, a journal's
  // t_capture_ns); -1 into a uint64 became 18446744073709551615, 2.5 became 2.
  const auto j = nlohmann::json::parse(
      R"({"huge": 1e300, "neg": -1, "half": 2.5, "whole": 3.0, "edge": 9223372036854775807, "over": 9223372036854775808,
          "fedge": 9223372036854775808.0, "ok": -5, "s": "3"})");
  CHECK_THROWS_WITH(json_field<std::int64_t>(j, "huge", "rec"), Contains("rec: field 'huge': must be a whole number from ") &&
                                                                    Contains("not 1e+300"));
  CHECK_THROWS_WITH(json_field<std::uint64_t>(j, "neg", "rec"), Contains("field 'neg': must be a whole number from 0 to"));
  CHECK_THROWS_WITH(json_field<int>(j, "half", "rec"), Contains("field 'half': must be a whole number"));
  CHECK_THROWS_WITH(json_field<std::int64_t>(j, "over", "rec"), Contains("not 9223372036854775808"));
  CHECK_THROWS_WITH(json_field<std::int64_t>(j, "fedge", "rec"), Contains("field 'fedge'"));
  CHECK_THROWS_WITH(json_field<unsigned>(j, "s", "rec"), Contains("field 's': must be a whole number, not \"3\""));
  CHECK(json_field<int>(j, "whole", "rec") == 3);
  CHECK(json_field<std::int64_t>(j, "edge", "rec") == std::numeric_limits<std::int64_t>::max());
  CHECK(json_field<std::uint64_t>(j, "over", "rec") == 9223372036854775808ull);
  CHECK(json_field<int>(j, "ok", "rec") == -5);
  CHECK_THROWS_WITH(json_field<std::uint8_t>(j, "edge", "rec"), Contains("from 0 to 255"));
}

TEST_CASE("json_field names the field and the type problem", "[core][json]") {
  const auto j = nlohmann::json::parse(R"({"n": "x", "v": [1, 2]})");
  CHECK_THROWS_WITH(json_field<int>(j, "n", "thing"), Contains("thing: field 'n'"));
  CHECK_THROWS_WITH(json_vec3_field(j, "v", "thing"), Contains("thing: field 'v'"));
  CHECK(json_field_or<int>(j, "absent", 7, "thing") == 7);
}

TEST_CASE("texture frame: texel centres, rows downwards from +y", "[core][texture]") {
  TextureFrame t{{-20, -10, 20, 10}, 4};
  CHECK(t.width() == 160);
  CHECK(t.height() == 80);
  CHECK(t.mm_from_texel(0, 0).isApprox(Eigen::Vector2d(-20 + 0.125, 10 - 0.125)));
  CHECK(t.mm_from_texel(159, 79).isApprox(Eigen::Vector2d(20 - 0.125, -10 + 0.125)));
  // Texel edges: -0.5 is the rectangle's edge.
  CHECK(t.mm_from_texel(-0.5, -0.5).isApprox(Eigen::Vector2d(-20, 10)));
  const Eigen::Vector2d back = t.texel_from_mm(3.3, -4.4);
  CHECK(t.mm_from_texel(back.x(), back.y()).isApprox(Eigen::Vector2d(3.3, -4.4)));
}
