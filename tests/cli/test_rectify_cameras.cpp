// btfkit rectify, build and eval with one lens model per camera and a measured pose per photo, as
// a user meets them: the set names every camera and each record its camera, a direction off the
// rig file is flagged, the model built from measured directions predicts a second capture better
// than one built from the nominal directions, and sets written before all this still read.
#include <cmath>
#include <fstream>

#include <Eigen/Geometry>
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "support/run_btfkit.hpp"
#include "support/temp_dir.hpp"

using Catch::Matchers::Contains;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

using Result = btfkit::test::CommandResult;
Result run(const std::string& args, const fs::path& scratch) { return btfkit::test::run_btfkit(args, scratch); }

std::vector<json> read_jsonl(const fs::path& p) {
  std::vector<json> out;
  std::ifstream in(p);
  for (std::string line; std::getline(in, line);) out.push_back(json::parse(line));
  return out;
}

// A session's journal or truth records by frame index (the files are in the order written).
std::map<long, json> by_frame(const fs::path& p) {
  std::map<long, json> out;
  for (auto& j : read_jsonl(p)) out[j["frame"].get<long>()] = j;
  return out;
}

Eigen::Vector3d vec(const json& j) { return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()}; }

double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) * 180 / M_PI;
}

// Two cameras that differ (1% focal length, 5 px principal point, 0.03 in k1, 1 sigma), one LED.
const char* kTwoCameras = R"({"camera": {"width": 640, "height": 480, "supersampling": 2,
  "variation": {"focal_fraction": 0.01, "principal_px": 5, "k1": 0.03}},
  "views": {"rings": [{"theta_deg": 20, "count": 1, "phi_offset_deg": 30}, {"theta_deg": 45, "count": 1, "phi_offset_deg": 200}]},
  "lights": {"rings": [{"theta_deg": 30, "count": 1, "phi_offset_deg": 40}]}, "truth": {"texels_per_mm": 1, "supersampling": 2}})";

// The session of kTwoCameras, made once for the cases below.
fs::path two_camera_session() {
  static btfkit::test::TempDir data("cli-cameras-data");
  static const bool made = [] {
    std::ofstream(data.path / "c.json") << kTwoCameras;
    return run("sim --config " + (data.path / "c.json").string() + " --out " + (data.path / "s").string() + " -q", data.path).code == 0;
  }();
  REQUIRE(made);
  return data.path / "s";
}

}  // namespace

TEST_CASE("btfkit rectify: each frame with its own camera's model, --camera for one shared model", "[cli][rectify][cameras]") {
  btfkit::test::TempDir dir("cli-cameras");
  const fs::path s = two_camera_session(), own = dir.path / "own", shared = dir.path / "shared";
  const json session = json::parse(btfkit::test::slurp(s / "session.json"));
  const std::map<long, json> journal = by_frame(s / "journal.jsonl");
  const std::map<long, json> truth = by_frame(s / "truth" / "frames.jsonl");

  const Result r = run("rectify " + s.string() + " --out " + own.string() + " -q", dir.path);
  REQUIRE(r.code == 0);
  CHECK_THAT(r.out, Contains("view dirs       measured for 2 of 2 images") && Contains("vs ground truth view direction error"));
  const json manifest = json::parse(btfkit::test::slurp(own / "manifest.json"));
  CHECK(manifest["version"] == 2);
  CHECK(manifest["camera_source"] == "session");
  REQUIRE(manifest["cameras"].size() == 2);
  for (const auto& c : session["cameras"]) CHECK(manifest["cameras"][c["id"].get<std::string>()] == c["model"]);
  CHECK(manifest["cameras"]["cam0"]["fx"] != manifest["cameras"]["cam1"]["fx"]);
  std::map<long, double> own_error;
  for (const auto& rec : read_jsonl(own / "records.jsonl")) {
    const long i = rec["index"];
    INFO("frame " << i);
    CHECK(rec["camera"] == journal.at(i)["camera"]);
    REQUIRE(rec["pose"].is_object());
    CHECK(rec["view_dir_source"] == "measured");
    CHECK(rec["view_dir_nominal"] == journal.at(i)["view_dir"]);
    // view_dir is where the measured pose puts the camera: within 0.05 degrees of the truth.
    CHECK(angle_deg(vec(rec["view_dir"]), vec(truth.at(i)["view_dir"])) < 0.05);
    CHECK(rec["truth"]["view_dir_error_deg"].get<double>() < 0.05);
    CHECK(rec["view_deviation_deg"].get<double>() ==
          Approx(angle_deg(vec(rec["view_dir"]), vec(rec["view_dir_nominal"]))).margin(1e-9));
    own_error[i] = rec["truth"]["view_dir_error_deg"];
  }
  const Result info = run("info " + own.string(), dir.path);
  CHECK_THAT(info.out, Contains("cameras    2 (cam0, cam1): each its own model, from the session") &&
                           Contains("view dirs  measured for 2 of 2 accepted"));

  // One model (camera 0's) for both: the old behaviour, for comparison.
  std::ofstream(dir.path / "cam0.json") << session["cameras"][0]["model"].dump();
  const Result rs = run("rectify " + s.string() + " --out " + shared.string() + " --camera " +
                        (dir.path / "cam0.json").string() + " -q --json", dir.path);
  REQUIRE(rs.code == 0);
  const json m2 = json::parse(btfkit::test::slurp(shared / "manifest.json"));
  CHECK(m2["camera_source"] == "file");
  CHECK(m2["cameras"]["cam1"] == session["cameras"][0]["model"]);
  const json listed = json::parse(rs.out);  // named: a range-for over a temporary's element dangles
  REQUIRE(listed["images"].size() == 2);
  for (const auto& img : listed["images"]) {
    CHECK(img["camera"] == journal.at(img["index"].get<long>())["camera"]);  // still the camera that took it
    if (img["camera"] == "cam1")  // the wrong lens: its direction is measured visibly worse
      CHECK(img["truth"]["view_dir_error_deg"].get<double>() > 3 * own_error.at(img["index"]) + 0.02);
  }
}

