#pragma once
// Whether a build fits in memory, and if not the size of the blocks an out-of-core build reads
// (btfkit build --memory-limit, --out-of-core; docs/model-performance.md). Estimates from the
// sizes alone, before anything is read:
// - in memory: the tensor, a quarter more for the partial projection of ST-HOSVD, the model;
// - out of core: per texel row of a block, the block itself, its partial projection (at most as
//   large) and its rows of the model; besides, the model T and 16 bytes per texel row (the
//   scratch file's means), the process as it stands, and a margin.
#include <cstdint>
#include <string>

#include "model/tensortextures.hpp"
#include "model/texel_block_source.hpp"

namespace btfkit::model {

struct MemoryPlan {
  bool out_of_core = false;
  Index block_rows = 0;           // out of core: texel rows per block
  double in_memory_bytes = 0;     // the estimate for building in memory
  double block_bytes = 0;         // out of core: the memory of one block and its products
  double model_share_bytes = 0;   // out of core: what the model T may take (StreamingOptions)
};

struct MemoryPlanInput {
  Index texels = 0, lights = 0, views = 0;  // of the data tensor (texels = texel rows)
  int channels = 1;                          // blocks hold whole texels
  DecompositionOptions decomposition;
  double memory_limit = 0;      // bytes the whole process may use
  bool force_out_of_core = false;
  double resident_bytes = 0;    // the process now (libraries, the input's description)
  // Rows of T this process holds at the end, when not `texels`: the first process of an MPI
  // build gathers every process's rows (0: texels).
  Index model_texels = 0;
};

// The texel rows process `rank` of `size` builds in an MPI build: consecutive slabs of whole
// 4096-row Gram chunks and whole texels (so the summed Grams are those of one process), as even
// as that allows; with fewer chunks than processes, whole texels. Some slabs may be empty.
RowRange process_slab(Index texels, int channels, int rank, int size);

// Throws btfkit::Error when even an out-of-core build cannot stay under the limit, saying how
// much it would need.
MemoryPlan plan_memory(const MemoryPlanInput& in);

}  // namespace btfkit::model
