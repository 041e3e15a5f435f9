// Rectification of simulated captures against their ground truth: the accuracy bounds of
// docs/rectify.md on a small set (1280x960, noise and blur on, views to 65 degrees), and the
// verdicts for damaged input.
#include <algorithm>
#include <fstream>

#include <catch2/catch.hpp>

#include "core/session.hpp"
#include "rectify/batch.hpp"
#include "rectify/truth_check.hpp"
#include "sim/sim_capture.hpp"
#include "support/sim_fixture.hpp"
#include "truth/ground_truth.hpp"

using namespace btfkit;
using namespace btfkit::rectify;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

struct SimSet {
  test::TempDir dir{"rectify-sim"};
  Session session;
  truth::GroundTruth truth;
  SimSet() {
    sim::SimConfig c = test::small_sim_config();
    c.material.name = "coins";
    c.material.spacing_mm = 0.05;
    c.camera.width = 1280;
    c.camera.height = 960;
    c.camera.supersampling = 5;
    c.camera.blur_sigma_px = 0.6;
    c.views.rings = {{0, 1, 0}, {35, 2, 20}, {65, 2, 110}};  // oblique views, off the board's axes
    c.dome.layout = {1, 30, {}};
    c.truth_texels_per_mm = 4;
    sim::run_sim_capture(c, dir.path / "s", {.enabled = false});
    session = read_session(dir.path / "s");
    truth = truth::read_ground_truth(dir.path / "s");
  }
};

const SimSet& sim_set() {
  static const SimSet s;
  return s;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

struct Scores {
  std::vector<double> corners, homography, psnr;
  int accepted = 0;
};

Scores score(const RectifyOptions& o) {
  const SimSet& s = sim_set();
  const CameraModel& cam = s.session.header.cameras[0].model;
  Rectifier r(s.session.board, cam, s.truth.header.texture, o);
  Scores out;
  for (const auto& rec : s.session.frames) {
    const RectifiedImage res = r.rectify(load_image(s.session.dir / rec.file));
    out.accepted += res.quality.accepted;
    const truth::FrameTruth& t = s.truth.frame(rec.frame);
    const Image ideal = load_image(s.truth.dir / t.texture_file);
    const TruthErrors e = compare_with_truth(res, t, cam, s.session.board.sample, &ideal);
    out.corners.insert(out.corners.end(), e.corner_errors_px.begin(), e.corner_errors_px.end());
    out.homography.push_back(e.homography_px);
    if (!res.texture.empty()) out.psnr.push_back(e.texture_psnr_db);
  }
  return out;
}

// Paints a grey rectangle over the image of a board region (an occluder in front of the board).
void occlude(Image& img, const truth::FrameTruth& t, const CameraModel& cam, const BoardTag& tag, double fraction) {
  Eigen::Vector2d lo(1e9, 1e9), hi(-1e9, -1e9);
  for (const auto& c : tag.corners_mm) {
    const Eigen::Vector2d p = project_board_point(t.homography, &cam, c);
    lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  }
  hi.x() = lo.x() + fraction * (hi.x() - lo.x()) + 4;
  lo.array() -= 4;
  for (int y = std::max(0, int(lo.y())); y < std::min(img.height, int(hi.y()) + 4); ++y)
    for (int x = std::max(0, int(lo.x())); x < std::min(img.width, int(hi.x())); ++x)
      for (int ch = 0; ch < img.channels; ++ch) img.at(x, y, ch) = 0.2f;
}

}  // namespace

TEST_CASE("rectification meets its accuracy bounds against ground truth", "[rectify][truth][heavy]") {
  RectifyOptions btfkit_default;
  const Scores ours = score(btfkit_default);
  RectifyOptions dlt_only = btfkit_default;
  dlt_only.refine_homography = false;
  const Scores dlt = score(dlt_only);
  RectifyOptions baseline;  // what a user would script: decimate 1 corners, a plain DLT
  baseline.detector.decimate = 1;
  baseline.refine_corners = false;
  baseline.refine_homography = false;
  baseline.max_rms_px = 10;
  const Scores base = score(baseline);

  INFO("btfkit: corner median " << median(ours.corners) << " px, homography median " << median(ours.homography)
       << " px; DLT only: " << median(dlt.homography) << " px; baseline: corner " << median(base.corners)
       << " px, homography " << median(base.homography) << " px");
  CHECK(ours.accepted == int(sim_set().session.frames.size()));
  CHECK(median(ours.corners) <= 0.03);
  CHECK(median(ours.homography) <= 0.01);
  CHECK(median(ours.homography) <= median(base.homography));
  CHECK(median(ours.corners) < median(base.corners));
  // The refinement is not worse than the DLT it starts from (it wins under strong distortion
  // and outliers: test_homography.cpp).
  CHECK(median(ours.homography) <= median(dlt.homography) + 1e-3);
  // Textures: the rectification adds nothing measurable to what resampling and noise leave.
  const SimSet& s = sim_set();
  const CameraModel& cam = s.session.header.cameras[0].model;
  std::vector<double> floor_psnr;
  for (const auto& rec : s.session.frames) {
    const truth::FrameTruth& t = s.truth.frame(rec.frame);
    const WarpResult w = warp_to_texture(load_image(s.session.dir / rec.file), t.homography, &cam, s.truth.header.texture);
    RectifiedImage perfect;
    perfect.homography = t.homography;
    perfect.texture = w.texture;
    perfect.mask = w.mask;
    const Image ideal = load_image(s.truth.dir / t.texture_file);
    floor_psnr.push_back(compare_with_truth(perfect, t, cam, s.session.board.sample, &ideal).texture_psnr_db);
  }
  INFO("texture PSNR median " << median(ours.psnr) << " dB; with the true homography " << median(floor_psnr) << " dB");
  CHECK(median(ours.psnr) > median(floor_psnr) - 0.1);
}

