// A turntable session as a new user runs it: every rectified record's light and view directions
// are the truth's in the sample frame (they turn with the sample); build refuses the partly
// sampled grid unless told how to fill it, and the model's lights are an LED per angle, never the
// first image's direction reused for every angle.
#include <cmath>
#include <cstdint>
#include <fstream>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "support/run_btfkit.hpp"
#include "support/temp_dir.hpp"

using Catch::Matchers::Contains;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

using Result = btfkit::test::CommandResult;
constexpr auto run = btfkit::test::run_btfkit;

// A camera and an LED on the axis (theta 0), two cameras and six LEDs off it, turned by 0 and 90
// degrees; the rig built exactly as drawn (no pose jitter), so nominal directions are the truth.
const char* kRig = R"({"camera": {"width": 480, "height": 360, "supersampling": 2, "pose_jitter_mm": 0, "pose_jitter_deg": 0},
  "views": {"rings": [{"theta_deg": 0, "count": 1, "phi_offset_deg": 0}, {"theta_deg": 45, "count": 2, "phi_offset_deg": 0}]},
  "lights": {"rings": [{"theta_deg": 0, "count": 1, "phi_offset_deg": 0}, {"theta_deg": 35, "count": 3, "phi_offset_deg": 20},
                       {"theta_deg": 60, "count": 3, "phi_offset_deg": 50}]},
  "turntable_deg": [0, 90], "truth": {"texels_per_mm": 1, "supersampling": 2}})";

std::vector<json> read_jsonl(const fs::path& p) {
  std::vector<json> out;
  std::ifstream in(p);
  for (std::string line; std::getline(in, line);) out.push_back(json::parse(line));
  return out;
}

double angle_deg(const json& a, const json& b) {
  double dot = 0, na = 0, nb = 0;
  for (int k = 0; k < 3; ++k) dot += a[k].get<double>() * b[k].get<double>(), na += std::pow(a[k].get<double>(), 2),
                             nb += std::pow(b[k].get<double>(), 2);
  return std::acos(std::clamp(dot / std::sqrt(na * nb), -1.0, 1.0)) * 180 / M_PI;
}

// The JSON header of a .btfm model file (docs/formats.md).
json model_header(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  char magic[8];
  std::uint64_t n = 0;
  in.read(magic, 8);
  in.read(reinterpret_cast<char*>(&n), 8);
  std::string text(n, '\0');
  in.read(text.data(), std::streamsize(n));
  return json::parse(text);
}

}  // namespace

TEST_CASE("a turntable session: directions in the sample frame per frame, and a model that knows its lights turned",
          "[cli][turntable]") {
  btfkit::test::TempDir dir("cli-turntable");
  std::ofstream(dir.path / "rig.json") << kRig;
  const fs::path s = dir.path / "s", r = dir.path / "r";
  REQUIRE(run("sim --config " + (dir.path / "rig.json").string() + " --out " + s.string() + " -q", dir.path).code == 0);
  REQUIRE(run("rectify " + s.string() + " --out " + r.string() + " -q", dir.path).code == 0);

  std::map<long, json> truth;
  for (auto& t : read_jsonl(s / "truth" / "frames.jsonl")) truth[t["frame"].get<long>()] = t;
  const std::vector<json> records = read_jsonl(r / "records.jsonl");
  REQUIRE(records.size() == 2 * 3 * 7);
  double worst_measured = 0;
  for (const auto& rec : records) {
    INFO(rec["source"]);
    REQUIRE(rec["verdict"] == "accepted");
    const json& t = truth.at(rec["index"].get<long>());
    CHECK(angle_deg(rec["light_dir"], t["light_dir"]) < 1e-6);
    CHECK(angle_deg(rec["view_dir_nominal"], t["view_dir"]) < 1e-6);
    worst_measured = std::max(worst_measured, angle_deg(rec["view_dir"], t["view_dir"]));
  }
  CHECK(worst_measured < 0.2);

  // The whole set: half its cells have no image, and build says so, and what to do.
  const Result refused = run("build " + r.string() + " --out " + (dir.path / "m.btfm").string(), dir.path);
  CHECK(refused.code != 0);
  CHECK_THAT(refused.err, Contains("a turntable session") && Contains("--turntable-angle"));
  CHECK_FALSE(fs::exists(dir.path / "m.btfm"));

  // Filled by the means, knowingly: 13 lights (7 LEDs at 2 angles, the one on the axis shared) x 5
  // views (the axis camera shared), and every frame's true light direction is one of the model's.
  REQUIRE(run("build " + r.string() + " --out " + (dir.path / "m.btfm").string() + " --fill mean", dir.path).code == 0);
  const json h = model_header(dir.path / "m.btfm");
  REQUIRE(h["light_dirs"].size() == 13);
  REQUIRE(h["view_dirs"].size() == 5);
  for (const auto& [frame, t] : truth) {
    double nearest = 180;
    for (const auto& d : h["light_dirs"]) nearest = std::min(nearest, angle_deg(d, t["light_dir"]));
    CHECK(nearest < 1e-6);
  }
  CHECK(h["metadata"]["turntable"] == true);
  // Each light's position too (sample frame), the same order: its direction from the sample centre.
  REQUIRE(h["metadata"]["light_positions_mm"].size() == 13);
  for (size_t k = 0; k < 13; ++k) CHECK(angle_deg(h["metadata"]["light_positions_mm"][k], h["light_dirs"][k]) < 1e-6);
  CHECK(h["metadata"]["repeated_images"] == 1);  // the axis LED seen by the axis camera, at both angles

  // One angle alone: a full grid of its 7 lights and 3 views, their directions those of that angle.
  REQUIRE(run("build " + r.string() + " --out " + (dir.path / "a.btfm").string() + " --turntable-angle 90", dir.path).code == 0);
  const json a = model_header(dir.path / "a.btfm");
  REQUIRE(a["light_dirs"].size() == 7);
  for (const auto& [frame, t] : truth) {
    if (t["light_dir"].is_null()) continue;
    const auto index = frame;  // clang 14 cannot capture a structured binding
    const auto& rec = *std::find_if(records.begin(), records.end(), [&](const json& x) { return x["index"] == index; });
    if (rec["turntable_deg"] != 90.0) continue;
    double nearest = 180;
    for (const auto& d : a["light_dirs"]) nearest = std::min(nearest, angle_deg(d, t["light_dir"]));
    CHECK(nearest < 1e-6);
  }
}
