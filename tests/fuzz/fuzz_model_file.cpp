// libFuzzer target: the model-file reader (model/model_file.cpp). Every input is a .btfm file;
// load_model must refuse it with btfkit::Error or return a model that saves and loads again to
// the same arrays (a reader that accepts what its own writer cannot reproduce is a finding too).
#include <cstdint>
#include <cstdio>
#include <cstdlib>

#include "model/model_file.hpp"
#include "tests/fuzz/fuzz_support.hpp"

using namespace btfkit;

namespace {
bool same(const Eigen::MatrixXf& a, const Eigen::MatrixXf& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() && (a.size() == 0 || a == b);
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, size_t size) {
  fuzz::clear_scratch();
  const auto path = fuzz::write_scratch("input.btfm", {reinterpret_cast<const char*>(data), size});
  fuzz::expect_clean("load_model", [&] {
    const model::Model m = model::load_model(path);
    const auto again_path = fuzz::scratch_dir() / "again.btfm";
    model::save_model(again_path, m);
    const model::Model again = model::load_model(again_path);
    if (again.width != m.width || again.height != m.height || again.channels != m.channels ||
        again.tt.basis.shape() != m.tt.basis.shape() || again.tt.basis.values() != m.tt.basis.values() ||
        !same(again.tt.U_illum, m.tt.U_illum) || !same(again.tt.U_view, m.tt.U_view) ||
        !same(again.tt.U_texel, m.tt.U_texel) ||
        again.light_dirs != m.light_dirs || again.view_dirs != m.view_dirs) {
      std::fprintf(stderr, "btfkit fuzz: a loaded model does not survive save and load\n");
      std::abort();
    }
  });
  return 0;
}
