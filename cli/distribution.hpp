#pragma once
// The processes a command runs in. `btfkit` is one process; `btfkit-mpi` started by mpirun is
// every process of MPI_COMM_WORLD (cli/mpi/distribution_mpi.cpp), and `btfkit build` then splits
// the tensor's texel rows between them (docs/model-performance.md, "Across machines: MPI").
#include <cstddef>
#include <functional>
#include <vector>

namespace btfkit::cli {

struct Distribution {
  int rank = 0, size = 1;
  int local_size = 1;  // processes on this machine: they share its memory
  // Makes values[0 .. n) the sum over all processes, on every process (MPI_Allreduce).
  std::function<void(double* values, std::size_t n)> sum;
  // On the first process, process r's `mine` (counts[r] values) lands at all + offsets[r];
  // `all` is not used elsewhere (MPI_Gatherv).
  std::function<void(const float* mine, float* all, const std::vector<int>& counts, const std::vector<int>& offsets)> gather;
  // Ends every process with `code` (MPI_Abort): one process's error must not leave the others
  // waiting in a sum forever.
  std::function<void(int code)> abort;
};

// Set up on the first call (MPI_Init for btfkit-mpi; MPI_Finalize at exit). main calls it first.
const Distribution& distribution();

}  // namespace btfkit::cli
