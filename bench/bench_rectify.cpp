// Rectification of one decoded photo, against the apriltag library's own detection time.
//   build/bench/bench_rectify --benchmark_counters_tabular=true
// The photos are rendered in-process by the simulator (noise and blur on): a 45-degree view of the
// default board at 1280x960 and 4000x3000, and at 4000x3000 several board layouts and view angles
// (BM_Rectify12MP, which times apriltag's decimate-4 detection of the same photo beside it).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <vector>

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

// A photo of `board` from `eye` (looking at the sample centre): one LED at 30 degrees, 2 x 2
// sub-samples, 1 px blur, noise.
Photo render(const sim::SimConfig& c, const Board& board, const Eigen::Vector3d& eye, const Eigen::Vector3d& up) {
  Photo p;
  p.board = board;
  p.camera = c.camera.model();
  const sim::Scene scene(p.board, sim::make_material(c.material, p.board.sample));
  const CameraPose pose = CameraPose::look_at(eye, Eigen::Vector3d::Zero(), up);
  const sim::SampleSet view = sim::camera_samples(scene, p.camera, pose, 2, 0);
  const Eigen::Vector3d led = 300 * direction_from_spherical({deg_to_rad(30), 1.0});
  const sim::ShadowMap shadows = scene.shadow_map(led, 0.1, 0);
  Image radiance = view.shade({led, kPi * 300 * 300, &shadows});
  sim::gaussian_blur(radiance, 1.0);
  p.image = sim::expose(radiance, c.sensor, 1);
  return p;
}

sim::SimConfig config(int width) {
  sim::SimConfig c;
  c.camera.width = width;
  c.camera.height = width * 3 / 4;
  c.material.spacing_mm = 0.05;
  return c;
}

// The default board seen at 45 degrees.
const Photo& photo(int width) {
  static std::map<int, Photo> cache;
  auto it = cache.find(width);
  if (it != cache.end()) return it->second;
  const sim::SimConfig c = config(width);
  const Eigen::Vector3d eye = 450 * direction_from_spherical({deg_to_rad(45), deg_to_rad(20)});
  return cache.emplace(width, render(c, make_ring_board(c.board), eye, Eigen::Vector3d::UnitZ())).first->second;
}

// Rectifies `p` in the benchmark loop; counters: each stage's mean time, the verdict, tags used.
void time_rectify(benchmark::State& state, const Photo& p, int threads) {
  rectify::RectifyOptions o;
  o.detector.threads = o.warp.threads = threads;
  rectify::Rectifier r(p.board, p.camera, {p.board.sample, 4}, o);
  rectify::StageTimes sum;
  rectify::ImageQuality q;
  for (auto _ : state) {
    const rectify::RectifiedImage out = r.rectify(p.image);
    q = out.quality;
    sum.detect_s += out.times.detect_s;
    sum.refine_s += out.times.refine_s;
    sum.warp_s += out.times.warp_s;
  }
  const double n = double(state.iterations());
  state.counters["detect_ms"] = 1e3 * sum.detect_s / n;
  state.counters["refine_ms"] = 1e3 * sum.refine_s / n;
  state.counters["warp_ms"] = 1e3 * sum.warp_s / n;
  state.counters["accepted"] = q.accepted;
  state.counters["tags_used"] = q.tags_used;
}

// 4000x3000 photos of several boards from several directions (docs/benchmarks.md).
struct Layout {
  const char* name;
  BoardLayoutOptions board;
  double distance_mm;
};
const std::vector<Layout>& layouts() {
  static const std::vector<Layout> l = {
      {"16 tags of 10 mm", {}, 450},
      {"36 tags of 5 mm", {.tag_size_mm = 5, .gap_mm = 2, .min_pitch_mm = 6.5}, 450},
      {"12 tags of 16 mm, board at 900 mm", {.sample_width_mm = 60, .sample_height_mm = 60, .tag_size_mm = 16, .gap_mm = 4, .min_pitch_mm = 24}, 900},
      {"16 tags of 10 mm, close-up (corner tags out of the frame)", {}, 250},
      {"16 tags of 5 mm, board at 1200 mm (small tags)", {.tag_size_mm = 5, .gap_mm = 2, .min_pitch_mm = 9}, 1200},
  };
  return l;
}
const double view_angles[][2] = {{0, 0}, {45, 20}, {65, 110}};  // theta, phi (degrees)

