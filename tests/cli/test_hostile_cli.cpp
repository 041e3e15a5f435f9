// Hostile input and data safety as a user meets them: bad files and options are one clear line
// naming the file or option, and no file btfkit did not write is touched.
#include <fstream>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "core/image.hpp"
#include "support/run_btfkit.hpp"
#include "support/temp_dir.hpp"

using Catch::Matchers::Contains;
using Catch::Matchers::StartsWith;
namespace fs = std::filesystem;
using btfkit::test::CommandResult;
using btfkit::test::slurp;

namespace {

CommandResult run(const std::string& args, const fs::path& scratch) { return btfkit::test::run_btfkit(args, scratch); }

// A bash script with "btfkit" standing for the binary (for cd, ulimit and relative paths).
CommandResult run_script(const std::string& script, const fs::path& scratch) {
  std::ofstream(scratch / "script.sh") << "btfkit() { \"" << BTFKIT_BINARY << "\" \"$@\"; }\n" << script << "\n";
  const std::string cmd = "bash " + (scratch / "script.sh").string() + " >" + (scratch / "stdout.txt").string() + " 2>" +
                          (scratch / "stderr.txt").string();
  const int status = std::system(cmd.c_str());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, slurp(scratch / "stdout.txt"), slurp(scratch / "stderr.txt")};
}

const char* kSession = "--views 3 --lights 2 --width 640 --height 480 --supersampling 2 --texels-per-mm 1 -q";

// One simulated session (3 views x 2 lights), made once; tests that change it take a copy.
fs::path session() {
  static btfkit::test::TempDir data("cli-hostile-session");
  static const bool made = run("sim --out " + (data.path / "s").string() + " " + kSession, data.path).code == 0;
  REQUIRE(made);
  return data.path / "s";
}

fs::path copy_of_session(const fs::path& dir) {
  fs::copy(session(), dir / "s", fs::copy_options::recursive);
  return dir / "s";
}

// Every file below `dir` with its bytes, to show that nothing changed.
std::map<std::string, std::string> snapshot(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) files[fs::relative(e.path(), dir).string()] = slurp(e.path());
  return files;
}

std::vector<std::string> lines_of(const fs::path& file) {
  std::vector<std::string> lines;
  std::ifstream in(file);
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  return lines;
}

void write_lines(const fs::path& file, const std::vector<std::string>& lines, const std::string& tail = "") {
  std::ofstream out(file, std::ios::trunc);
  for (const auto& l : lines) out << l << "\n";
  out << tail;
}

}  // namespace

TEST_CASE("photos too small to hold a tag are refused by size, not crashed on", "[cli][hostile]") {
  btfkit::test::TempDir dir("cli-tiny");
  fs::create_directories(dir / "p");
  for (int side : {1, 4, 8, 12, 31})
    btfkit::save_image(btfkit::Image(side, side, 3, 0.5f), dir / "p" / (std::string("t") + std::to_string(side) + ".png"));
  const auto r = run("rectify --images " + (dir / "p").string() + " --board " + BTFKIT_SOURCE_DIR +
                         "/examples/rigs/board.json --out " + (dir / "r").string() + " -q",
                     dir.path);
  REQUIRE(r.code == 0);
  CHECK_THAT(r.out, Contains("5 rejected"));
  for (int side : {1, 4, 8, 12, 31})
    CHECK_THAT(r.out, Contains(std::string("t") + std::to_string(side) + ".png: detection failed: the image is " + std::to_string(side) + "x" +
                               std::to_string(side) + " pixels: too small to measure (the minimum is 32x32)"));
  const auto d = run("detect " + (dir / "p" / "t4.png").string(), dir.path);
  CHECK(d.code == 1);
  CHECK_THAT(d.err, StartsWith("btfkit: error: ") && Contains("too small to measure"));
}

