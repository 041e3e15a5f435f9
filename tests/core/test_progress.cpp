#include <cstdio>

#include <catch2/catch.hpp>

#include "core/progress.hpp"
#include "support/temp_dir.hpp"

using namespace btfkit;
using Catch::Matchers::Contains;

namespace {
std::string captured(std::FILE* f) {
  std::fflush(f);
  std::rewind(f);
  std::string s;
  for (int c; (c = std::fgetc(f)) != EOF;) s += char(c);
  return s;
}
}  // namespace

TEST_CASE("progress, plain: a final line with count, time and rate, no carriage returns", "[core][progress]") {
  std::FILE* f = std::tmpfile();
  {
    Progress p("sim", 10, "frames", {.enabled = true, .force_terminal = 0, .plain_interval_s = 0.0, .stream = f});
    for (int i = 0; i < 10; ++i) p.advance();
    p.finish();
  }
  const std::string out = captured(f);
  std::fclose(f);
  CHECK_THAT(out, Contains("sim: 10 frames in") && Contains("frames/s"));
  CHECK_THAT(out, Contains("/10 frames") && Contains("ETA"));  // intermediate lines
  CHECK(out.find('\r') == std::string::npos);
  CHECK(out.find("\033[") == std::string::npos);
}

TEST_CASE("progress, terminal: a bar redrawn in place", "[core][progress]") {
  std::FILE* f = std::tmpfile();
  {
    Progress p("rectify", 4, "images", {.enabled = true, .force_terminal = 1, .plain_interval_s = 0, .stream = f});
    p.advance(4);
  }  // destructor finishes the line
  const std::string out = captured(f);
  std::fclose(f);
  CHECK_THAT(out, Contains("\r\033[K") && Contains("rectify: 4 images in"));
  CHECK(out.back() == '\n');
}

TEST_CASE("progress disabled prints nothing", "[core][progress]") {
  std::FILE* f = std::tmpfile();
  {
    Progress p("x", 3, "items", {.enabled = false, .force_terminal = 0, .plain_interval_s = 0, .stream = f});
    p.advance(3);
    CHECK(p.done() == 3);
  }
  CHECK(captured(f).empty());
  std::fclose(f);
}

TEST_CASE("durations for people", "[core][progress]") {
  CHECK(format_duration(1.25) == "1.2 s");
  CHECK(format_duration(184) == "3 min 04 s");
  CHECK(format_duration(3720) == "1 h 02 min");
  CHECK(format_duration(-1) == "?");
}
