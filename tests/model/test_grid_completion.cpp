// Completing a grid sampled as a turntable samples it (each light seen only by the views at its
// angle) against the full tensor it was cut from: a low-rank tensor is recovered, far better than
// the texel means the cells start from; lights or views that no image saw are refused.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>

#include "core/error.hpp"
#include "model/grid_completion.hpp"
#include "support/random_tensor.hpp"

using namespace btfkit;
using namespace btfkit::model;
using Catch::Matchers::Contains;

namespace {

// Lights and views in `angles` blocks of `lights` and `views`; cell (l, v) sampled when their
// blocks agree.
// With `axis_view`, one more view (the last) sees every light: a camera on the turntable's axis,
// whose direction is the same at every angle.
std::vector<char> turntable_pattern(Index lights, Index views, Index angles, bool axis_view) {
  const Index L = lights * angles, V = views * angles + (axis_view ? 1 : 0);
  std::vector<char> present(size_t(L * V), 0);
  for (Index v = 0; v < V; ++v)
    for (Index l = 0; l < L; ++l) present[size_t(l + L * v)] = v == views * angles || l / lights == v / views;
  return present;
}

// The RMS of the missing cells' difference from the truth, over the RMS of the truth.
double missing_error(const Tensor& D, const Tensor& truth, const std::vector<char>& present) {
  const Index T = D.dim(0);
  double sq = 0, ref = 0;
  for (size_t cell = 0; cell < present.size(); ++cell) {
    if (present[cell]) continue;
    for (Index t = 0; t < T; ++t) {
      const double e = D.data()[Index(cell) * T + t] - truth.data()[Index(cell) * T + t];
      sq += e * e, ref += double(truth.data()[Index(cell) * T + t]) * truth.data()[Index(cell) * T + t];
    }
  }
  return std::sqrt(sq / ref);
}

// Fills the missing cells with the texel means over the present ones (as assemble_btf does).
void fill_with_means(Tensor& D, const std::vector<char>& present) {
  const Index T = D.dim(0);
  for (Index t = 0; t < T; ++t) {
    double s = 0;
    int n = 0;
    for (size_t cell = 0; cell < present.size(); ++cell)
      if (present[cell]) s += D.data()[Index(cell) * T + t], ++n;
    for (size_t cell = 0; cell < present.size(); ++cell)
      if (!present[cell]) D.data()[Index(cell) * T + t] = float(s / n);
  }
}

}  // namespace

TEST_CASE("grid completion recovers a low-rank tensor sampled as by a turntable", "[model][completion]") {
  // Ranks 3 (lights) and 2 (views); 2 angles of 4 lights and 3 views: a quarter... half the grid missing.
  const Index texels = 400, lights = 4, views = 3, angles = 2;
  Tensor truth = mode_product(mode_product(test::random_tensor({texels, 3, 2}, 1),
                                           test::random_matrix(lights * angles, 3, 2), 1),
                              test::random_matrix(views * angles + 1, 2, 3), 2);
  for (Index k = 0; k < truth.size(); ++k) truth.data()[k] += 5;  // a positive mean, as radiance has
  const std::vector<char> present = turntable_pattern(lights, views, angles, true);
  Tensor D = truth;
  fill_with_means(D, present);
  const double before = missing_error(D, truth, present);

  GridCompletionOptions o;
  o.illum_rank = 4;  // the true ranks are 3 + 1 and 2 + 1 with the mean
  o.view_rank = 3;
  const GridCompletionReport rep = complete_grid(D, present, o);
  const double after = missing_error(D, truth, present);
  CAPTURE(before, after, rep.changes.size());
  CHECK(rep.missing_cells == long(lights * views * angles * (angles - 1)));
  std::printf("completion: %zu iterations, missing cells' error %.2e (texel means: %.3f)\n", rep.changes.size(), after, before);
  CHECK(rep.converged);
  CHECK(after < 5e-3);
  CHECK(before > 0.1);
  // The observed cells are untouched.
  for (size_t cell = 0; cell < present.size(); ++cell)
    if (present[cell]) REQUIRE(D.data()[Index(cell) * texels] == truth.data()[Index(cell) * texels]);
  // By default the ranks are the most the sampling identifies: the lights and views per angle.
  Tensor E = truth;
  fill_with_means(E, present);
  const GridCompletionReport def = complete_grid(E, present, {});
  CHECK(def.illum_rank == lights);
  CHECK(def.view_rank == views + 1);  // every light is seen by its angle's views and the axis view
}

TEST_CASE("grid completion refuses angles that share no direction: their missing cells are not determined",
          "[model][completion]") {
  Tensor D({10, 8, 6}, 1.0f);
  const std::vector<char> present = turntable_pattern(4, 3, 2, false);
  CHECK_THROWS_WITH(complete_grid(D, present), Contains("fall into 2 groups that share no light and no view"));
}

TEST_CASE("grid completion refuses a light or view that no image saw", "[model][completion]") {
  Tensor D({10, 3, 2}, 1.0f);
  std::vector<char> present(6, 1);
  present[1] = present[1 + 3] = 0;  // light 1 in both views
  CHECK_THROWS_WITH(complete_grid(D, present), Contains("light 1 has no image in any view"));
  present.assign(6, 1);
  present[3] = present[4] = present[5] = 0;
  CHECK_THROWS_WITH(complete_grid(D, present), Contains("view 1 has no image under any light"));
}
