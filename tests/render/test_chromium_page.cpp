// The headless-Chromium page check (tests/support/chromium_page.hpp) that the report page's test
// relies on can fail: a missing image, a script error and a blank page are each caught, and a good
// page passes. Chromium is required: without it these tests fail, saying so (CI installs it,
// scripts/packages.txt).
#include <catch2/catch.hpp>

#include <algorithm>
#include <fstream>
#include <string>

#include "core/image.hpp"
#include "render/svg_plot.hpp"
#include "support/chromium_page.hpp"
#include "support/temp_dir.hpp"

using namespace btfkit;
using btfkit::test::ChromiumPage;

namespace {

void write(const std::filesystem::path& file, const std::string& text) {
  std::ofstream out(file, std::ios::binary);
  out << text;
  REQUIRE(out.good());
}

// Loads the page; fails the test, saying why, when Chromium is missing or did not run.
ChromiumPage load(const test::TempDir& dir, const std::string& name) {
  if (test::chromium_path().empty())
    FAIL("Chromium is not installed, so the report page cannot be checked: apt-get install chromium "
         "(Debian 12; scripts/packages.txt lists it), or set BTFKIT_CHROMIUM to its path");
  ChromiumPage page = test::check_page(dir / name, dir / (name + ".png"));
  INFO(page.why_not);
  REQUIRE(page.ran);
  return page;
}

std::string joined(const std::vector<std::string>& lines) {
  std::string all;
  for (const std::string& l : lines) all += l + "\n";
  return all;
}

bool any_contains(const std::vector<std::string>& lines, const std::string& what) {
  return std::any_of(lines.begin(), lines.end(), [&](const std::string& l) { return l.find(what) != std::string::npos; });
}

}  // namespace

TEST_CASE("a good page with an inline SVG and a local PNG loads without errors and is not blank", "[chromium]") {
  test::TempDir dir("chromium");
  Image swatch(64, 48, 3);
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 64; ++x) swatch.at(x, y, 0) = float(x) / 63, swatch.at(x, y, 1) = float(y) / 47, swatch.at(x, y, 2) = 0.5f;
  save_image(swatch, dir / "swatch.png", {.depth = PixelDepth::U8});
  write(dir / "good.html",
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>good</title></head><body>\n"
        "<h1>A good page</h1>\n"
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"200\" height=\"100\"><circle cx=\"50\" cy=\"50\" r=\"40\" "
        "fill=\"#1f77b4\"/></svg>\n"
        "<img src=\"swatch.png\" width=\"128\" height=\"96\" alt=\"swatch\">\n"
        "<script>console.log('a plain log line is not an error');</script>\n"
        "</body></html>\n");
  const ChromiumPage page = load(dir, "good.html");
  INFO("console:\n" << joined(page.console_errors) << "failed:\n" << joined(page.failed_resources));
  CHECK(page.console_errors.empty());
  CHECK(page.failed_resources.empty());
  CHECK_FALSE(page.screenshot_blank);
  const Image shot = load_image(page.screenshot);
  CHECK(shot.width == 1280);
  CHECK(shot.height == 2400);
  WARN("one page check took " << page.seconds << " s");
}

TEST_CASE("a page referencing a missing image reports the failed resource", "[chromium]") {
  test::TempDir dir("chromium");
  write(dir / "missing.html",
        "<!DOCTYPE html>\n<html><body><p>text</p>\n<img src=\"plots/missing.png\" alt=\"gone\">\n</body></html>\n");
  const ChromiumPage page = load(dir, "missing.html");
  INFO("console:\n" << joined(page.console_errors) << "failed:\n" << joined(page.failed_resources));
  REQUIRE(page.failed_resources.size() == 1);
  CHECK(page.failed_resources[0] == test::chromium_detail::file_url(dir / "plots/missing.png") + ": net::ERR_FILE_NOT_FOUND");
  CHECK(any_contains(page.console_errors, "error: Failed to load resource: net::ERR_FILE_NOT_FOUND"));
  CHECK_FALSE(page.screenshot_blank);
}

TEST_CASE("a page with a script error reports it on the console", "[chromium]") {
  test::TempDir dir("chromium");
  write(dir / "script.html",
        "<!DOCTYPE html>\n<html><body><p>text</p>\n"
        "<script>console.log('not reported'); console.warn('a warning');</script>\n"
        "<script>undefinedFunction()</script>\n</body></html>\n");
  const ChromiumPage page = load(dir, "script.html");
  INFO("console:\n" << joined(page.console_errors));
  CHECK(page.failed_resources.empty());
  REQUIRE(page.console_errors.size() == 2);
  CHECK(page.console_errors[0] == "warning: a warning (" + test::chromium_detail::file_url(dir / "script.html") + ":3)");
  CHECK(page.console_errors[1] == "error: Uncaught ReferenceError: undefinedFunction is not defined (" +
                                      test::chromium_detail::file_url(dir / "script.html") + ":4)");
  CHECK_FALSE(any_contains(page.console_errors, "not reported"));
}

TEST_CASE("an empty white page gives a blank screenshot", "[chromium]") {
  test::TempDir dir("chromium");
  write(dir / "white.html", "<!DOCTYPE html>\n<html><body style=\"background: white\"></body></html>\n");
  const ChromiumPage page = load(dir, "white.html");
  CHECK(page.console_errors.empty());
  CHECK(page.failed_resources.empty());
  CHECK(page.screenshot_blank);
  CHECK(page.screenshot_spread == 0);
}

TEST_CASE("a page that does not exist is not checked, and says so", "[chromium]") {
  test::TempDir dir("chromium");
  const ChromiumPage none = test::check_page(dir / "nowhere.html", dir / "nowhere.png");
  CHECK_FALSE(none.ran);
  CHECK(none.why_not == "no such page: " + (dir / "nowhere.html").string());
}

TEST_CASE("an svg_plot chart renders in Chromium without errors", "[chromium][svg]") {
  test::TempDir dir("chromium");
  render::PlotOptions o;
  o.title = "RMS error <per texel> & rank";
  o.x_label = "rank";
  o.y_label = "error";
  o.log_y = true;
  const std::string svg = render::svg_plot({{"HOOI", {1, 2, 4, 8, 16}, {0.3, 0.1, 0.04, 0.01, 0.004}, "", true, true},
                                            {"PCA", {1, 2, 4, 8, 16}, {0.4, 0.2, 0.1, 0.05, 0.02}, "", true, false}},
                                           o);
  write(dir / "plot.svg", svg);
  write(dir / "plot.html", "<!DOCTYPE html>\n<html><body>\n" + svg + "<img src=\"plot.svg\" alt=\"the same as a file\">\n</body></html>\n");
  const ChromiumPage page = load(dir, "plot.html");
  INFO("console:\n" << joined(page.console_errors) << "failed:\n" << joined(page.failed_resources));
  CHECK(page.console_errors.empty());
  CHECK(page.failed_resources.empty());
  CHECK_FALSE(page.screenshot_blank);
}
