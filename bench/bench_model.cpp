// The TensorTextures build at the size of a Bonn UBO2003 material (81 views x 81 lights x
// 256 x 256 x 3, float32: 5.2 GB in memory), against the bound the machine's GEMM rate sets.
//   build/bench/bench_model [illum_rank view_rank] [method] [texel_rank]
// Prints the BLAS's GEMM peak, the mode products' rate, one read of the tensor, the Grams' time,
// the decomposition's time (first run and second) against the bound, peak memory (ru_maxrss) and
// the time to synthesise one texture. bench/model_speed.sh runs it beside the numpy reference.
#include <sys/resource.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "core/direction.hpp"
#include "core/parallel.hpp"
#include "model/blas.hpp"
#include "model/gram_kernel.hpp"
#include "model/synthesis.hpp"
#include "model/tensortextures.hpp"
#include "model/tucker_residual.hpp"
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

  // The machine's float GEMM peak: square products on the BLAS, one per core at once.
  double peak_gflops = 0;
  {
    const Index n = 2048;
    const int workers = resolve_thread_count(0);
    std::vector<MatrixXf> a(size_t(workers), MatrixXf::Random(n, n)), c(size_t(workers), MatrixXf(n, n));
    auto t = Clock::now();
    int reps = 0;
    while (seconds(t) < 2.0) {
      parallel_for(size_t(workers), workers, [&](size_t w) {
        blas::gemm_nt(n, n, n, a[w].data(), n, a[w].data(), n, c[w].data(), n);
      });
      ++reps;
    }
    peak_gflops = 2.0 * double(n) * n * n * workers * reps / seconds(t) / 1e9;
    std::printf("GEMM peak (float %ld^3 on the BLAS, %s kernels, %d threads): %.1f GFLOP/s\n", long(n),
                blas::kernel_name().c_str(), workers, peak_gflops);
  }
  // The mode products' rate: tall float blocks times small matrices, as the decomposition multiplies.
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
    std::printf("mode products (%ld x %ld blocks times %ldx%ld): %.1f GFLOP/s\n", long(T), long(L), long(L), 32L,
                flops / seconds(t) / 1e9);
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

  // Memory bandwidth: one parallel read of the whole tensor (a sum).
  double read_s = 0;
  {
    const Index chunk = Index(1) << 22, chunks = (D.size() + chunk - 1) / chunk;
    std::vector<double> part(static_cast<size_t>(chunks));
    auto g = Clock::now();
    parallel_for(size_t(chunks), 0, [&](size_t c) {
      const float* p = D.data() + Index(c) * chunk;
      const Index n = std::min(chunk, D.size() - Index(c) * chunk);
      float s4[8] = {};
      for (Index k = 0; k + 8 <= n; k += 8)
        for (int j = 0; j < 8; ++j) s4[j] += p[k + j];
      part[c] = double(s4[0] + s4[1] + s4[2] + s4[3] + s4[4] + s4[5] + s4[6] + s4[7]);
    });
    read_s = seconds(g);
    std::printf("one read of the tensor: %.2f s (%.1f GB/s)\n", read_s, double(D.size()) * 4 / read_s / 1e9);
  }
  {
    auto g = Clock::now();
    const ModeGrams12 grams = mode_grams_12(D);
    const double gs = seconds(g);
    const double f = double(T) * L * V * (L + 1) + double(T) * L * V * (V + 1);
    std::printf("both Gram matrices in one pass (%s Gram kernel): %.2f s (%.1f GFLOP/s)\n", gram_kernel_name().c_str(), gs,
                f / gs / 1e9);
  }
  {
    // The view Gram (the one a fixed-rank ST-HOSVD forms here) on each kernel this CPU runs, the
    // slices and chunks of mode_grams_12, both threads; twice each, alternating.
    const Index P = D.dim(0), chunk = 4096, chunks = (P + chunk - 1) / chunk;
    const double f = double(T) * L * V * (V + 1);
    for (int round = 0; round < 2; ++round)
      for (const GramKernel kernel : gram_kernels_here()) {
        std::vector<std::vector<float>> g(2, std::vector<float>(size_t(V * V)));
        auto start = Clock::now();
        parallel_for_workers(size_t(chunks), 2, [&](size_t c, int w) {
          const Index row = Index(c) * chunk, rows = std::min(chunk, P - row);
          for (Index l = 0; l < L; ++l) gram_lower_tn(kernel, V, rows, D.data() + row + P * l, P * L, g[size_t(w)].data());
        });
        const double gs = seconds(start);
        std::printf("the view Gram on the %s kernel: %.2f s (%.1f GFLOP/s)\n", gram_kernel_name(kernel).c_str(), gs, f / gs / 1e9);
      }
  }
  DecompositionOptions o;
  o.method = parse_method(method);
  o.illum_rank = rl;
  o.view_rank = rv;
  o.hooi_iterations = 3;
  o.texel_rank = rt;
  t = Clock::now();
  const double cold_s = [&] {
    const TensorTextures first = decompose(D, o);
    return seconds(t);
  }();
  // Again, now that the process has touched (and freed) the memory the build needs: on a VM the
  // first touch of memory the host never gave the guest is slow (docs/model-performance.md).
  t = Clock::now();
  const TensorTextures m = decompose(D, o);
  const double build_s = seconds(t);
  std::printf("%s decomposition, first run (memory never touched before): %.1f s\n", method.c_str(), cold_s);
  const double basis_gb = double(m.storage_floats()) * 4 / 1e9, data_gb = double(D.size()) * 4 / 1e9;
  // Flops of the products a fixed-rank ST-HOSVD does, views first when V/rv >= L/rl (else the
  // same with the modes swapped): the Gram of D's first mode (a symmetric rank update: T L V (V+1)
  // multiply-adds), the projection onto U_view (2 T L V rv), the Gram of that (T rv L (L+1)), the
  // projection onto U_illum (2 T L rl rv).
  const bool views = double(V) / rv >= double(L) / rl;
  const double n1 = views ? V : L, n2 = views ? L : V, r1 = views ? rv : rl;
  const double N = double(T) * L * V;
  const double flops = N * (n1 + 1) + 2 * N * r1 + N / n1 * r1 * (n2 + 1) + 2 * double(T) * rl * rv * n2;
  std::printf("%s ranks %ld,%ld,%ld: %.1f s, relative error %.4f, basis %.2f GB, peak RSS %.2f GiB = %.2fx (data + basis)\n",
              method.c_str(), long(rt), long(rl), long(rv), build_s, m.relative_error, basis_gb, peak_gib(),
              peak_gib() * 1.073741824 / (data_gb + basis_gb));
  // The bound: the products at the GEMM peak plus the two reads of D from memory (one by the
  // Gram, one by the first projection) at the measured read rate (docs/model-performance.md).
  const double bound = flops / (peak_gflops * 1e9) + 2 * read_s;
  std::printf("products: %.0f GFLOP (ST-HOSVD count); bound %.2f s (products at peak %.2f s + 2 reads %.2f s): %.2fx the bound\n",
              flops / 1e9, bound, flops / (peak_gflops * 1e9), 2 * read_s, build_s / bound);

  // Above kDirectResidualValues the reported error comes from energies: checked here against the
  // residual computed directly (what it costs is why it is not done in every build).
  if (!m.texels_truncated()) {
    t = Clock::now();
    const double total = sum_of_squares(D);
    const double direct = std::sqrt(residual_squares(D, m.basis, m.U_illum, m.U_view) / total);
    std::printf("relative error %.7f reported, %.7f from the residual computed directly (%.1e relative; %.1f s)\n",
                m.relative_error, direct, std::abs(m.relative_error - direct) / direct, seconds(t));
  }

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