TEST_CASE("btfkit rectify flags a photo whose nominal view direction is off (a wrong rig file), never rejects it",
          "[cli][rectify][cameras]") {
  btfkit::test::TempDir dir("cli-cameras-flag");
  const fs::path s = dir.path / "s";
  fs::copy(two_camera_session(), s, fs::copy_options::recursive);
  // The rig file says frame 1's camera is 3 degrees from where it is.
  std::vector<json> journal = read_jsonl(s / "journal.jsonl");
  for (auto& rec : journal) {
    if (rec["frame"] != 1) continue;
    const Eigen::Vector3d d = vec(rec["view_dir"]);
    const Eigen::Vector3d off = Eigen::AngleAxisd(3 * M_PI / 180, d.cross(Eigen::Vector3d::UnitZ()).normalized()) * d;
    rec["view_dir"] = {off.x(), off.y(), off.z()};
  }
  {
    std::ofstream out(s / "journal.jsonl", std::ios::trunc);
    for (const auto& j : journal) out << j.dump() << "\n";
  }
  const Result r = run("rectify " + s.string() + " --out " + (dir.path / "r").string() + " -q", dir.path);
  REQUIRE(r.code == 0);
  CHECK_THAT(r.out, Contains("2 accepted") && Contains("view off        frames/000001.png (camera cam1): measured direction ") &&
                        Contains("a camera that was bumped, or a wrong rig file?"));
  CHECK_THAT(r.out, !Contains("frames/000000.png (camera cam0): measured"));
  const Result j = run("rectify " + s.string() + " --out " + (dir.path / "r").string() + " -q --json", dir.path);
  const json summary = json::parse(j.out);
  CHECK(summary["view_directions"]["flagged"] == 1);
  CHECK(summary["view_directions"]["flagged_images"] == json::array({1}));
  CHECK(summary["images"][1]["view_deviation_flagged"] == true);
  // 3 degrees, give or take the rig's own jitter (about 0.1 degrees here).
  CHECK(summary["images"][1]["view_deviation_deg"].get<double>() == Approx(3).margin(0.2));
  const Result loose = run("rectify " + s.string() + " --out " + (dir.path / "r").string() + " -q --json --max-view-deviation 5", dir.path);
  CHECK(json::parse(loose.out)["view_directions"]["flagged"] == 0);
}

TEST_CASE("btfkit build: measured view directions predict a second capture better than nominal ones", "[cli][model][cameras][heavy]") {
  // A rig whose cameras sit about 8 mm (1 degree) off their nominal places; 24 views on two rings
  // (10 degrees apart, 15-26 degrees around), one LED; a second capture (another seed: the rig
  // set up again) at 8 views between the rings. docs/model.md has the figures.
  btfkit::test::TempDir dir("cli-directions");
  const std::string rig = R"("material": "pebbles", "camera": {"width": 640, "height": 480, "supersampling": 1,
    "pose_jitter_mm": 8, "pose_jitter_deg": 0.3}, "lights": {"rings": [{"theta_deg": 35, "count": 1, "phi_offset_deg": 40}]},
    "truth": {"texels_per_mm": 1, "supersampling": 2}, "shadow_spacing_mm": 0.2)";
  std::ofstream(dir.path / "train.json") << "{" << rig << R"(, "seed": 1, "views": {"rings": [{"theta_deg": 30, "count": 12},
    {"theta_deg": 40, "count": 12, "phi_offset_deg": 15}]}})";
  std::ofstream(dir.path / "novel.json") << "{" << rig << R"(, "seed": 101, "views": {"rings": [{"theta_deg": 35, "count": 8, "phi_offset_deg": 7}]}})";
  const std::string s = (dir.path / "s").string(), ns = (dir.path / "ns").string(), r = (dir.path / "r").string(),
                    nr = (dir.path / "nr").string();
  for (const auto& [config, session, set] : {std::tuple{"train.json", s, r}, {"novel.json", ns, nr}}) {
    REQUIRE(run("sim --config " + (dir.path / config).string() + " --out " + session + " -q", dir.path).code == 0);
    REQUIRE(run("rectify " + session + " --out " + set + " --texels-per-mm 1 -q", dir.path).code == 0);
  }
  std::map<std::string, double> rmse;
  for (const std::string d : {"measured", "nominal"}) {
    const std::string m = (dir.path / (d + ".btfm")).string();
    const Result b = run("build " + r + " --out " + m + " --directions " + d + " --json", dir.path);
    REQUIRE(b.code == 0);
    const json bj = json::parse(b.out)["view_directions"];
    CHECK(bj["source"] == d);
    CHECK(bj["without_pose"] == 0);
    CHECK(bj["max_spread_deg"].get<double>() < 1e-6);  // one photo per view
    const Result e = run("eval " + m + " " + r + " --holdout 0 --novel " + nr + " --directions " + d + " --json", dir.path);
    REQUIRE(e.code == 0);
    rmse[d] = json::parse(e.out)["novel_directions"]["rmse"];
  }
  INFO("new directions RMSE: measured " << rmse["measured"] << ", nominal " << rmse["nominal"]);
  CHECK(rmse["measured"] < 0.97 * rmse["nominal"]);
  const Result text = run("build " + r + " --out " + (dir.path / "t.btfm").string(), dir.path);
  CHECK_THAT(text.out, Contains("views      measured directions: per view, the mean over its images; spread max"));
}

