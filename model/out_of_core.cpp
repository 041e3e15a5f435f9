#include "model/out_of_core.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/error.hpp"

namespace btfkit::model {
namespace {
constexpr double kMargin = 64.0 * 1048576;         // allocator slack, BLAS buffers, per-worker Grams
constexpr double kMaxBlockBytes = 1024.0 * 1048576;  // larger blocks only cost memory
constexpr Index kGramChunk = 4096;                  // mode_grams_12's float chunks (model/tensor.cpp)

std::string mib(double bytes) { return std::to_string(Index(std::ceil(bytes / 1048576))) + " MiB"; }
}  // namespace

MemoryPlan plan_memory(const MemoryPlanInput& in) {
  const double T = double(in.texels), L = double(in.lights), V = double(in.views), f = sizeof(float);
  const DecompositionOptions& d = in.decomposition;
  const bool fixed = !(d.target_error > 0);
  const double rl = fixed && d.illum_rank > 0 ? std::min(double(d.illum_rank), L) : L;
  const double rv = fixed && d.view_rank > 0 ? std::min(double(d.view_rank), V) : V;
  const double tensor = T * L * V * f;
  MemoryPlan p;
  // Ranks not known before the Grams (a target error): the model counted as a quarter of the data.
  const double model_rows = in.model_texels > 0 ? double(in.model_texels) : T;
  const double model = fixed ? model_rows * rl * rv * f : tensor / 4;
  p.in_memory_bytes = in.resident_bytes + kMargin + tensor * 1.25 + model;
  if (!in.force_out_of_core && p.in_memory_bytes <= in.memory_limit) return p;
  p.out_of_core = true;
  p.model_share_bytes = fixed ? 1.1 * model_rows * rl * rv * f : in.memory_limit / 4;
  const double per_row = (2 * L * V + (fixed ? rl * rv : L * V)) * f;
  const double fixed_costs = in.resident_bytes + kMargin + p.model_share_bytes + 16 * T;
  const double rows = std::floor(std::min(in.memory_limit - fixed_costs, kMaxBlockBytes) / per_row);
  const Index channels = std::max(1, in.channels);
  if (rows < double(channels))
    throw Error("the memory limit of " + mib(in.memory_limit) + " is too small for this build even out of core: it needs at "
                "least " + mib(fixed_costs + double(channels) * per_row) + " (this process " + mib(in.resident_bytes) +
                ", the model " + mib(p.model_share_bytes) + ", a block of one texel " + mib(double(channels) * per_row) +
                "); give a larger --memory-limit" + (fixed ? std::string(" or lower ranks") : std::string(" or --ranks")));
  // Whole Gram chunks (and whole texels): blocks then sum the Grams exactly as in memory.
  const Index whole = std::lcm(kGramChunk, channels);
  Index b = Index(rows);
  b = b >= whole ? b / whole * whole : b / channels * channels;
  p.block_rows = std::min(b, in.texels);
  p.block_bytes = double(p.block_rows) * per_row;
  return p;
}

RowRange process_slab(Index texels, int channels, int rank, int size) {
  if (size < 1 || rank < 0 || rank >= size) throw Error("process " + std::to_string(rank) + " of " + std::to_string(size));
  const Index c = std::max(1, channels);
  Index unit = std::lcm(kGramChunk, c);
  if ((texels + unit - 1) / unit < size) unit = c;
  const Index units = (texels + unit - 1) / unit;
  const Index first = std::min(texels, units * rank / size * unit), end = std::min(texels, units * (rank + 1) / size * unit);
  return {first, end - first};
}

}  // namespace btfkit::model
