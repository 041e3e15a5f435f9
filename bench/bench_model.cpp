// The TensorTextures build at the size of a Bonn UBO2003 material (81 views x 81 lights x
// 256 x 256 x 3, float32: 5.2 GB in memory), against the bound the machine's GEMM rate sets.
//   build/bench/bench_model [illum_rank view_rank] [method] [texel_rank]
// Prints the measured GEMM rate, the flops of the Gram and projection products, time and peak
// memory (ru_maxrss) of the decomposition, and the time to synthesise one texture.
#include <sys/resource.h>

#include <chrono>
#include <cstdio>
#include <string>

#include "core/direction.hpp"
#include "core/parallel.hpp"
#include "model/synthesis.hpp"
#include "model/tensortextures.hpp"
#include "sim/hemisphere.hpp"
#include "sim/random.hpp"

using namespace btfkit;
using namespace btfkit::model;
using Clock = std::chrono::steady_clock;

namespace {
double seconds(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }
double peak_gib() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_maxrss) / (1024.0 * 1024.0);
}
}  // namespace

int main(int argc, char** argv) {
  const Index rl = argc > 2 ? std::stol(argv[1]) : 16, rv = argc > 2 ? std::stol(argv[2]) : 16;
  const std::string method = argc > 3 ? argv[3] : "sthosvd";
  const Index rt = argc > 4 ? std::stol(argv[4]) : 0;  // 0: the texel mode kept whole
  const Index W = 256, H = 256, C = 3, L = 81, V = 81, T = W * H * C;

  // GEMM rate, the way the decomposition multiplies: tall float blocks times small matrices, on
  // both cores (the same row-chunk parallelism).
  {
    Tensor probe({T, L, 8});
    for (Index k = 0; k < probe.size(); ++k) probe.data()[k] = float(k % 97) * 0.01f;
    const MatrixXf M = MatrixXf::Random(32, L);
    auto t = Clock::now();
    int reps = 0;
    while (seconds(t) < 2.0) {
      const Tensor out = mode_product(probe, M, 1);
      ++reps;
    }
    const double flops = 2.0 * double(T) * 8 * L * 32 * reps;
    std::printf("GEMM rate (mode products, %ld x %ld blocks times %ldx%ld, 2 threads): %.1f GFLOP/s\n", long(T), long(L),
                long(L), 32L, flops / seconds(t) / 1e9);
  }

  std::printf("data tensor %ld texels x %ld lights x %ld views = %.2f GB\n", long(T), long(L), long(V),
              double(T * L * V) * 4 / 1e9);
  auto t = Clock::now();
  Tensor D({T, L, V});
  // A BTF-like tensor: a few smooth light/view lobes times texel patterns, plus noise, so the
  // singular values fall off as a material's do.
  parallel_for(size_t(L * V), 0, [&](size_t cell) {
    const Index l = Index(cell) % L, v = Index(cell) / L;
    float* p = D.data() + Index(cell) * T;
    const float a = float(0.5 + 0.4 * std::cos(0.07 * double(l))), b = float(0.5 + 0.3 * std::sin(0.05 * double(v)));
    const float c = float(0.1 * std::cos(0.11 * double(l + 2 * v)));
    for (Index k = 0; k < T; ++k) {
      const float tex = float((k * 2654435761u) % 1000) * 1e-3f;
      p[k] = a * b * tex + c * (1 - tex) + 0.01f * float(sim::uniform01(sim::hash_combine(cell, std::uint64_t(k))) - 0.5);
    }
  });
  std::printf("filled in %.1f s; peak RSS %.2f GiB\n", seconds(t), peak_gib());

  {
    auto g = Clock::now();
    const MatrixXd Gl = mode_gram(D, 1);
    const double gl = seconds(g);
    g = Clock::now();
    const MatrixXd Gv = mode_gram(D, 2);
    const double gv = seconds(g);
    const double f = double(T) * L * V * (L + 1);
    std::printf("Gram matrices alone: illumination %.2f s, view %.2f s (%.1f and %.1f GFLOP/s)\n", gl, gv, f / gl / 1e9, f / gv / 1e9);
  }
  DecompositionOptions o;
  o.method = parse_method(method);
  o.illum_rank = rl;
  o.view_rank = rv;
  o.hooi_iterations = 3;
  o.texel_rank = rt;
  t = Clock::now();
  const TensorTextures m = decompose(D, o);
  const double build_s = seconds(t);
  const double basis_gb = double(m.storage_floats()) * 4 / 1e9, data_gb = double(D.size()) * 4 / 1e9;
  // Flops of the products ST-HOSVD does (views first when V/rv >= L/rl): two Grams of D
  // (symmetric rank updates: T L V (L+1) and T L V (V+1) multiply-adds), the projection onto
  // U_view (2 T L V rv), the Gram of that (T rv L (L+1)), the projection onto U_illum (2 T L rl rv).
  const double TL = double(T) * L;
  const double flops = TL * V * (L + 1) + TL * V * (V + 1) + 2 * TL * V * rv + double(T) * rv * L * (L + 1) + 2 * TL * rl * rv;
  std::printf("%s ranks %ld,%ld,%ld: %.1f s, relative error %.4f, basis %.2f GB, peak RSS %.2f GiB = %.2fx (data + basis)\n",
              method.c_str(), long(rt), long(rl), long(rv), build_s, m.relative_error, basis_gb, peak_gib(),
              peak_gib() * 1.073741824 / (data_gb + basis_gb));
  std::printf("products: %.0f GFLOP (ST-HOSVD count)\n", flops / 1e9);

  Model model;
  model.tt = m;
  model.width = int(W), model.height = int(H), model.channels = int(C);
  model.light_dirs = sim::ring_directions(sim::auto_rings(int(L), 75));
  model.view_dirs = sim::ring_directions(sim::auto_rings(int(V), 75));
  const Synthesizer synth(model);
  t = Clock::now();
  int n = 0;
  for (; seconds(t) < 2.0; ++n) {
    const double a = 0.1 * n;
    const Image img = synth.render(direction_from_spherical({0.6, a}), direction_from_spherical({0.4, 2 * a}));
    if (img.width != int(W)) return 1;
  }
  std::printf("synthesis of one %ldx%ld texture for a new view and light: %.2f ms\n", long(W), long(H), 1e3 * seconds(t) / n);
  return 0;
}