TEST_CASE("a rectified set of the earlier format (one \"camera\") still reads, builds and evaluates", "[cli][model][cameras]") {
  btfkit::test::TempDir dir("cli-old-set");
  const fs::path s = two_camera_session(), now = dir.path / "now", old = dir.path / "old";
  REQUIRE(run("rectify " + s.string() + " --out " + now.string() + " --texels-per-mm 1 -q", dir.path).code == 0);
  // The same set as btfkit wrote it before (manifest version 1, records with the nominal view_dir).
  fs::copy(now, old, fs::copy_options::recursive);
  json manifest = json::parse(btfkit::test::slurp(now / "manifest.json"));
  manifest["version"] = 1;
  manifest["camera"] = manifest["cameras"]["cam0"];
  manifest.erase("cameras");
  manifest.erase("camera_source");
  std::ofstream(old / "manifest.json", std::ios::trunc) << manifest.dump(2);
  {
    std::ofstream out(old / "records.jsonl", std::ios::trunc);
    for (json rec : read_jsonl(now / "records.jsonl")) {
      rec["view_dir"] = rec["view_dir_nominal"];
      for (const char* k : {"camera", "pose", "pose_rms_px", "view_dir_source", "view_dir_nominal", "view_deviation_deg"}) rec.erase(k);
      rec["truth"].erase("view_dir_error_deg");
      rec["truth"].erase("view_dir_nominal_error_deg");
      rec["truth"].erase("camera_centre_error_mm");
      out << rec.dump() << "\n";
    }
  }
  const Result info = run("info " + old.string(), dir.path);
  REQUIRE(info.code == 0);
  CHECK_THAT(info.out, Contains("cameras    1 (camera): one model for all") && Contains("view dirs  nominal only"));
  // Built as before: measured asked, none there: the nominal directions, with a note.
  const Result b_old = run("build " + old.string() + " --out " + (dir.path / "old.btfm").string(), dir.path);
  REQUIRE(b_old.code == 0);
  CHECK_THAT(b_old.out, Contains("2 of 2 images have no measured pose") && Contains("2 view(s) use their nominal direction"));
  const Result j_old = run("build " + old.string() + " --out " + (dir.path / "old.btfm").string() + " --json", dir.path);
  const Result j_nominal = run("build " + now.string() + " --out " + (dir.path / "nominal.btfm").string() + " --directions nominal --json", dir.path);
  const Result j_measured = run("build " + now.string() + " --out " + (dir.path / "measured.btfm").string() + " --json", dir.path);
  REQUIRE(j_old.code == 0);
  REQUIRE(j_nominal.code == 0);
  REQUIRE(j_measured.code == 0);
  const json a = json::parse(j_old.out), b = json::parse(j_nominal.out), c = json::parse(j_measured.out);
  // --directions nominal reproduces the earlier model: the same directions, the same decomposition.
  CHECK(a["singular_values"] == b["singular_values"]);
  CHECK(a["relative_error"] == b["relative_error"]);
  const std::map<long, json> journal = by_frame(s / "journal.jsonl");  // frame v is view v (one LED)
  for (size_t v = 0; v < 2; ++v) {
    CHECK(a["view_directions"]["views"][v]["dir"] == b["view_directions"]["views"][v]["dir"]);
    CHECK(angle_deg(vec(b["view_directions"]["views"][v]["dir"]), vec(journal.at(long(v))["view_dir"])) < 1e-9);
    CHECK(a["view_directions"]["views"][v]["nominal"] == true);
    // The measured ones differ from them by the rig's jitter.
    CHECK(angle_deg(vec(c["view_directions"]["views"][v]["dir"]), vec(journal.at(long(v))["view_dir"])) > 0.01);
  }
  const Result e = run("eval " + (dir.path / "old.btfm").string() + " " + old.string() + " --holdout 0 --json", dir.path);
  CHECK(e.code == 0);
}
