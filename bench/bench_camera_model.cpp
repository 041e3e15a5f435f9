// The lens model per point: CameraModel::distort and undistort (Newton on the Jacobian of the one
// Brown–Conrady formula, core/camera_model.hpp), with and without OpenCV's rational terms, on
// every 4th pixel of a 1280 x 960 camera, as an undistortion map visits them.
// build/bench/bench_camera_model
#include <benchmark/benchmark.h>

#include "core/camera_model.hpp"

namespace {

using btfkit::CameraModel;

CameraModel camera(bool rational) {
  CameraModel c;
  c.width = 1280, c.height = 960, c.fx = c.fy = 1100, c.cx = 639.5, c.cy = 479.5;
  c.distortion = {-0.25, 0.08, -0.01, 5e-4, -3e-4};
  if (rational) c.distortion.k4 = 0.1, c.distortion.k5 = -0.02, c.distortion.k6 = 0.003;
  return c;
}

template <typename F>
void every_fourth_pixel(benchmark::State& state, const CameraModel& c, F f) {
  long n = 0;
  for (auto _ : state)
    for (int y = 0; y < c.height; y += 4)
      for (int x = 0; x < c.width; x += 4, ++n) benchmark::DoNotOptimize(f(c.normalized_from_pixel({double(x), double(y)})));
  state.counters["ns/point"] = benchmark::Counter(double(n), benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

void BM_Undistort(benchmark::State& state) {
  const CameraModel c = camera(state.range(0) != 0);
  every_fourth_pixel(state, c, [&](const Eigen::Vector2d& p) { return c.undistort(p); });
}
BENCHMARK(BM_Undistort)->ArgName("rational")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_Distort(benchmark::State& state) {
  const CameraModel c = camera(state.range(0) != 0);
  every_fourth_pixel(state, c, [&](const Eigen::Vector2d& p) { return c.distort(p); });
}
BENCHMARK(BM_Distort)->ArgName("rational")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
