// `btfkit-mpi`: the processes of MPI_COMM_WORLD (Open MPI from Debian; cli/distribution.hpp).
#include <mpi.h>

#include <cstdio>
#include <cstdlib>
#include <limits>
#include <stdexcept>
#include <vector>

#include "cli/distribution.hpp"

namespace btfkit::cli {
namespace {

void check(int code, const char* what) {
  if (code == MPI_SUCCESS) return;
  char text[MPI_MAX_ERROR_STRING];
  int length = 0;
  MPI_Error_string(code, text, &length);
  std::fprintf(stderr, "btfkit-mpi: error: %s: %.*s\n", what, length, text);
  MPI_Abort(MPI_COMM_WORLD, 1);
}

int to_int(std::size_t n) {
  if (n > std::size_t(std::numeric_limits<int>::max())) throw std::length_error("btfkit-mpi: a message over 2^31 values");
  return int(n);
}

Distribution make() {
  int initialised = 0;
  MPI_Initialized(&initialised);
  if (!initialised) {
    check(MPI_Init(nullptr, nullptr), "MPI_Init");
    std::atexit([] {
      int finalised = 0;
      MPI_Finalized(&finalised);
      if (!finalised) MPI_Finalize();
    });
  }
  Distribution d;
  MPI_Comm_rank(MPI_COMM_WORLD, &d.rank);
  MPI_Comm_size(MPI_COMM_WORLD, &d.size);
  MPI_Comm local;
  check(MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, d.rank, MPI_INFO_NULL, &local), "MPI_Comm_split_type");
  MPI_Comm_size(local, &d.local_size);
  MPI_Comm_free(&local);
  d.sum = [](double* values, std::size_t n) {
    check(MPI_Allreduce(MPI_IN_PLACE, values, to_int(n), MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD), "MPI_Allreduce");
  };
  d.gather = [rank = d.rank](const float* mine, float* all, const std::vector<int>& counts, const std::vector<int>& offsets) {
    check(MPI_Gatherv(mine, counts.at(std::size_t(rank)), MPI_FLOAT, all, counts.data(), offsets.data(), MPI_FLOAT, 0,
                      MPI_COMM_WORLD),
          "MPI_Gatherv");
  };
  d.abort = [](int code) { MPI_Abort(MPI_COMM_WORLD, code); };
  return d;
}

}  // namespace

const Distribution& distribution() {
  static const Distribution d = make();
  return d;
}

}  // namespace btfkit::cli
