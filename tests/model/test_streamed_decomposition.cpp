// Out of core: decompose_streamed reading D block by block builds the model decompose() builds
// from D in memory, for each method and rank choice, whatever the block size.
#include <cmath>

#include <catch2/catch.hpp>

#include "model/tensortextures.hpp"
#include "support/random_tensor.hpp"
#include "support/temp_dir.hpp"

using namespace btfkit;
using namespace btfkit::model;

namespace {

// Multilinear rank (., 3, 2) plus noise, 9 lights and 7 views, 3 x 4096 + 301 texel rows.
constexpr Index kRows = 3 * 4096 + 301;
Tensor noisy_low_rank() {
  const Tensor G = test::random_tensor({kRows, 3, 2}, 11);
  Tensor D = mode_product(mode_product(G, test::random_matrix(9, 3, 12), 1), test::random_matrix(7, 2, 13), 2);
  const Tensor N = test::random_tensor(D.shape(), 14);
  for (Index k = 0; k < D.size(); ++k) D.data()[k] += float(0.05 * N.data()[k]);
  return D;
}

// The subspaces agree (signs of singular vectors are arbitrary): ||U U^T - W W^T||.
double subspace_gap(const MatrixXf& U, const MatrixXf& W) {
  return (U * U.transpose() - W * W.transpose()).norm();
}

// ||A - B|| / ||B|| with B's columns' signs matched through the mode matrices: compares the
// reconstructions, which do not depend on the signs.
double reconstruction_gap(const TensorTextures& a, const TensorTextures& b) { return relative_error(reconstruct(a), reconstruct(b)); }

}  // namespace

TEST_CASE("out of core, block by block, the model is the in-memory one", "[model][tensortextures][streamed]") {
  const Tensor D = noisy_low_rank();
  struct Case {
    const char* name;
    DecompositionOptions o;
  };
  std::vector<Case> cases;
  auto add = [&](const char* name, Method m, Index rl, Index rv, double target = 0, Index rt = 0) {
    DecompositionOptions o;
    o.method = m;
    o.illum_rank = rl;
    o.view_rank = rv;
    o.target_error = target;
    o.texel_rank = rt;
    cases.push_back({name, o});
  };
  add("sthosvd, views first", Method::StHosvd, 3, 2);  // 7/2 > 9/3
  add("sthosvd, lights first", Method::StHosvd, 2, 2);  // 9/2 > 7/2
  add("hosvd", Method::Hosvd, 3, 2);
  add("sthosvd, ranks from a target error", Method::StHosvd, 0, 0, 0.06);
  add("sthosvd, texel mode truncated", Method::StHosvd, 3, 2, 0, 5);
  for (const Case& c : cases) {
    // Blocks of whole 4096-row Gram chunks sum exactly the float partial Grams decompose() sums
    // (only the order of the double sums differs); other blocks cut the chunks elsewhere, which
    // changes the float rounding of the Grams (about 1e-7 of the largest eigenvalue).
    for (Index block_rows : {Index(16384), Index(8192), Index(4096), Index(1000), Index(7)}) {
      INFO(c.name << ", blocks of " << block_rows << " rows");
      const bool whole_chunks = block_rows % 4096 == 0;
      const double sv_margin = whole_chunks ? 1e-9 : 1e-4, gap = whole_chunks ? 1e-5 : 1e-3;
      const TensorTextures mem = decompose(D, c.o);
      TensorBlockSource source(D);
      std::vector<int> passes_seen;
      Index rows_reported = 0;
      StreamingOptions s;
      s.block_rows = block_rows;
      s.progress = [&](int pass, int passes, const std::string&, Index done) {
        if (passes_seen.empty() || passes_seen.back() != pass) passes_seen.push_back(pass);
        CHECK(passes == (c.o.method == Method::Hosvd ? 2 : 3));
        rows_reported = done;
      };
      const TensorTextures ooc = decompose_streamed(source, c.o, s);
      CHECK(passes_seen == (c.o.method == Method::Hosvd ? std::vector<int>{1, 2} : std::vector<int>{1, 2, 3}));
      CHECK(rows_reported == D.dim(0));
      REQUIRE(ooc.U_illum.cols() == mem.U_illum.cols());
      REQUIRE(ooc.U_view.cols() == mem.U_view.cols());
      REQUIRE(ooc.basis.shape() == mem.basis.shape());
      for (size_t k = 0; k < mem.illum_singular_values.size(); ++k)
        CHECK(ooc.illum_singular_values[k] ==
              Approx(mem.illum_singular_values[k]).epsilon(1e-9).margin(sv_margin * mem.illum_singular_values[0]));
      for (size_t k = 0; k < mem.view_singular_values.size(); ++k)
        CHECK(ooc.view_singular_values[k] ==
              Approx(mem.view_singular_values[k]).epsilon(1e-9).margin(sv_margin * mem.view_singular_values[0]));
      CHECK(subspace_gap(ooc.U_illum, mem.U_illum) < gap);
      CHECK(subspace_gap(ooc.U_view, mem.U_view) < gap);
      CHECK(ooc.relative_error == Approx(mem.relative_error).epsilon(whole_chunks ? 1e-6 : 1e-3));
      CHECK(reconstruction_gap(ooc, mem) < gap);
      // And it is a model of D: its error is the brute-force one.
      CHECK(relative_error(reconstruct(ooc), D) == Approx(ooc.relative_error).epsilon(1e-3));
    }
  }
}

