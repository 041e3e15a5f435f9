// What one parallel_for costs beyond its items: the pool's wake-up and join against starting
// and joining threads per loop (issue 14). build/bench/bench_parallel
#include <atomic>

#include <benchmark/benchmark.h>

#include "core/parallel.hpp"

namespace {

// A loop of as many trivial items as workers: nearly all of its time is the loop's own cost.
void BM_EmptyLoop(benchmark::State& state) {
  const int threads = int(state.range(0));
  std::atomic<int> sink{0};
  for (auto _ : state) btfkit::parallel_for(size_t(threads), threads, [&](size_t i) { sink += int(i); });
  benchmark::DoNotOptimize(sink.load());
}
BENCHMARK(BM_EmptyLoop)->Arg(2)->Arg(4)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
