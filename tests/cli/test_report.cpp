// btfkit render and btfkit report as a user meets them: a small simulated run rendered and
// reported, the page checked in headless Chromium (no console error, no missing resource, not
// blank), and bad input refused with nothing lost.
#include <fstream>
#include <regex>
#include <set>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "core/image.hpp"
#include "support/chromium_page.hpp"
#include "support/hardware_skip.hpp"
#include "support/run_btfkit.hpp"
#include "support/temp_dir.hpp"

using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

using Result = btfkit::test::CommandResult;
Result run(const std::string& args, const fs::path& scratch) { return btfkit::test::run_btfkit(args, scratch); }

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

const std::string kTorus = std::string(BTFKIT_SOURCE_DIR) + "/examples/meshes/torus.obj";

// A run's folder in the demo's layout: session/, rectified/, model.btfm, render/*/.
fs::path small_run() {
  static btfkit::test::TempDir data("cli-report-run");
  const fs::path d = data.path;
  static const bool made = [&] {
    bool ok = run("sim --out " + (d / "session").string() +
                      " --views 4 --lights 6 --width 480 --height 360 --supersampling 2 --texels-per-mm 1 -q", d).code == 0 &&
              run("rectify " + (d / "session").string() + " --out " + (d / "rectified").string() + " --texels-per-mm 1 -q",
                  d).code == 0 &&
              run("build " + (d / "rectified").string() + " --out " + (d / "model.btfm").string() + " --ranks 0,4,3", d).code == 0;
    const std::string m = (d / "model.btfm").string(), r = (d / "render").string();
    ok = ok && run("render " + m + " --out " + r + "/plane --size 96x64 --frames 3 --video " + r + "/plane/orbit.avi -q", d).code == 0;
    ok = ok && run("render " + m + " --geometry cylinder --out " + r + "/cylinder --size 64x64 -q", d).code == 0;
    ok = ok && run("render " + m + " --geometry " + kTorus + " --out " + r + "/torus --size 64x64 --format png -q", d).code == 0;
    return ok;
  }();
  REQUIRE(made);
  return d;
}

}  // namespace

TEST_CASE("btfkit render writes frames, a video and render.json", "[cli][render]") {
  const fs::path d = small_run();
  const nlohmann::json j = nlohmann::json::parse(slurp(d / "render/plane/render.json"));
  CHECK(j["frames"].size() == 3);
  CHECK(j["width"] == 96);
  CHECK(j["height"] == 64);
  CHECK(j["video"]["path"] == "orbit.avi");  // inside the folder: relative to it
  CHECK_THAT(j["command"].get<std::string>(), Contains("btfkit render") && Contains("--frames 3"));
  for (int f = 0; f < 3; ++f) {
    const std::string stem = "render/plane/frame_000" + std::to_string(f);
    const btfkit::Image exr = btfkit::load_image(d / (stem + ".exr")), png = btfkit::load_image(d / (stem + ".png"));
    CHECK(exr.width == 96);
    CHECK(png.height == 64);
    // The PNG is the EXR through the sRGB curve, to 8 bits.
    double worst = 0;
    for (size_t k = 0; k < exr.pixels.size(); ++k)
      worst = std::max(worst, std::abs(double(btfkit::linear_to_srgb(std::clamp(exr.pixels[k], 0.0f, 1.0f))) -
                                       btfkit::linear_to_srgb(png.pixels[k])));
    CHECK(worst <= 0.5 / 255 + 1e-6);
    CHECK(exr.pixels[size_t(32 * 96 + 48) * 3] > 0);  // the plane is in the middle of the picture
  }
  CHECK(fs::file_size(d / "render/plane/orbit.avi") > 1000);
  CHECK_FALSE(fs::exists(d / "render/torus/frame_0000.exr"));  // --format png
  // A second rendering with fewer frames leaves none of the first one's behind.
  const Result again = run("render " + (d / "model.btfm").string() + " --out " + (d / "again").string() +
                               " --size 32x32 --frames 3 -q", d);
  REQUIRE(again.code == 0);
  REQUIRE(run("render " + (d / "model.btfm").string() + " --out " + (d / "again").string() + " --size 32x32 -q", d).code == 0);
  CHECK_FALSE(fs::exists(d / "again/frame_0001.png"));
  CHECK(fs::exists(d / "again/frame_0000.png"));
}

