#pragma once
// Seeded Gaussian tensors and matrices for the model tests.
#include <cstdint>
#include <vector>

#include "model/tensor.hpp"
#include "sim/random.hpp"

namespace btfkit::test {

inline model::Tensor random_tensor(std::vector<model::Index> shape, std::uint64_t seed) {
  model::Tensor t(std::move(shape));
  for (model::Index k = 0; k < t.size(); ++k)
    t.data()[k] = float(sim::standard_normal(sim::hash_combine(seed, std::uint64_t(k))));
  return t;
}

inline model::MatrixXf random_matrix(model::Index rows, model::Index cols, std::uint64_t seed) {
  model::MatrixXf m(rows, cols);
  for (model::Index k = 0; k < m.size(); ++k) m.data()[k] = float(sim::standard_normal(sim::hash_combine(seed, std::uint64_t(k))));
  return m;
}

}  // namespace btfkit::test