TEST_CASE("out of core: pass 3 reading pass 2's projections from a scratch file builds the same floats", "[model][tensortextures][streamed]") {
  const Tensor D = noisy_low_rank();
  test::TempDir dir("projection-scratch");
  for (const auto& [rl, rv] : {std::pair<Index, Index>{3, 2}, {2, 2}, {9, 7}}) {  // views first, lights first, all
    for (const Index block_rows : {Index(8192), Index(1000)}) {
      INFO("ranks " << rl << " x " << rv << ", blocks of " << block_rows << " rows");
      DecompositionOptions o;
      o.illum_rank = rl;
      o.view_rank = rv;
      TensorBlockSource source(D);
      StreamingOptions s;
      s.block_rows = block_rows;
      const TensorTextures again = decompose_streamed(source, o, s);
      s.scratch_dir = dir.path;
      Index last_pass = 0, rows_in_last = 0;
      s.progress = [&](int pass, int, const std::string&, Index done) {
        last_pass = pass;
        rows_in_last = done;
      };
      const TensorTextures kept = decompose_streamed(source, o, s);
      CHECK(last_pass == 3);
      CHECK(rows_in_last == D.dim(0));
      REQUIRE(kept.basis.shape() == again.basis.shape());
      CHECK(kept.basis.values() == again.basis.values());  // the same floats, not merely close
      CHECK(kept.U_illum == again.U_illum);
      CHECK(kept.U_view == again.U_view);
      // The residual is summed in two orthogonal parts here (D against its first projection in
      // pass 2, that against the model in pass 3), so only to rounding (full ranks: rounding alone).
      CHECK(kept.relative_error == Approx(again.relative_error).epsilon(1e-6).margin(1e-7));
      CHECK(relative_error(reconstruct(kept), D) == Approx(kept.relative_error).epsilon(1e-4).margin(1e-7));
      CHECK(std::filesystem::is_empty(dir.path));  // the scratch file was never visible, and is gone
    }
  }
}

TEST_CASE("out of core: HOOI, and a model larger than its share of the memory, are refused", "[model][tensortextures][streamed]") {
  const Tensor D = noisy_low_rank();
  TensorBlockSource source(D);
  DecompositionOptions o;
  o.method = Method::Hooi;
  CHECK_THROWS_WITH(decompose_streamed(source, o, {}), Catch::Contains("HOOI iterates over the data tensor"));
  o.method = Method::StHosvd;
  o.illum_rank = 3;
  o.view_rank = 2;
  StreamingOptions s;
  s.max_basis_bytes = kRows * 3 * 2 * 4 - 1;
  CHECK_THROWS_WITH(decompose_streamed(source, o, s), Catch::Contains("the model at ranks 3 x 2 takes"));
  s.max_basis_bytes = kRows * 3 * 2 * 4;
  CHECK(decompose_streamed(source, o, s).basis.size() == kRows * 3 * 2);
}