TEST_CASE("btfkit render: bad meshes and options are one-line errors naming the cause", "[cli][render]") {
  const fs::path d = small_run();
  btfkit::test::TempDir dir("cli-render-bad");
  const std::string m = (d / "model.btfm").string();
  {
    std::ofstream(dir.path / "bad.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1\n";
  }
  const Result no_uv = run("render " + m + " --geometry " + (dir.path / "bad.obj").string() + " --out " +
                               (dir.path / "out").string() + " -q", dir.path);
  CHECK(no_uv.code == 1);
  CHECK_THAT(no_uv.err, Contains("bad.obj:5") && Contains("texture coordinates"));
  const Result shape = run("render " + m + " --geometry cube --out " + (dir.path / "out").string(), dir.path);
  CHECK(shape.code == 1);
  CHECK_THAT(shape.err, Contains("plane, cylinder, sphere or a .obj file, not 'cube'"));
  const Result size = run("render " + m + " --size 512 --out " + (dir.path / "out").string(), dir.path);
  CHECK(size.code == 1);
  CHECK_THAT(size.err, Contains("--size must be 2 numbers separated by 'x', not '512'"));
  const Result video = run("render " + m + " --video " + (dir.path / "v.mkv").string() + " --out " + (dir.path / "out").string(), dir.path);
  CHECK(video.code == 1);
  CHECK_THAT(video.err, Contains("--video must end in .mp4 or .avi"));
  CHECK_FALSE(fs::exists(dir.path / "out/frame_0000.png"));
}

namespace {

// Every src and href of the page (and every frame of an animation) is a relative path to a file
// in the report folder, and Chromium shows the page with no console message, no resource that
// failed, and not one colour.
void check_report_page(const fs::path& page, const fs::path& screenshot) {
  const std::string html = slurp(page);
  // Every src and href is a relative path to a file in the report folder.
  const std::regex link(R"((?:src|href)="([^"]*)\")");
  std::set<std::string> links;
  for (auto it = std::sregex_iterator(html.begin(), html.end(), link); it != std::sregex_iterator(); ++it)
    links.insert((*it)[1].str());
  const std::regex frames(R"(data-frames="([^"]*)\")");
  for (auto it = std::sregex_iterator(html.begin(), html.end(), frames); it != std::sregex_iterator(); ++it) {
    std::string list = (*it)[1].str();
    for (size_t p = 0; p <= list.size();) {
      const size_t q = std::min(list.find('|', p), list.size());
      links.insert(list.substr(p, q - p));
      p = q + 1;
    }
  }
  CHECK(links.size() > 20);
  for (const std::string& l : links) {
    INFO(l);
    CHECK(l.find("..") == std::string::npos);
    CHECK(l.find(':') == std::string::npos);  // no scheme: no server, no CDN
    CHECK(l.front() != '/');
    CHECK(fs::is_regular_file(page.parent_path() / l));
  }
  const auto loaded = btfkit::test::check_page(page, screenshot);
  INFO(loaded.why_not);
  REQUIRE(loaded.ran);
  for (const auto& m : loaded.console_errors) FAIL_CHECK("console: " << m);
  for (const auto& m : loaded.failed_resources) FAIL_CHECK("not loaded: " << m);
  CHECK_FALSE(loaded.screenshot_blank);
}

}  // namespace

TEST_CASE("btfkit report: every file the page names exists, and Chromium shows it without an error", "[cli][report]") {
  const fs::path d = small_run();
  const Result r = run("report " + d.string() + " --holdout 1", d);
  REQUIRE(r.code == 0);
  const fs::path page = d / "report/index.html";
  check_report_page(page, d / "report-screenshot.png");
  const std::string html = slurp(page);
  // The sections a newcomer reads, and the renderings' animation.
  for (const char* s : {"Captured frames", "Rectified textures", "Rectification quality", "The model", "Predictions",
                        "Renderings", "made by <code>btfkit eval", "class=\"flip\"", "orbit.avi", "1 is the camera's full scale"})
    CHECK_THAT(html, Contains(s));
  // The page's numbers are btfkit eval's.
  const Result e = run("eval " + (d / "model.btfm").string() + " " + (d / "rectified").string() + " --holdout 1 --json", d);
  REQUIRE(e.code == 0);
  const auto ej = nlohmann::json::parse(e.out), rj = nlohmann::json::parse(slurp(d / "report/report.json"));
  CHECK(rj["tensortextures"]["rmse"] == ej["tensortextures"]["rmse"]);
  CHECK(rj["held_out_lights"]["rmse"] == ej["held_out_lights"]["rmse"]);
}

// Opt-in, as the hardware tests: the demo's own page (scripts/demo.sh writes demo/report).
TEST_CASE("the demo's report page loads in Chromium (set BTFKIT_REPORT_PAGE to run)", "[.report-page]") {
  const fs::path page = btfkit::test::device_or_skip("BTFKIT_REPORT_PAGE", "BTFKIT_REPORT_PAGE=demo/report/index.html");
  btfkit::test::TempDir dir("cli-report-page");
  check_report_page(page, dir.path / "screenshot.png");
}

TEST_CASE("btfkit report refuses to replace a folder that is not a report, and needs a model", "[cli][report]") {
  const fs::path d = small_run();
  btfkit::test::TempDir dir("cli-report-bad");
  fs::create_directories(dir.path / "mine");
  { std::ofstream(dir.path / "mine/notes.txt") << "keep me"; }
  const Result r = run("report " + d.string() + " --out " + (dir.path / "mine").string() + " --holdout 0", dir.path);
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Contains("is not a btfkit report folder: not replaced"));
  CHECK(slurp(dir.path / "mine/notes.txt") == "keep me");
  const Result none = run("report " + dir.path.string() + " --out " + (dir.path / "rep").string(), dir.path);
  CHECK(none.code == 1);
  CHECK_THAT(none.err, Contains("no model: give --model, or a DIR holding model.btfm"));
  CHECK_FALSE(fs::exists(dir.path / "rep"));
  const Result inside = run("report " + d.string() + " --out " + (d / "rectified/report").string(), dir.path);
  CHECK(inside.code == 1);
  CHECK_THAT(inside.err, Contains("lies inside the input"));
}