TEST_CASE("a truncated or damaged PNG is one line of btfkit's, nothing of libpng's", "[cli][hostile]") {
  btfkit::test::TempDir dir("cli-png");
  btfkit::Image im(64, 48, 3);
  for (size_t k = 0; k < im.pixels.size(); ++k) im.pixels[k] = float((k * 37) % 101) / 100.0f;
  btfkit::save_image(im, dir / "whole.png");
  const std::string png = btfkit::test::slurp(dir / "whole.png");
  const size_t idat = png.find("IDAT");
  REQUIRE(idat != std::string::npos);
  std::string flipped = png;
  flipped[idat + 20] = char(flipped[idat + 20] ^ 0xff);  // inside the compressed data
  std::ofstream(dir / "cut.png", std::ios::binary) << png.substr(0, idat + 100);
  std::ofstream(dir / "flipped.png", std::ios::binary) << flipped;
  const std::string at = std::to_string(idat - 4);  // the chunk starts with its length
  for (const auto& [file, says] :
       {std::pair<std::string, std::string>{"cut.png", "truncated: the file ends inside its IDAT chunk at byte " + at},
        {"flipped.png", "damaged: its IDAT chunk at byte " + at + " fails its CRC check"}}) {
    const auto r = run("detect " + (dir / file).string(), dir.path);
    INFO(r.err);
    CHECK(r.code == 1);
    // libpng (under OpenImageIO) printed "libpng error: IDAT: ..." on a line of its own before this.
    CHECK_THAT(r.err, StartsWith("btfkit: error: " + (dir / file).string() + ": " + says));
    CHECK_THAT(r.err, !Contains("libpng"));
  }
  CHECK_THAT(run("detect " + (dir / "whole.png").string(), dir.path).err, !Contains("libpng") && !Contains("error"));
}

TEST_CASE("thread counts, ranks and non-finite numbers are checked strictly", "[cli][hostile]") {
  btfkit::test::TempDir dir("cli-numbers");
  const std::string out = (dir / "r").string();
  const auto t = run("rectify " + session().string() + " --out " + out + " --threads 100000", dir.path);
  CHECK(t.code != 0);
  CHECK_THAT(t.err, Contains("--threads") && Contains("100000") && Contains("256"));
  CHECK_FALSE(fs::exists(out));
  const auto tpm = run("rectify " + session().string() + " --out " + out + " --texels-per-mm 1e6", dir.path);
  CHECK(tpm.code == 1);
  CHECK_THAT(tpm.err, Contains("texture frame") && Contains("more than the 150000000"));
  CHECK_FALSE(fs::exists(out));
  std::ofstream(dir / "x.zip") << "not read";
  for (const char* ranks : {"1e3,0,0", "0x10,0,0", "1,2", "1,2,3,", "-1,0,0", "1,,3"}) {
    const auto b = run("build " + (dir / "x.zip").string() + " --out " + (dir / "m.btfm").string() + " --ranks " + ranks, dir.path);
    CHECK(b.code == 1);
    CHECK_THAT(b.err, Contains("--ranks must be three whole numbers") && Contains(ranks));
  }
  const auto nan = run("build " + (dir / "x.zip").string() + " --out " + (dir / "m.btfm").string() + " --target-error nan", dir.path);
  CHECK(nan.code != 0);
  CHECK_THAT(nan.err, Contains("--target-error") && Contains("not a finite number"));
  const auto view = run("synth " + (dir / "x.zip").string() + " --view 10,nan --light 0,0 --out " + (dir / "a.exr").string(), dir.path);
  CHECK(view.code != 0);
  CHECK_THAT(view.err, Contains("--view") && Contains("not a finite number"));
  CHECK_FALSE(fs::exists(dir / "m.btfm"));
}

TEST_CASE("a file-size limit is a one-line error, and a re-run finishes without stale temporaries", "[cli][hostile]") {
  btfkit::test::TempDir dir("cli-fsize");
  const std::string s = session().string();
  // 64 KiB: the manifest fits, a 160 x 160 float texture (300 KiB) does not.
  const auto r = run_script("cd " + dir.path.string() + " && ulimit -f 64 && btfkit rectify " + s + " --out r -q --threads 1", dir.path);
  CHECK(r.code == 1);
  // The error names the texture (OpenEXR says "File output failed", the journal "File too large").
  CHECK_THAT(r.err, StartsWith("btfkit: error: r/textures/0000") && !Contains(".tmp-"));
  for (const char* part : {"textures", "masks"})
    for (const auto& e : fs::directory_iterator(dir / "r" / part)) CHECK_THAT(e.path().filename().string(), !Contains(".tmp-"));
  const auto again = run("rectify " + s + " --out " + (dir / "r").string() + " -q --json", dir.path);
  REQUIRE(again.code == 0);
  CHECK(nlohmann::json::parse(again.out)["accepted"] == 6);
}