TEST_CASE("a mis-identified tag is dropped and named, and the result stays accurate", "[rectify][robust]") {
  const SimSet& s = sim_set();
  Board board = s.session.board;
  for (auto& c : board.tags[5].corners_mm) c += Eigen::Vector2d(0, 150);  // the board file lies about tag 5
  const CameraModel& cam = s.session.header.cameras[0].model;
  Rectifier r(board, cam, s.truth.header.texture, {});
  const auto& rec = s.session.frames[1];
  const RectifiedImage res = r.rectify(load_image(s.session.dir / rec.file));
  REQUIRE(res.quality.accepted);
  const auto it = std::find_if(res.quality.rejected_tags.begin(), res.quality.rejected_tags.end(),
                               [&](const TagNote& n) { return n.id == board.tags[5].id; });
  REQUIRE(it != res.quality.rejected_tags.end());
  CHECK_THAT(it->why, Contains("disagrees"));
  CHECK(homography_error_px(res.homography, s.truth.frame(rec.frame).homography, board.sample) < 0.02);
}

TEST_CASE("partly occluded tags: accepted, still accurate", "[rectify][robust]") {
  const SimSet& s = sim_set();
  const CameraModel& cam = s.session.header.cameras[0].model;
  const auto& rec = s.session.frames[2];
  const truth::FrameTruth& t = s.truth.frame(rec.frame);
  Image img = load_image(s.session.dir / rec.file);
  for (int i = 0; i < 4; ++i) occlude(img, t, cam, s.session.board.tags[size_t(i)], 0.5);
  Rectifier r(s.session.board, cam, s.truth.header.texture, {});
  const RectifiedImage res = r.rectify(img);
  INFO(res.quality.reason);
  REQUIRE(res.quality.accepted);
  CHECK(res.quality.tags_used >= 12);
  CHECK(res.quality.tags_used < 16);
  CHECK(homography_error_px(res.homography, t.homography, s.session.board.sample) < 0.02);
}

TEST_CASE("fewer usable tags than the minimum: rejected, with the reason", "[rectify][robust]") {
  const SimSet& s = sim_set();
  const CameraModel& cam = s.session.header.cameras[0].model;
  const auto& rec = s.session.frames[0];
  const truth::FrameTruth& t = s.truth.frame(rec.frame);
  Image img = load_image(s.session.dir / rec.file);
  for (size_t i = 3; i < s.session.board.tags.size(); ++i) occlude(img, t, cam, s.session.board.tags[i], 1.0);
  Rectifier r(s.session.board, cam, s.truth.header.texture, {});
  const RectifiedImage res = r.rectify(img);
  CHECK_FALSE(res.quality.accepted);
  CHECK_THAT(res.quality.reason, Contains("only 3 usable tags of 16 (minimum 4)"));
  CHECK(res.texture.empty());
}

TEST_CASE("batch over a folder: a corrupt file is rejected, the rest go on, a re-run skips", "[rectify][batch]") {
  const SimSet& s = sim_set();
  test::TempDir dir("rectify-batch");
  fs::create_directories(dir.path / "photos");
  fs::copy_file(s.session.dir / s.session.frames[0].file, dir.path / "photos" / "a.png");
  fs::copy_file(s.session.dir / s.session.frames[1].file, dir.path / "photos" / "b.png");
  std::ofstream(dir.path / "photos" / "c.png") << "not a png at all";
  RectifiedSetHeader h;
  h.source_kind = "images";
  h.source = (dir.path / "photos").string();
  h.board = s.session.board;
  h.texture = s.truth.header.texture;
  h.cameras["camera"] = s.session.header.cameras[0].model;
  const auto inputs = inputs_from_images((dir.path / "photos").string());
  REQUIRE(inputs.size() == 3);
  BatchOptions b;
  b.progress.enabled = false;
  const BatchSummary first = rectify_batch(inputs, h, dir.path / "out", {}, b);
  CHECK(first.accepted == 2);
  CHECK(first.rejected == 1);
  REQUIRE(first.records.size() == 3);
  CHECK_THAT(first.records[2].reason, Contains("cannot read image") && Contains("c.png"));
  const RectifiedSet set = read_rectified_set(dir.path / "out");
  CHECK(set.records.size() == 3);
  for (const auto& r : set.records)
    if (r.accepted) {
      CHECK(fs::exists(dir.path / "out" / r.texture));
      const Image mask = load_image(dir.path / "out" / r.mask);
      CHECK(mask.width == h.texture.width());
    }
  const BatchSummary again = rectify_batch(inputs, h, dir.path / "out", {}, b);
  CHECK(again.skipped == 3);
  CHECK(again.accepted == 2);
  CHECK(read_rectified_set(dir.path / "out").records.size() == 3);
  // Other settings into the same directory: refused, nothing changed.
  RectifiedSetHeader other = h;
  other.texture.texels_per_mm = 2;
  CHECK_THROWS_WITH(rectify_batch(inputs, other, dir.path / "out", {}, b), Contains("other settings"));
  CHECK(read_rectified_set(dir.path / "out").header.texture.texels_per_mm == h.texture.texels_per_mm);
  // --force starts anew.
  b.force = true;
  CHECK(rectify_batch(inputs, other, dir.path / "out", {}, b).skipped == 0);
}
