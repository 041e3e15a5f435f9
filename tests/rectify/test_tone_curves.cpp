// Rectification of photos whose tone curve is not the one they are decoded with. The simulator's
// camera stores 8-bit frames through a curve of its own (sim/tone_curve.hpp) under an sRGB
// declaration, as camera JPEGs do; rectification decodes them with the right curve or with an
// unknown one, with and without the edge-shift estimate, against the true homographies.
#include <catch2/catch.hpp>

#include <cstdio>
#include <string>
#include <vector>

#include "core/session.hpp"
#include "rectify/rectify_image.hpp"
#include "rectify/truth_check.hpp"
#include "sim/sim_capture.hpp"
#include "support/median.hpp"
#include "support/sim_fixture.hpp"
#include "truth/ground_truth.hpp"

using namespace btfkit;
using namespace btfkit::rectify;

namespace {

// A session of 8-bit frames declared sRGB whose values follow `tone_curve`: noise, 0.6 px of
// blur, the simulator's default lens (k1 -0.05), oblique views off the board's axes.
struct CurvedSet {
  test::TempDir dir{"tone-curve"};
  Session session;
  truth::GroundTruth truth;
  explicit CurvedSet(const std::string& tone_curve) {
    sim::SimConfig c = test::small_sim_config();
    c.camera.width = 960;
    c.camera.height = 720;
    c.camera.supersampling = 5;
    c.camera.blur_sigma_px = 0.6;
    c.sensor.bit_depth = 8;
    c.sensor.transfer = Transfer::SRGB;
    c.sensor.tone_curve = sim::ToneCurve::parse(tone_curve);
    c.views.rings = {{0, 1, 0}, {35, 2, 20}, {60, 2, 110}};
    c.dome.layout = {2, 30, {}};
    c.truth_texels_per_mm = 1;
    sim::run_sim_capture(c, dir.path / "s", {.enabled = false});
    session = read_session(dir.path / "s");
    truth = truth::read_ground_truth(dir.path / "s");
  }
};

struct Result {
  std::vector<double> homography_px, shift_px;
  int accepted = 0;
};

// Every frame decoded with `transfer`, rectified, its homography compared with the truth.
Result rectify_all(const CurvedSet& s, const TransferCurve& transfer, bool estimate_shift) {
  RectifyOptions o;
  o.estimate_edge_shift = estimate_shift;
  const CameraModel& cam = s.session.header.cameras[0].model;
  Rectifier r(s.session.board, cam, s.truth.header.texture, o);
  Result out;
  for (const FrameRecord& f : s.session.frames) {
    const RectifiedImage res = r.measure(load_image(s.session.dir / f.file, {.transfer = transfer}), &cam);
    if (!res.quality.accepted) continue;
    ++out.accepted;
    out.homography_px.push_back(homography_error_px(res.homography, s.truth.frame(f.frame).homography, s.session.board.sample));
    out.shift_px.push_back(res.quality.edge_shift_px);
  }
  return out;
}

void report(const std::string& what, const Result& r) {
  std::printf("tone curves: %-44s homography error median %.4f px, edge shift median %+.4f px\n", what.c_str(),
              test::median(r.homography_px), test::median(r.shift_px));
}

}  // namespace

TEST_CASE("tone curves: decoded with the right curve the homography is within 0.01 px", "[rectify][tone][heavy]") {
  for (const auto& [curve, transfer] : std::vector<std::pair<std::string, std::string>>{
           {"srgb", "auto"}, {"gamma:1.8", "gamma:1.8"}, {"gamma:2.6", "gamma:2.6"}, {"linear", "linear"}}) {
    INFO(curve);
    const CurvedSet s(curve);
    const Result with = rectify_all(s, parse_transfer(transfer), true);
    const Result without = rectify_all(s, parse_transfer(transfer), false);
    report(curve + " decoded as " + transfer, with);
    report(curve + " decoded as " + transfer + ", no shift estimate", without);
    CHECK(with.accepted == int(s.session.frames.size()));
    CHECK(test::median(with.homography_px) <= 0.01);
    CHECK(test::median(without.homography_px) <= 0.01);
  }
}

TEST_CASE("tone curves: an unknown curve biases the corners until the edge shift is estimated", "[rectify][tone][heavy]") {
  for (const std::string curve : {"s-curve", "gamma:1.8", "linear"}) {
    INFO(curve);
    const CurvedSet s(curve);
    const Result with = rectify_all(s, Transfer::Auto, true);  // the files say sRGB
    const Result without = rectify_all(s, Transfer::Auto, false);
    report(curve + " decoded as sRGB", with);
    report(curve + " decoded as sRGB, no shift estimate", without);
    CHECK(with.accepted == int(s.session.frames.size()));
    CHECK(test::median(with.homography_px) <= 0.01);
    CHECK(test::median(without.homography_px) > 0.02);  // what an unknown curve does without the estimate
  }
}
