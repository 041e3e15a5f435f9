// The model's error and HOOI at errors where float rounding matters: a tensor whose HOOI gain
// over ST-HOSVD is a few 1e-4 of the error (the size of the gain on real BTFs), HOOI against an
// independent HOOI in double, and every reported relative_error against the brute-force residual.
#include <cmath>

#include <catch2/catch.hpp>

#include "model/tensortextures.hpp"
#include "model/tucker_residual.hpp"
#include "support/hooi_reference.hpp"
#include "support/random_tensor.hpp"
#include "support/temp_dir.hpp"

using namespace btfkit;
using namespace btfkit::model;

namespace {

// A sum of 12 rank-one terms t (x) a_k (x) b_k with non-orthogonal factors whose scales decay by
// `decay` per term, plus Gaussian noise: truncated at 8 x 8, the modes are coupled, so that the
// best illumination basis depends on the view basis (where HOOI gains over ST-HOSVD).
Tensor coupled(double noise, double decay) {
  constexpr Index T = 1728, L = 40, V = 40, R = 12;
  Tensor G({T, R, R});
  const Tensor g = test::random_tensor({T, R}, 5);
  for (Index t = 0; t < T; ++t)
    for (Index k = 0; k < R; ++k) G.at({t, k, k}) = g.at({t, k});
  MatrixXf A = test::random_matrix(L, R, 6), B = test::random_matrix(V, R, 7);
  for (Index k = 0; k < R; ++k) {
    A.col(k) *= float(std::pow(decay, double(k)));
    B.col(k) *= float(std::pow(decay, double(k)));
  }
  Tensor D = mode_product(mode_product(G, A, 1), B, 2);
  const Tensor N = test::random_tensor(D.shape(), 8);
  for (Index k = 0; k < D.size(); ++k) D.data()[k] += float(noise * N.data()[k]);
  return D;
}

DecompositionOptions ranks_8x8(Method method) {
  DecompositionOptions o;
  o.method = method;
  o.illum_rank = 8;
  o.view_rank = 8;
  return o;
}

}  // namespace

TEST_CASE("HOOI reaches a double-precision HOOI's answer where its gain over ST-HOSVD is 3e-4 of the error", "[model][hooi]") {
  const Tensor D = coupled(0.01, 0.5);
  const test::HooiReference ref = test::hooi_reference(D, 8, 8);
  const TensorTextures st = decompose(D, ranks_8x8(Method::StHosvd));
  const TensorTextures h = decompose(D, ranks_8x8(Method::Hooi));
  INFO("reference " << ref.relative_error << " after " << ref.sweeps << " sweeps; ST-HOSVD " << st.relative_error
                    << "; HOOI " << h.relative_error << " after " << h.hooi_errors.size() << " sweeps");
  const double gain = st.relative_error - ref.relative_error;
  REQUIRE(gain > 2e-4 * ref.relative_error);  // the data are what the test is about
  CHECK(h.hooi_converged);
  // Within 1% of the gain of the reference's answer (the error before this fix stopped at 75% of it).
  CHECK(std::abs(h.relative_error - ref.relative_error) < 0.01 * gain);
  const double brute = test::projection_residual(D, h.U_illum.cast<double>(), h.U_view.cast<double>());
  CHECK(h.relative_error == Approx(brute).epsilon(1e-6));
  CHECK(h.relative_error == Approx(relative_error(reconstruct(h), D)).epsilon(1e-6));
  REQUIRE(!h.hooi_errors.empty());
  CHECK(h.hooi_errors.back() == h.relative_error);
  for (size_t k = 1; k < h.hooi_errors.size(); ++k) CHECK(h.hooi_errors[k] <= h.hooi_errors[k - 1]);
}

TEST_CASE("every method's relative_error is the brute-force residual to 1e-4, at errors of 1e-3 to 1e-2", "[model][hooi]") {
  for (double noise : {0.001, 0.01}) {
    const Tensor D = coupled(noise, 0.7);
    for (Method method : {Method::Hosvd, Method::StHosvd, Method::Hooi}) {
      for (Index texel_rank : {Index(0), Index(40)}) {
        DecompositionOptions o = ranks_8x8(method);
        o.texel_rank = texel_rank;
        const TensorTextures m = decompose(D, o);
        const double brute = relative_error(reconstruct(m), D);
        INFO("noise " << noise << ", method " << int(method) << ", texel rank " << texel_rank << ": reported "
                      << m.relative_error << ", brute force " << brute);
        CHECK(m.relative_error == Approx(brute).epsilon(1e-4));
      }
    }
  }
}

TEST_CASE("out of core, the relative_error is the brute-force residual too, with and without the scratch file", "[model][hooi][streamed]") {
  const Tensor D = coupled(0.001, 0.7);
  test::TempDir dir;
  for (bool scratch : {false, true}) {
    for (Method method : {Method::Hosvd, Method::StHosvd}) {
      TensorBlockSource source(D);
      StreamingOptions s;
      s.block_rows = 500;  // four blocks, the last one short
      if (scratch) s.scratch_dir = dir.path;
      const TensorTextures m = decompose_streamed(source, ranks_8x8(method), s);
      const double brute = relative_error(reconstruct(m), D);
      INFO((scratch ? "scratch file" : "no scratch file") << ", method " << int(method) << ": reported " << m.relative_error
                                                         << ", brute force " << brute);
      CHECK(m.relative_error == Approx(brute).epsilon(1e-4));
    }
  }
}

TEST_CASE("the energy route to the residual: corrected for mode matrices that are not quite orthonormal", "[model][hooi]") {
  const Tensor D = coupled(0.05, 0.7);
  const TensorTextures m = decompose(D, ranks_8x8(Method::StHosvd));
  const double total = sum_of_squares(D);
  // Mode matrices 1e-4 off orthonormal (float ones are ~1e-7 off): C = D x U^T of those.
  const MatrixXf Ul = m.U_illum * 1.0001f, Uv = m.U_view * 1.0001f;
  const Tensor C = mode_product(mode_product(D, Ul.transpose(), 1), Uv.transpose(), 2);
  const double direct = residual_squares(D, C, Ul, Uv);
  INFO("direct " << direct / total << ", uncorrected " << (total - sum_of_squares(C)) / total);
  CHECK(energy_residual_squares(total, C, Ul, Uv) == Approx(direct).epsilon(1e-3));
  CHECK(std::abs(total - sum_of_squares(C) - direct) > 0.05 * direct);  // the correction is what matters
  // And the direct residual is the brute force one.
  CHECK(std::sqrt(residual_squares(D, m.basis, m.U_illum, m.U_view) / total) ==
        Approx(relative_error(reconstruct(m), D)).epsilon(1e-6));
}