TEST_CASE("rectify --force clears only a rectified set, and in it only what btfkit wrote", "[cli][hostile]") {
  btfkit::test::TempDir dir("cli-force");
  const std::string s = session().string();
  SECTION("a directory that is not a set is refused, with or without --force") {
    fs::create_directories(dir / "r/textures");
    std::ofstream(dir / "r/textures/sentinel.txt") << "mine";
    std::ofstream(dir / "r/records.jsonl") << "{\"my\": \"own records\"}\n";
    const auto before = snapshot(dir / "r");
    for (const char* force : {"", " --force"}) {
      const auto r = run("rectify " + s + " --out " + (dir / "r").string() + force + " -q", dir.path);
      CHECK(r.code == 1);
      CHECK_THAT(r.err, Contains("no manifest.json: not a btfkit rectified set, so nothing there is touched"));
      CHECK(snapshot(dir / "r") == before);
    }
  }
  SECTION("a set is cleared of its own files; a user's file in it stays") {
    REQUIRE(run("rectify " + s + " --out " + (dir / "r").string() + " -q", dir.path).code == 0);
    std::ofstream(dir / "r/textures/sentinel.txt") << "mine";
    std::ofstream(dir / "r/notes.txt") << "mine too";
    const auto r = run("rectify " + s + " --out " + (dir / "r").string() + " --force -q --json", dir.path);
    REQUIRE(r.code == 0);
    CHECK(nlohmann::json::parse(r.out)["skipped"] == 0);  // done anew
    CHECK(slurp(dir / "r/textures/sentinel.txt") == "mine");
    CHECK(slurp(dir / "r/notes.txt") == "mine too");
    CHECK(lines_of(dir / "r/records.jsonl").size() == 6);
  }
}

TEST_CASE("an output that is or lies inside an input is refused, the input untouched", "[cli][hostile]") {
  btfkit::test::TempDir dir("cli-inside");
  const fs::path s = copy_of_session(dir.path);
  const auto session_before = snapshot(s);
  for (const std::string out : {"truth", ".", "frames/new"}) {
    const auto r = run("rectify " + s.string() + " --out " + (s / out).string() + " --force -q", dir.path);
    CHECK(r.code == 1);
    CHECK_THAT(r.err, Contains("the input " + s.string()) && Contains("never writes into what it reads"));
  }
  CHECK(snapshot(s) == session_before);
  REQUIRE(run("rectify " + s.string() + " --out " + (dir / "r").string() + " -q", dir.path).code == 0);
  const auto set_before = snapshot(dir / "r");
  const auto b = run("build " + (dir / "r").string() + " --out " + (dir / "r/manifest.json").string(), dir.path);
  CHECK(b.code == 1);
  CHECK_THAT(b.err, Contains("lies inside the input"));
  CHECK(snapshot(dir / "r") == set_before);
  std::ofstream(dir / "x.zip") << "a zip";
  const auto z = run("build " + (dir / "x.zip").string() + " --out " + (dir / "x.zip").string(), dir.path);
  CHECK(z.code == 1);
  CHECK_THAT(z.err, Contains("x.zip is the input"));
  CHECK(slurp(dir / "x.zip") == "a zip");
  // Photos: a set may lie below their folder (its listing does not descend), not in it.
  fs::create_directories(dir / "photos");
  fs::copy_file(s / "frames/000000.png", dir / "photos/a.png");
  const auto beside = run("rectify --images " + (dir / "photos").string() + " --board " + (s / "board.json").string() +
                              " --out " + (dir / "photos/").string() + " -q",
                          dir.path);
  CHECK(beside.code == 1);
  CHECK_THAT(beside.err, Contains("is the folder of the photos"));
  CHECK(snapshot(dir / "photos").size() == 1);
  // A capture session is not a rectified set: say what to do.
  const auto c = run("build " + s.string() + " --out " + (dir / "m.btfm").string(), dir.path);
  CHECK(c.code == 1);
  CHECK_THAT(c.err, Contains("is a capture session, not a rectified set: rectify it first"));
}

