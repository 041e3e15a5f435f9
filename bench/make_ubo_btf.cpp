// Writes a synthetic UBO2014 .btf file (tests/support/ubo_btf_writer.hpp: random half-float
// factors, colour model 0) for the MPI and out-of-core benchmarks (bench/mpi_scaling.sh):
//   build/bench/make_ubo_btf FILE [views lights width height components]
// The default, 81 x 81 directions of 256 x 256 texels at 8 components a channel, decodes to the
// UBO2003 size (5.2 GB) from a file of 3.5 MB.
#include <cstdio>
#include <string>

#include "tests/support/ubo_btf_writer.hpp"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: make_ubo_btf FILE [views lights width height components]\n");
    return 2;
  }
  auto arg = [&](int i, unsigned fallback) { return argc > i ? unsigned(std::stoul(argv[i])) : fallback; };
  const unsigned views = arg(2, 81), lights = arg(3, 81), width = arg(4, 256), height = arg(5, 256), nc = arg(6, 8);
  const std::uint8_t half_floats = 2;
  btfkit::test::write_ubo_btf(argv[1], btfkit::test::random_ubo_spec(views, lights, width, height,
                                                                     {{half_floats, nc}, {half_floats, nc}, {half_floats, nc}}, 0, 1));
  std::printf("make_ubo_btf: %u x %u directions of %ux%u texels, %u components a channel -> %s\n", views, lights, width,
              height, nc, argv[1]);
  return 0;
}
