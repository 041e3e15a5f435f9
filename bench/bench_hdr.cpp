// HDR merge of a 3-image bracket at 12 MP (4000 x 3000): the merge alone (noise given) and with the
// noise fit from the bracket, 1 and 3 channels, 1 and 2 threads. Figures in docs/benchmarks.md.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "calibration/hdr_merge.hpp"

namespace {

using btfkit::Image;
using namespace btfkit::calibration;

const std::vector<double> kExposuresUs{250, 1000, 4000};

// A scene over 4 decades with shot and read noise (normal approximation: only speed matters here).
const std::vector<Image>& bracket(int channels) {
  static std::vector<Image> cache[4];
  std::vector<Image>& b = cache[channels];
  if (!b.empty()) return b;
  const int w = 4000, h = 3000;
  std::mt19937 rng(1);
  std::normal_distribution<float> unit(0, 1);
  std::vector<float> radiance(size_t(w) * h * channels);
  for (size_t k = 0; k < radiance.size(); ++k)
    radiance[k] = float(3.6e-7 * std::pow(10.0, 4.0 * double((k / size_t(channels)) % size_t(w)) / (w - 1)));
  for (double t : kExposuresUs) {
    Image im(w, h, channels);
    for (size_t k = 0; k < radiance.size(); ++k) {
      const float signal = float(radiance[k] * t);
      im.pixels[k] = std::clamp(0.03f + signal + unit(rng) * std::sqrt(signal / 21000.0f + 2e-8f), 0.0f, 0.982f);
    }
    b.push_back(std::move(im));
  }
  return b;
}

void BM_MergeBracket12MP(benchmark::State& state) {
  const auto& images = bracket(int(state.range(0)));
  HdrOptions o;
  o.black_level = 0.03;
  o.threads = int(state.range(1));
  if (state.range(2) == 0) {  // noise given
    o.gain = 1 / 21000.0;
    o.read_noise = std::sqrt(2e-8);
  }
  for (auto _ : state) benchmark::DoNotOptimize(merge_bracket(images, kExposuresUs, o));
  state.SetItemsProcessed(state.iterations() * 12000000);
}
// Args: channels, threads, estimate noise (0 = given).
BENCHMARK(BM_MergeBracket12MP)
    ->Args({1, 1, 0})
    ->Args({1, 2, 0})
    ->Args({1, 2, 1})
    ->Args({3, 2, 0})
    ->Args({3, 2, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_EstimateNoise12MP(benchmark::State& state) {
  const auto& images = bracket(1);
  HdrOptions o;
  o.black_level = 0.03;
  for (auto _ : state) benchmark::DoNotOptimize(estimate_sensor_noise(images, kExposuresUs, o));
}
BENCHMARK(BM_EstimateNoise12MP)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
