// Rectification of one decoded photo, against the apriltag library's own detection time.
//   build/bench/bench_rectify --benchmark_counters_tabular=true
// The photos are rendered in-process by the simulator (a 45-degree view of the default board,
// noise and blur on), at 1280x960 and 4000x3000.
#include <benchmark/benchmark.h>

#include <map>

#include "core/direction.hpp"
#include "rectify/rectify_image.hpp"
#include "sim/render.hpp"
#include "sim/sensor.hpp"
#include "sim/sim_config.hpp"

using namespace btfkit;

namespace {

struct Photo {
  Image image;
  CameraModel camera;
  Board board;
};

const Photo& photo(int width) {
  static std::map<int, Photo> cache;
  auto it = cache.find(width);
  if (it != cache.end()) return it->second;
  sim::SimConfig c;
  c.camera.width = width;
  c.camera.height = width * 3 / 4;
  c.material.spacing_mm = 0.05;
  Photo p;
  p.board = make_ring_board(c.board);
  p.camera = c.camera.model();
  const sim::Scene scene(p.board, sim::make_material(c.material, p.board.sample));
  const Eigen::Vector3d eye = 450 * direction_from_spherical({deg_to_rad(45), deg_to_rad(20)});
  const CameraPose pose = CameraPose::look_at(eye, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ());
  const sim::SampleSet view = sim::camera_samples(scene, p.camera, pose, 2, 0);
  const Eigen::Vector3d led = 300 * direction_from_spherical({deg_to_rad(30), 1.0});
  const sim::ShadowMap shadows = scene.shadow_map(led, 0.1, 0);
  Image radiance = view.shade({led, kPi * 300 * 300, &shadows});
  sim::gaussian_blur(radiance, 1.0);
  p.image = sim::expose(radiance, c.sensor, 1);
  return cache.emplace(width, std::move(p)).first->second;
}

void BM_AprilTagDetect(benchmark::State& state) {
  const Photo& p = photo(int(state.range(0)));
  rectify::DetectorOptions o;
  o.decimate = float(state.range(1));
  o.threads = int(state.range(2));
  rectify::TagDetector detector(p.board.family, o);
  const rectify::GreyU8 grey = rectify::detector_input(p.image, o.threads);
  size_t found = 0;
  for (auto _ : state) found = detector.detect(grey).size();
  state.counters["tags"] = double(found);
  state.SetLabel("apriltag alone: width, quad_decimate, threads");
}
BENCHMARK(BM_AprilTagDetect)
    ->Args({1280, 4, 2})
    ->Args({4000, 4, 2})
    ->Args({4000, 1, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_DetectorInput(benchmark::State& state) {
  const Photo& p = photo(int(state.range(0)));
  for (auto _ : state)
    benchmark::DoNotOptimize(rectify::detector_input(p.image, int(state.range(1)), int(state.range(2))));
  state.SetLabel("linear RGB float -> 8-bit luminance: width, threads, step");
}
BENCHMARK(BM_DetectorInput)->Args({4000, 2, 1})->Args({4000, 2, 4})->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_AprilTagOnDecimated(benchmark::State& state) {
  const Photo& p = photo(int(state.range(0)));
  rectify::DetectorOptions o;
  o.threads = int(state.range(1));
  o.refine_edges = false;
  rectify::TagDetector detector(p.board.family, o);
  const rectify::GreyU8 small = rectify::detector_input(p.image, o.threads, 4);
  size_t found = 0;
  for (auto _ : state) found = detector.detect(small, 1.0f).size();
  state.counters["tags"] = double(found);
  state.SetLabel("apriltag at decimate 1 on our 4x point-sampled image: width, threads");
}
BENCHMARK(BM_AprilTagOnDecimated)->Args({4000, 2})->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Rectify(benchmark::State& state) {
  const Photo& p = photo(int(state.range(0)));
  rectify::RectifyOptions o;
  o.detector.threads = o.warp.threads = int(state.range(1));
  rectify::Rectifier r(p.board, p.camera, {p.board.sample, 4}, o);
  rectify::StageTimes sum;
  bool accepted = false;
  for (auto _ : state) {
    const rectify::RectifiedImage out = r.rectify(p.image);
    accepted = out.quality.accepted;
    sum.detect_s += out.times.detect_s;
    sum.refine_s += out.times.refine_s;
    sum.warp_s += out.times.warp_s;
  }
  const double n = double(state.iterations());
  state.counters["detect_ms"] = 1e3 * sum.detect_s / n;
  state.counters["refine_ms"] = 1e3 * sum.refine_s / n;
  state.counters["warp_ms"] = 1e3 * sum.warp_s / n;
  state.counters["accepted"] = accepted;
  state.SetLabel("detect + refine + warp (160x160 texels): width, threads");
}
BENCHMARK(BM_Rectify)
    ->Args({1280, 1})
    ->Args({1280, 2})
    ->Args({4000, 1})
    ->Args({4000, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