TEST_CASE("a rectified set cut short: info says so, build refuses it unless allowed, a re-run completes it", "[cli][hostile]") {
  btfkit::test::TempDir dir("cli-incomplete");
  const std::string s = session().string(), r = (dir / "r").string();
  REQUIRE(run("rectify " + s + " --out " + r + " -q", dir.path).code == 0);
  // As if killed after 3 images, the last record torn half-way: frames are done view by view.
  std::vector<std::string> lines = lines_of(dir / "r/records.jsonl");
  REQUIRE(lines.size() == 6);
  std::sort(lines.begin(), lines.end(), [](const std::string& a, const std::string& b) {
    return nlohmann::json::parse(a)["index"] < nlohmann::json::parse(b)["index"];
  });
  write_lines(dir / "r/records.jsonl", {lines[0], lines[1], lines[2]}, lines[3].substr(0, lines[3].size() / 2));
  const auto torn = run("info " + r, dir.path);
  CHECK(torn.code == 1);
  CHECK_THAT(torn.err, Contains("records.jsonl:4:") && Contains("truncated"));
  write_lines(dir / "r/records.jsonl", {lines[0], lines[1], lines[2]});
  const auto info = run("info " + r, dir.path);
  REQUIRE(info.code == 0);
  CHECK_THAT(info.out, Contains("INCOMPLETE 3 of the source's 6 images were never rectified (views 1 and 2; lights 0 and 1)"));
  const auto build = run("build " + r + " --out " + (dir / "m.btfm").string(), dir.path);
  CHECK(build.code == 1);
  CHECK_THAT(build.err, Contains("incomplete: 3 of the source's 6 images were never rectified") && Contains("--allow-incomplete"));
  CHECK_FALSE(fs::exists(dir / "m.btfm"));
  const auto allowed = run("build " + r + " --out " + (dir / "m.btfm").string() + " --allow-incomplete --json", dir.path);
  REQUIRE(allowed.code == 0);
  CHECK(nlohmann::json::parse(allowed.out)["unrectified_images"] == 3);
  // The torn line again: the re-run cuts it off and does that image (and the others) again.
  write_lines(dir / "r/records.jsonl", {lines[0], lines[1], lines[2]}, lines[3].substr(0, lines[3].size() / 2));
  const auto rerun = run("rectify " + s + " --out " + r + " -q --json", dir.path);
  REQUIRE(rerun.code == 0);
  const auto j = nlohmann::json::parse(rerun.out);
  CHECK(j["skipped"] == 3);
  CHECK(j["accepted"] == 6);
  CHECK_THAT(run("info " + r, dir.path).out, !Contains("INCOMPLETE"));
}

TEST_CASE("a re-run may name the session another way: ./s, s/ and s are one source", "[cli][hostile]") {
  btfkit::test::TempDir dir("cli-same-source");
  copy_of_session(dir.path);
  const auto r = run_script("cd " + dir.path.string() + " && btfkit rectify s --out r -q >/dev/null && "
                            "btfkit rectify ./s --out r -q >/dev/null && btfkit rectify s/ --out r -q --json",
                            dir.path);
  REQUIRE(r.code == 0);
  CHECK(nlohmann::json::parse(r.out)["skipped"] == 6);
}

