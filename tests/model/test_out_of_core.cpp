// The memory plan of a build (model/out_of_core): in memory when the estimate fits the limit,
// else blocks whose memory, with the model and the process, stays under it.
#include <catch2/catch.hpp>

#include "model/out_of_core.hpp"

using namespace btfkit::model;

namespace {

constexpr double MiB = 1048576;

// UBO2003's shape: 256 x 256 x 3 texel rows, 81 x 81 directions (a 5.2 GB tensor).
MemoryPlanInput ubo2003(double limit) {
  MemoryPlanInput in;
  in.texels = 256 * 256 * 3;
  in.lights = 81;
  in.views = 81;
  in.channels = 3;
  in.decomposition.illum_rank = 16;
  in.decomposition.view_rank = 16;
  in.memory_limit = limit;
  in.resident_bytes = 150 * MiB;
  return in;
}

// What the plan's blocks take with everything else, by the definition in out_of_core.hpp.
double out_of_core_bytes(const MemoryPlanInput& in, const MemoryPlan& p) {
  const double T = double(in.texels), L = double(in.lights), V = double(in.views);
  const double rl = double(in.decomposition.illum_rank), rv = double(in.decomposition.view_rank);
  return in.resident_bytes + 64 * MiB + p.model_share_bytes + 16 * T + double(p.block_rows) * (2 * L * V + rl * rv) * 4;
}

}  // namespace

TEST_CASE("memory plan: in memory when it fits, else blocks that keep the build under the limit", "[model][streamed]") {
  const double tensor = 196608.0 * 81 * 81 * 4, model = 196608.0 * 16 * 16 * 4;
  SECTION("a limit above the in-memory estimate builds in memory") {
    const MemoryPlan p = plan_memory(ubo2003(16384 * MiB));
    CHECK_FALSE(p.out_of_core);
    CHECK(p.in_memory_bytes == Approx(150 * MiB + 64 * MiB + 1.25 * tensor + model));
  }
  SECTION("below it, out of core, in blocks of whole Gram chunks and texels") {
    for (double limit : {2048 * MiB, 1024 * MiB, 600 * MiB}) {
      INFO(limit / MiB << " MiB");
      const MemoryPlanInput in = ubo2003(limit);
      const MemoryPlan p = plan_memory(in);
      CHECK(p.out_of_core);
      CHECK(p.block_rows > 0);
      CHECK(out_of_core_bytes(in, p) <= limit);
      CHECK(p.block_bytes <= 1024 * MiB);
      if (p.block_rows >= 12288) CHECK(p.block_rows % 12288 == 0);  // lcm(4096, 3)
      CHECK(p.block_rows % 3 == 0);
      CHECK(p.model_share_bytes == Approx(1.1 * model));
    }
    // The largest block that fits: one more Gram chunk would exceed the limit or 1 GiB a block.
    for (double limit : {2048 * MiB, 1400 * MiB}) {
      const MemoryPlanInput in = ubo2003(limit);
      MemoryPlan p = plan_memory(in);
      CHECK(p.block_rows % 12288 == 0);
      p.block_rows += 12288;
      CHECK((out_of_core_bytes(in, p) > limit || double(p.block_rows) * (2 * 81 * 81 + 256) * 4 > 1024 * MiB));
    }
  }
  SECTION("forced out of core even where it fits") {
    MemoryPlanInput in = ubo2003(16384 * MiB);
    in.force_out_of_core = true;
    const MemoryPlan p = plan_memory(in);
    CHECK(p.out_of_core);
    CHECK(p.block_bytes <= 1024 * MiB);  // larger blocks would only cost memory
  }
  SECTION("a target error leaves the model a quarter of the limit") {
    MemoryPlanInput in = ubo2003(4096 * MiB);
    in.decomposition.illum_rank = in.decomposition.view_rank = 0;
    in.decomposition.target_error = 0.02;
    const MemoryPlan p = plan_memory(in);
    CHECK(p.out_of_core);
    CHECK(p.model_share_bytes == Approx(1024 * MiB));
  }
  SECTION("a limit that even one texel's block exceeds is refused, saying what it needs") {
    CHECK_THROWS_WITH(plan_memory(ubo2003(200 * MiB)),
                      Catch::Contains("the memory limit of 200 MiB is too small for this build even out of core: it needs at least") &&
                          Catch::Contains("(this process 150 MiB, the model 212 MiB"));
  }
}

TEST_CASE("MPI slabs: consecutive, covering every row once, of whole Gram chunks and texels", "[model][streamed]") {
  for (const Index texels : {Index(196608), Index(76800), Index(12288), Index(300), Index(6)})
    for (int size : {1, 2, 3, 8}) {
      INFO(texels << " rows over " << size << " processes");
      Index next = 0, least = texels, most = 0;
      for (int rank = 0; rank < size; ++rank) {
        const RowRange s = process_slab(texels, 3, rank, size);
        CHECK(s.first == next);
        CHECK(s.rows >= 0);
        next = s.first + s.rows;
        least = std::min(least, s.rows);
        most = std::max(most, s.rows);
        if (texels >= Index(size) * 12288 && rank + 1 < size) CHECK(s.rows % 12288 == 0);  // whole chunks
        CHECK(s.first % 3 == 0);                                                              // whole texels
      }
      CHECK(next == texels);
      if (texels >= Index(size) * 12288) CHECK(most - least <= 12288 + texels % 12288);  // as even as chunks allow
    }
  CHECK_THROWS_WITH(process_slab(100, 3, 2, 2), Catch::Contains("process 2 of 2"));
}
