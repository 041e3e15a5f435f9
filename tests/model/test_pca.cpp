#include <catch2/catch.hpp>

#include "model/nmode_svd.hpp"
#include <Eigen/SVD>

#include "model/pca.hpp"
#include "sim/random.hpp"

using namespace btfkit;
using namespace btfkit::model;

TEST_CASE("PCA: the eigentextures of the talk, from the image Gram matrix", "[model][pca]") {
  Tensor D({400, 6, 4});
  for (Index k = 0; k < D.size(); ++k) D.data()[k] = float(sim::standard_normal(sim::hash_combine(5, std::uint64_t(k))));
  const Eigen::MatrixXd X = unfold(D, 0).cast<double>();  // texels x images
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(X);
  for (Index k : {1, 5, 24}) {
    const PcaModel p = fit_pca(D, k);
    INFO(k << " components");
    REQUIRE(p.singular_values.size() == 24);
    for (size_t i = 0; i < 24; ++i) CHECK(p.singular_values[i] == Approx(svd.singularValues()(Index(i))).epsilon(1e-4));
    // Eckart-Young: the error is the discarded singular values' energy, and it is what we get.
    double dropped = 0, total = 0;
    for (Index i = 0; i < 24; ++i) {
      total += std::pow(svd.singularValues()(i), 2);
      if (i >= k) dropped += std::pow(svd.singularValues()(i), 2);
    }
    CHECK(p.relative_error == Approx(std::sqrt(dropped / total)).margin(1e-4));
    CHECK(relative_error(reconstruct(p, D.shape()), D) == Approx(p.relative_error).margin(1e-4));
  }
  CHECK(pca_components_for_storage(400, 24, 424 * 5 + 3) == 5);
  CHECK(pca_components_for_storage(400, 24, 10) == 1);
}
