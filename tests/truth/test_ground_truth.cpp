// The simulator's ground truth beside a session (truth/ground_truth): what TruthWriter writes is
// what read_ground_truth reads back, field by field and texel by texel; a resumed writer keeps
// the header and cuts a truncated last record; bad files are errors naming the file and line.
#include <fstream>

#include <catch2/catch.hpp>

#include "core/error.hpp"
#include "core/image.hpp"
#include "support/temp_dir.hpp"
#include "truth/ground_truth.hpp"

using namespace btfkit;
using Catch::Matchers::Contains;

namespace {

truth::TruthHeader header(const std::string& material) {
  truth::TruthHeader h;
  h.texture.rect = {-10, -8, 10, 8};
  h.texture.texels_per_mm = 2;
  h.camera.width = 640;
  h.camera.height = 480;
  h.camera.fx = h.camera.fy = 900;
  h.camera.cx = 319.5;
  h.camera.cy = 239.5;
  h.camera.distortion.k1 = -0.1;
  h.cameras["left"] = h.camera;
  h.cameras["left"].fx = 905;
  h.material = material;
  h.extra = {{"noise", 0.01}};
  return h;
}

truth::FrameTruth frame(long index) {
  truth::FrameTruth t;
  t.frame = index;
  t.homography << 30.5, 0.25, 320, -0.5, 31, 240, 1e-4, -2e-4, 1;
  t.pose = CameraPose::look_at({10, -20, 300 + double(index)}, {0, 0, 0}, {0, 1, 0});
  t.light_pos_mm = {100, 50, 400};
  t.light_dir = t.light_pos_mm.normalized();
  t.view_dir = t.pose.centre().normalized();
  t.highlights_px = {Eigen::Vector2d(101.25, 88.5), std::nullopt};
  t.sphere_centres_px = {Eigen::Vector2d(100, 90), Eigen::Vector2d(540.75, 90.125)};
  return t;
}

Image ramp(int w, int h, float offset) {
  Image im(w, h, 3);
  for (size_t i = 0; i < im.pixels.size(); ++i) im.pixels[i] = offset + float(i) / 7.0f;
  return im;
}

void append_line(const std::filesystem::path& file, const std::string& text) {
  std::ofstream(file, std::ios::app) << text;
}

}  // namespace

TEST_CASE("ground truth round trip: header, records and textures read back as written", "[truth]") {
  test::TempDir dir("truth-round-trip");
  const Image ideal = ramp(40, 32, 0.5f), white = ramp(40, 32, 2.0f);
  {
    truth::TruthWriter w(dir.path, header("wool"));
    w.write(frame(0), ideal);
    w.write(frame(7), ideal, &white);
  }
  const truth::GroundTruth g = truth::read_ground_truth(dir.path);
  CHECK(g.dir == dir.path / "truth");
  CHECK(g.header.material == "wool");
  CHECK(g.header.texture.rect.x0 == -10);
  CHECK(g.header.texture.rect.y1 == 8);
  CHECK(g.header.texture.texels_per_mm == 2);
  CHECK(g.header.camera.fx == 900);
  CHECK(g.header.camera.distortion.k1 == -0.1);
  CHECK(g.header.camera_of("left").fx == 905);
  CHECK(g.header.camera_of("right").fx == 900);  // not listed: the shared model
  CHECK(g.header.extra.at("noise") == 0.01);
  REQUIRE(g.frames.size() == 2);

  const truth::FrameTruth want = frame(7), &got = g.frame(7);
  CHECK(got.homography == want.homography);
  CHECK(got.pose.R.isApprox(want.pose.R, 1e-15));
  CHECK(got.pose.t == want.pose.t);
  CHECK(got.light_pos_mm == want.light_pos_mm);
  CHECK(got.light_dir == want.light_dir);
  CHECK(got.view_dir == want.view_dir);
  REQUIRE(got.highlights_px.size() == 2);
  CHECK(*got.highlights_px[0] == Eigen::Vector2d(101.25, 88.5));
  CHECK_FALSE(got.highlights_px[1].has_value());
  CHECK(got.sphere_centres_px[1] == want.sphere_centres_px[1]);
  CHECK(got.texture_file == "textures/000007.exr");
  CHECK(got.white_file == "white/000007.exr");
  CHECK(g.frame(0).white_file.empty());  // written without a white reference
  CHECK(g.frame(0).texture_file == "textures/000000.exr");

  // The textures are float EXR: every value comes back exactly.
  CHECK(load_image(g.dir / got.texture_file).pixels == ideal.pixels);
  CHECK(load_image(g.dir / got.white_file).pixels == white.pixels);
  CHECK_THROWS_WITH(g.frame(3), Contains("ground truth: no record for frame 3"));
}