TEST_CASE("journal and record values that would wrap or mislead are refused, naming the line", "[cli][hostile]") {
  btfkit::test::TempDir dir("cli-journal");
  const fs::path s = copy_of_session(dir.path);
  const std::vector<std::string> journal = lines_of(s / "journal.jsonl");
  auto with_first = [&](const std::function<void(nlohmann::json&)>& edit) {
    auto j = nlohmann::json::parse(journal[0]);
    edit(j);
    std::vector<std::string> lines = journal;
    lines[0] = j.dump();
    write_lines(s / "journal.jsonl", lines);
    return run("info " + s.string(), dir.path);
  };
  const std::vector<std::pair<std::function<void(nlohmann::json&)>, std::string>> cases = {
      {[](auto& j) { j["view"] = 4294967296; }, "field 'view' must be a whole number from 0 to 65535"},
      {[](auto& j) { j["view"] = 0.7; }, "field 'view' must be a whole number"},
      {[](auto& j) { j["light"] = true; }, "field 'light'"},
      {[](auto& j) { j["frame"] = -3; }, "field 'frame' must be a whole number"},
      {[](auto& j) { j["exposure_us"] = -5; }, "'exposure_us' must be 0 or more"},
      {[](auto& j) { j["view_dir"] = {0, 0, 0}; }, "'view_dir' is not a unit vector"},
      {[](auto& j) { j["light_dir"] = {0, 0, 2}; }, "'light_dir' is not a unit vector"},
      {[](auto& j) { j["view_dir"] = {0, 0.6, -0.8}; }, "'view_dir' points below the sample's surface"},
      {[](auto& j) { j["sha256"] = std::string(64, 'g'); }, "'sha256' must be 64 lowercase hex digits"},
  };
  for (const auto& [edit, message] : cases) {
    const auto r = with_first(edit);
    CHECK(r.code == 1);
    CHECK_THAT(r.err, Contains("journal.jsonl:1:") && Contains(message));
  }
  write_lines(s / "journal.jsonl", journal);
  // A frame that is a link to a file outside the session, with the same bytes and so the same checksum.
  const std::string frame = nlohmann::json::parse(journal[0])["file"];
  fs::copy_file(s / frame, dir / "outside.png");
  fs::remove(s / frame);
  fs::create_symlink(dir / "outside.png", s / frame);
  const auto link = run("info " + s.string() + " --verify", dir.path);
  CHECK(link.code == 1);
  CHECK_THAT(link.err, Contains(frame) && Contains("leads outside the session"));
}

TEST_CASE("records.jsonl paths must stay inside the set", "[cli][hostile]") {
  btfkit::test::TempDir dir("cli-record-paths");
  REQUIRE(run("rectify " + session().string() + " --out " + (dir / "r").string() + " -q", dir.path).code == 0);
  const std::vector<std::string> records = lines_of(dir / "r/records.jsonl");
  for (const std::string bad : {"/etc/passwd", "../../outside.exr", "textures/../../x.exr"}) {
    auto j = nlohmann::json::parse(records[0]);
    j["texture"] = bad;
    std::vector<std::string> lines = records;
    lines[0] = j.dump();
    write_lines(dir / "r/records.jsonl", lines);
    const auto r = run("info " + (dir / "r").string(), dir.path);
    CHECK(r.code == 1);
    CHECK_THAT(r.err, Contains("records.jsonl:1:") && Contains("must be a relative path inside the set"));
  }
}

TEST_CASE("sim config errors name the file and the field, without the JSON library's codes", "[cli][hostile]") {
  btfkit::test::TempDir dir("cli-sim-config");
  std::ofstream(dir / "c.json") << R"({"views": {"count": "many"}})";
  const auto r = run("sim --config " + (dir / "c.json").string() + " --out " + (dir / "s").string() + " -q", dir.path);
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Contains("c.json: sim config: field 'views.count': type must be number, but is string") &&
                        !Contains("json.exception"));
  CHECK_FALSE(fs::exists(dir / "s"));
}

TEST_CASE("synth writes .exr as 32-bit float, as its help says", "[cli][hostile]") {
  btfkit::test::TempDir dir("cli-synth-float");
  const std::string s = session().string();
  REQUIRE(run("rectify " + s + " --out " + (dir / "r").string() + " -q", dir.path).code == 0);
  REQUIRE(run("build " + (dir / "r").string() + " --out " + (dir / "m.btfm").string() + " --ranks 0,2,2", dir.path).code == 0);
  REQUIRE(run("synth " + (dir / "m.btfm").string() + " --view 20,30 --light 30,40 --out " + (dir / "a.exr").string(), dir.path).code == 0);
  // The EXR header's channel list: name, then the pixel type (0 uint, 1 half, 2 float) as int32.
  const std::string exr = slurp(dir / "a.exr");
  const size_t list = exr.find(std::string("channels\0chlist\0", 16));
  REQUIRE(list != std::string::npos);
  const size_t first = list + 16 + 4;  // past the attribute's size
  const size_t type_at = exr.find('\0', first) + 1;
  CHECK(std::uint8_t(exr[type_at]) == 2);
}
