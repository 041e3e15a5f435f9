// Reading the EXR textures a build decodes (256 x 256 RGB, as in a Bonn folder or a rectified
// set): load_image, which takes OpenEXRCore's path from memory (core/exr_decode), beside
// OpenImageIO's reading of the same file, which load_image did before.
//   build/bench/bench_image
#include <benchmark/benchmark.h>

#include <OpenImageIO/imageio.h>

#include <filesystem>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/image.hpp"

using namespace btfkit;
namespace fs = std::filesystem;

namespace {

const char* const kCompressions[] = {"none", "rle", "zips", "zip", "piz", "pxr24"};

// Arg 0: float (0) or half (1); arg 1: the compression, an index into kCompressions.
fs::path texture(const benchmark::State& state) {
  const bool half = state.range(0) == 1;
  const char* compression = kCompressions[state.range(1)];
  const fs::path path = fs::temp_directory_path() / ("btfkit-bench-image-" + std::string(half ? "half-" : "float-") + compression + ".exr");
  if (!fs::exists(path)) {
    std::vector<float> pixels(256 * 256 * 3);
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    for (float& v : pixels) v = u(rng);
    OIIO::ImageSpec spec(256, 256, 3, half ? OIIO::TypeDesc::HALF : OIIO::TypeDesc::FLOAT);
    spec.attribute("compression", compression);
    auto out = OIIO::ImageOutput::create(path.string());
    if (!out || !out->open(path.string(), spec) || !out->write_image(OIIO::TypeDesc::FLOAT, pixels.data()) || !out->close())
      throw std::runtime_error("cannot write " + path.string());
  }
  return path;
}

void files(benchmark::internal::Benchmark* b) {
  for (int half : {0, 1})
    for (int c = 0; c < 6; ++c) b->Args({half, c});
}

void BM_LoadImage(benchmark::State& state) {
  const fs::path path = texture(state);
  for (auto _ : state) benchmark::DoNotOptimize(load_image(path).pixels.data());
  state.SetLabel(std::string(state.range(0) ? "half " : "float ") + kCompressions[state.range(1)]);
}
BENCHMARK(BM_LoadImage)->Apply(files)->Unit(benchmark::kMicrosecond);

void BM_OpenImageIO(benchmark::State& state) {
  const fs::path path = texture(state);
  std::vector<float> pixels(256 * 256 * 3);
  for (auto _ : state) {
    auto in = OIIO::ImageInput::open(path.string());
    in->threads(1);
    in->read_image(0, 0, 0, 3, OIIO::TypeDesc::FLOAT, pixels.data());
    benchmark::DoNotOptimize(pixels.data());
  }
  state.SetLabel(std::string(state.range(0) ? "half " : "float ") + kCompressions[state.range(1)]);
}
BENCHMARK(BM_OpenImageIO)->Apply(files)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