const Photo& photo_12mp(int layout, int angle) {
  static std::map<std::pair<int, int>, Photo> cache;
  const auto key = std::pair{layout, angle};
  if (auto it = cache.find(key); it != cache.end()) return it->second;
  const double* a = view_angles[angle];
  const Eigen::Vector3d eye = layouts()[size_t(layout)].distance_mm * direction_from_spherical({deg_to_rad(a[0]), deg_to_rad(a[1])});
  const Eigen::Vector3d up = a[0] == 0 ? Eigen::Vector3d::UnitY() : Eigen::Vector3d::UnitZ();
  return cache.emplace(key, render(config(4000), make_ring_board(layouts()[size_t(layout)].board), eye, up)).first->second;
}

void BM_Rectify12MP(benchmark::State& state) {
  const int layout = int(state.range(0)), angle = int(state.range(1)), threads = int(state.range(2));
  const Photo& p = photo_12mp(layout, angle);
  // apriltag alone, as a user would run it: decimate 4 on the whole photo's 8-bit luminance
  // (conversion not counted), median of 5.
  rectify::DetectorOptions d;
  d.threads = threads;
  rectify::TagDetector detector(p.board.family, d);
  const rectify::GreyU8 grey = rectify::detector_input(p.image, threads);
  std::vector<double> apriltag_s;
  size_t apriltag_tags = 0;
  for (int k = 0; k < 5; ++k) {
    const auto t = std::chrono::steady_clock::now();
    apriltag_tags = detector.detect(grey).size();
    apriltag_s.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count());
  }
  std::sort(apriltag_s.begin(), apriltag_s.end());
  // Where decimate 4 misses tags: what apriltag needs to find them all (decimate 2), timed once.
  size_t dec2_tags = 0;
  double dec2_s = 0;
  if (apriltag_tags < p.board.tags.size()) {
    const auto t = std::chrono::steady_clock::now();
    dec2_tags = detector.detect(grey, 2.0f).size();
    dec2_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
  }
  time_rectify(state, p, threads);
  state.counters["apriltag_ms"] = 1e3 * apriltag_s[2];
  state.counters["apriltag_tags"] = double(apriltag_tags);
  state.counters["dec2_ms"] = 1e3 * dec2_s;
  state.counters["dec2_tags"] = double(dec2_tags);
  char label[160];
  std::snprintf(label, sizeof label, "%s, view %.0f/%.0f deg, %d thread%s", layouts()[size_t(layout)].name,
                view_angles[angle][0], view_angles[angle][1], threads, threads == 1 ? "" : "s");
  state.SetLabel(label);
}
BENCHMARK(BM_Rectify12MP)
    ->ArgsProduct({{0, 1, 2, 3, 4}, {0, 1, 2}, {1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_Warp12MP(benchmark::State& state) {
  const Photo& p = photo_12mp(int(state.range(0)), int(state.range(1)));
  rectify::RectifyOptions o;
  rectify::Rectifier r(p.board, p.camera, {p.board.sample, 4}, o);
  const rectify::RectifiedImage m = r.measure(p.image, &p.camera);
  const TextureFrame frame{p.board.sample, 4};
  for (auto _ : state) benchmark::DoNotOptimize(rectify::warp_to_texture(p.image, m.homography, &p.camera, frame));
  state.counters["texels"] = double(frame.width()) * frame.height();
  state.SetLabel("warp alone, one thread: layout, view");
}
BENCHMARK(BM_Warp12MP)->Args({2, 2})->Args({0, 0})->Unit(benchmark::kMillisecond)->UseRealTime();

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
  time_rectify(state, photo(int(state.range(0))), int(state.range(1)));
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