TEST_CASE("a resumed truth writer keeps the header, drops a cut record, and the last record of a frame wins", "[truth]") {
  test::TempDir dir("truth-resume");
  const Image ideal = ramp(8, 6, 0);
  {
    truth::TruthWriter w(dir.path, header("wool"));
    w.write(frame(0), ideal);
    w.write(frame(1), ideal);
  }
  append_line(dir / "truth/frames.jsonl", R"({"frame": 2, "homogra)");  // a crash mid-record
  CHECK_THROWS_WITH(truth::read_ground_truth(dir.path), Contains("frames.jsonl:3") && Contains("truncated"));
  {
    truth::TruthWriter w(dir.path, header("felt"), /*resume=*/true);
    truth::FrameTruth again = frame(1);
    again.light_pos_mm = {-100, 0, 400};
    w.write(again, ideal);
  }
  const truth::GroundTruth g = truth::read_ground_truth(dir.path);
  CHECK(g.header.material == "wool");  // the resumed session's header, not the new one
  REQUIRE(g.frames.size() == 2);
  CHECK(g.frame(1).light_pos_mm == Eigen::Vector3d(-100, 0, 400));
  CHECK(g.frame(0).light_pos_mm == Eigen::Vector3d(100, 50, 400));
}

TEST_CASE("bad truth files are errors naming the file, the line and the field", "[truth][hostile]") {
  test::TempDir dir("truth-bad");
  {
    truth::TruthWriter w(dir.path, header("wool"));
    w.write(frame(0), ramp(4, 4, 0));
  }
  const auto records = dir / "truth/frames.jsonl";
  SECTION("a record whose highlight is not a point") {
    append_line(records, R"({"frame": 1, "homography": [[1,0,0],[0,1,0],[0,0,1]], "pose": {"R": [[1,0,0],[0,1,0],[0,0,1]], "t": [0,0,300]},)"
                         R"( "light_pos_mm": [0,0,1], "light_dir": [0,0,1], "view_dir": [0,0,1], "texture": "textures/000001.exr",)"
                         R"( "highlights_px": [[1, 2, 3]]})" "\n");
    CHECK_THROWS_WITH(truth::read_ground_truth(dir.path),
                      Contains("frames.jsonl:2") && Contains("'highlights_px': each entry must be [x, y] or null"));
  }
  SECTION("a record without its homography") {
    append_line(records, R"({"frame": 1})" "\n");
    CHECK_THROWS_WITH(truth::read_ground_truth(dir.path), Contains("frames.jsonl:2") && Contains("homography"));
  }
  SECTION("a header of another format") {
    std::ofstream(dir / "truth/truth.json") << R"({"format": "btfkit-session", "version": 1})";
    CHECK_THROWS_WITH(truth::read_ground_truth(dir.path),
                      Contains("truth.json") && Contains("'format' is not \"btfkit-truth\""));
  }
  SECTION("no truth at all") {
    CHECK_THROWS_WITH(truth::read_ground_truth(dir / "elsewhere"), Contains("elsewhere/truth/truth.json"));
  }
}
