// Kernels of the simulated capture, timed apart: where a frame's time goes.
//   build/bench/bench_sim --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include <filesystem>

#include "core/direction.hpp"
#include "core/image.hpp"
#include "sim/render.hpp"
#include "sim/scene.hpp"
#include "sim/sensor.hpp"
#include "sim/sim_config.hpp"

using namespace btfkit;
using namespace btfkit::sim;

namespace {

// The demo's scene and camera (examples/sim/demo.json).
struct Demo {
  SimConfig config;
  Scene scene;
  CameraModel camera;
  CameraPose pose;
  Eigen::Vector3d light;
  Demo()
      : scene([] {
          const Board b = make_ring_board({});
          return Scene(b, make_material({}, b.sample));
        }()),
        camera(config.camera.model()),
        pose(CameraPose::look_at(450 * direction_from_spherical({deg_to_rad(45), 0.3}),
                                 Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ())),
        light(300 * direction_from_spherical({deg_to_rad(50), 2.0})) {}
};

Demo& demo() {
  static Demo d;
  return d;
}

void BM_ShadowMap(benchmark::State& state) {
  Demo& d = demo();
  for (auto _ : state) benchmark::DoNotOptimize(d.scene.shadow_map(d.light, 0.1, 1));
  state.SetLabel("one LED, 0.1 mm grid, 1 thread");
}
BENCHMARK(BM_ShadowMap)->Unit(benchmark::kMillisecond);

void BM_ViewSamples(benchmark::State& state) {
  Demo& d = demo();
  for (auto _ : state)
    benchmark::DoNotOptimize(camera_samples(d.scene, d.camera, d.pose, int(state.range(0)), 1));
  state.SetLabel("640x480, s x s sub-samples, 1 thread");
}
BENCHMARK(BM_ViewSamples)->Arg(2)->Arg(4)->Unit(benchmark::kMillisecond);

void BM_ShadeFrame(benchmark::State& state) {
  Demo& d = demo();
  const SampleSet view = camera_samples(d.scene, d.camera, d.pose, 4, 0);
  const ShadowMap shadows = d.scene.shadow_map(d.light, 0.1, 0);
  const PointLight light{d.light, kPi * 300 * 300, &shadows};
  for (auto _ : state) benchmark::DoNotOptimize(view.shade(light));
  state.SetLabel("640x480, 4x4 sub-samples");
}
BENCHMARK(BM_ShadeFrame)->Unit(benchmark::kMillisecond);

void BM_Blur(benchmark::State& state) {
  Image img(640, 480, 3, 0.3f);
  for (auto _ : state) gaussian_blur(img, 0.5);
}
BENCHMARK(BM_Blur)->Unit(benchmark::kMillisecond);

void BM_Expose(benchmark::State& state) {
  const Image radiance(640, 480, 3, 0.4f);
  const SensorConfig sensor;
  std::uint64_t seed = 0;
  for (auto _ : state) benchmark::DoNotOptimize(expose(radiance, sensor, ++seed));
}
BENCHMARK(BM_Expose)->Unit(benchmark::kMillisecond);

void BM_WritePng16(benchmark::State& state) {
  const Image frame = expose(Image(640, 480, 3, 0.4f), SensorConfig{}, 1);
  const auto path = std::filesystem::temp_directory_path() / "btfkit-bench-frame.png";
  ImageWriteOptions o;
  o.png_compression = int(state.range(0));
  for (auto _ : state) save_image(frame, path, o);
  state.counters["bytes"] = double(std::filesystem::file_size(path));
  std::filesystem::remove(path);
}
BENCHMARK(BM_WritePng16)->Arg(1)->Arg(3)->Arg(6)->Unit(benchmark::kMillisecond);

void BM_IdealTexture(benchmark::State& state) {
  Demo& d = demo();
  const TextureFrame tf{d.scene.board().sample, 4};
  const SampleSet texels = texture_samples(d.scene, d.pose.centre(), tf, 4, 0);
  const ShadowMap shadows = d.scene.shadow_map(d.light, 0.1, 0);
  for (auto _ : state) benchmark::DoNotOptimize(texels.shade({d.light, kPi * 300 * 300, &shadows}));
  state.SetLabel("160x160 texels, 4x4 sub-samples");
}
BENCHMARK(BM_IdealTexture)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
