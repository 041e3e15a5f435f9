// Decoding a Bonn UBO2014 .btf file's factors (input/ubo_btf_data.hpp) at UBO2014's shape:
// 151 views x 151 lights, 400 x 400 texels, colour model 11 (log luminance), components per
// channel as given (default 64,16,16). The factors are random and held in memory (no file is
// read); a slice of the texels is decoded, since the whole tensor is 44 GB.
//   build/bench/bench_ubo_btf [texels] [components_Y,components_U,components_V] [threads]
// Prints the time, the rate in decoded values per second, the GEMMs' flop rate, and the
// projected time for the whole file.
#include <chrono>
#include <cstdio>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "core/parallel.hpp"
#include "input/ubo_btf.hpp"
#include "input/ubo_btf_data.hpp"
#include "model/blas.hpp"

using namespace btfkit;
using Clock = std::chrono::steady_clock;

int main(int argc, char** argv) {
  const long texels = argc > 1 ? std::stol(argv[1]) : 8192;
  std::vector<int> components = {64, 16, 16};
  if (argc > 2) {
    components.clear();
    std::stringstream ss(argv[2]);
    for (std::string part; std::getline(ss, part, ',');) components.push_back(std::stoi(part));
  }
  const int threads = argc > 3 ? std::stoi(argv[3]) : 0;
  input::UboBtf b;
  b.width = 400;
  b.height = 400;
  b.color_model = input::UboColorModel::YlogUdivYVdivY;
  b.light_dirs.assign(151, Eigen::Vector3d::UnitZ());
  b.view_dirs.assign(151, Eigen::Vector3d::UnitZ());
  std::mt19937 rng(1);
  std::normal_distribution<float> normal(0.0f, 0.02f);
  for (int nc : components) {
    input::UboBtfChannel c;
    c.components = nc;
    c.U.resize(size_t(b.angles()) * size_t(nc));
    c.SxV.resize(size_t(b.texels()) * size_t(nc));
    for (float& x : c.U) x = normal(rng);
    for (float& x : c.SxV) x = normal(rng);
    b.channels.push_back(std::move(c));
  }
  const long per_block = 64, blocks = (texels + per_block - 1) / per_block;
  const model::Index ld = per_block * 3;
  const int workers = resolve_thread_count(threads);
  std::vector<std::vector<float>> out(size_t(workers), std::vector<float>(size_t(ld * b.angles())));
  long total_components = 0;
  for (int nc : components) total_components += nc;
  std::printf("bench_ubo_btf: %ld of 160000 texels, 22801 angles, components %d,%d,%d, %d threads, BLAS kernels %s\n",
              texels, components[0], components[1], components[2], workers, model::blas::kernel_name().c_str());
  for (int run = 0; run < 2; ++run) {
    const auto start = Clock::now();
    parallel_for_workers(size_t(blocks), threads, [&](size_t k, int w) {
      const long first = long(k) * per_block, count = std::min(per_block, texels - first);
      input::decode_ubo_texels(b, first, count, out[size_t(w)].data(), ld);
    });
    const double s = std::chrono::duration<double>(Clock::now() - start).count();
    const double values = double(texels) * 3 * double(b.angles());
    const double flops = 2.0 * double(texels) * double(b.angles()) * double(total_components);
    std::printf("  run %d: %.3f s, %.0f M values/s, GEMM part %.1f GFLOP, whole file (160000 texels) %.0f s\n", run + 1,
                s, values / s / 1e6, flops / 1e9, s * 160000.0 / double(texels));
  }
  return 0;
}
