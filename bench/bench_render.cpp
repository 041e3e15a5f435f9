// Frames per second of `btfkit render`: a 512 x 512 frame of each geometry, on one and two
// threads, for a model of the demo's size (160 x 160 x 3 texels, 24 lights x 12 views at ranks
// 12 x 8, the texel mode whole). The model's factors are random (orthonormal U's): the cost of a
// frame does not depend on their values. docs/benchmarks.md has the figures.
//   build/bench/bench_render --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include <Eigen/QR>

#include "model/texel_synthesis.hpp"
#include "render/geometry.hpp"
#include "render/renderer.hpp"
#include "sim/hemisphere.hpp"
#include "sim/random.hpp"

using namespace btfkit;

namespace {

model::MatrixXf orthonormal(model::Index rows, model::Index cols, std::uint64_t seed) {
  Eigen::MatrixXd a(rows, cols);
  for (model::Index k = 0; k < a.size(); ++k) a.data()[k] = sim::standard_normal(seed + std::uint64_t(k));
  const Eigen::MatrixXd q = Eigen::HouseholderQR<Eigen::MatrixXd>(a).householderQ() * Eigen::MatrixXd::Identity(rows, cols);
  return q.cast<float>();
}

const model::TexelSynthesizer& demo_sized_model() {
  static const model::TexelSynthesizer synth = [] {
    model::Model m;
    m.width = m.height = 160, m.channels = 3;
    m.light_dirs = sim::ring_directions(sim::auto_rings(24, 75));
    m.view_dirs = sim::ring_directions(sim::auto_rings(12, 60));
    m.tt.U_illum = orthonormal(24, 12, 1);
    m.tt.U_view = orthonormal(12, 8, 2);
    m.tt.basis = model::Tensor({model::Index(160) * 160 * 3, 12, 8});
    for (model::Index k = 0; k < m.tt.basis.size(); ++k) m.tt.basis.data()[k] = float(0.1 * sim::standard_normal(std::uint64_t(k)));
    return model::TexelSynthesizer(m);
  }();
  return synth;
}

void BM_render_frame(benchmark::State& state, const std::string& geometry) {
  const auto g = render::make_geometry(geometry == "torus" ? std::string(BTFKIT_SOURCE_DIR) + "/examples/meshes/torus.obj" : geometry);
  const auto& synth = demo_sized_model();
  render::RenderOptions o;
  o.threads = int(state.range(0));
  const render::CameraSpec cam = render::camera_looking_at(*g, geometry == "plane" ? 45 : 70, -90);
  render::LightSpec light;
  light.direction = Eigen::Vector3d(0.5, -0.5, 0.7).normalized();
  render::RenderStats stats;
  for (auto _ : state) benchmark::DoNotOptimize(render::render_frame(*g, synth, cam, light, o, &stats));
  state.counters["fps"] = benchmark::Counter(double(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["lit_pixels"] = double(stats.lit);
}

}  // namespace

BENCHMARK_CAPTURE(BM_render_frame, plane, std::string("plane"))->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_render_frame, cylinder, std::string("cylinder"))->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_render_frame, sphere, std::string("sphere"))->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_render_frame, torus, std::string("torus"))->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_MAIN();
