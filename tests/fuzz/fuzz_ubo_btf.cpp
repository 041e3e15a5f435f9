// libFuzzer target: the UBO2014 .btf reader (input/ubo_btf.cpp) and its decoding
// (input/ubo_btf_data.cpp). Every input is a .btf file; input::read_ubo_btf must refuse it with
// btfkit::Error or return factors of the sizes its header claims, and a file it accepts whose
// tensor is small decodes (or is refused) cleanly, to a tensor of the claimed shape.
#include <cstdint>
#include <cstdio>
#include <cstdlib>

#include "input/ubo_btf.hpp"
#include "input/ubo_btf_data.hpp"
#include "tests/fuzz/fuzz_support.hpp"

using namespace btfkit;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, size_t size) {
  fuzz::clear_scratch();
  const auto path = fuzz::write_scratch("input.btf", {reinterpret_cast<const char*>(data), size});
  fuzz::expect_clean("input::read_ubo_btf", [&] {
    const input::UboBtf btf = input::read_ubo_btf(path);
    for (const input::UboBtfChannel& c : btf.channels)
      if (c.U.size() != size_t(btf.angles()) * size_t(c.components) ||
          c.SxV.size() != size_t(btf.texels()) * size_t(c.components)) {
        std::fprintf(stderr, "btfkit fuzz: a channel's factors are not of the sizes the header claims\n");
        std::abort();
      }
    // A small file may describe a tensor of gigabytes (it is compressed): decode only small ones.
    if (double(btf.angles()) * double(btf.texels()) * double(btf.channels.size()) > double(1 << 22)) return;
    const model::BtfData d = input::assemble_ubo_btf(btf, 1);
    if (d.D.dim(0) != btf.texels() * long(btf.channels.size()) || d.D.dim(1) != btf.lights() ||
        d.D.dim(2) != btf.views()) {
      std::fprintf(stderr, "btfkit fuzz: the decoded tensor is not of the file's shape\n");
      std::abort();
    }
  });
  return 0;
}
