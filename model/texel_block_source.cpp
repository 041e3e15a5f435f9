#include "model/texel_block_source.hpp"

#include <algorithm>
#include <string>

#include "core/error.hpp"

namespace btfkit::model {

void TensorBlockSource::read(Index first, Tensor& block) {
  const Index rows = block.dim(0), T = D_.dim(0), cells = D_.dim(1) * D_.dim(2);
  if (first < 0 || first + rows > T || block.dim(1) != D_.dim(1) || block.dim(2) != D_.dim(2))
    throw Error("TensorBlockSource: rows " + std::to_string(first) + " to " + std::to_string(first + rows) +
                " are not a block of the tensor");
  for (Index c = 0; c < cells; ++c)
    std::copy_n(D_.data() + c * T + first, rows, block.data() + c * rows);
}

void SlabBlockSource::read(Index first, Tensor& block) {
  if (first < 0 || first + block.dim(0) > rows_)
    throw Error("SlabBlockSource: rows " + std::to_string(first) + " to " + std::to_string(first + block.dim(0)) +
                " are not in the slab of " + std::to_string(rows_));
  whole_.read(first_ + first, block);
}

}  // namespace btfkit::model
