#pragma once
// Completing a (light, view) grid that was not fully sampled, by an iterated low-rank fit: the
// missing cells start from the texel means, the TensorTextures model is fitted, its
// reconstruction of the missing cells replaces them, and so on until they change by less than a
// tolerance. A turntable session needs it: its lights (an LED at one angle) are seen only by the
// views at the same angle, 1 / angles of the grid. The core tensor is shared by every texel, so
// the cells no image saw are tied to those seen through it (docs/model.md).
#include <vector>

#include "model/tensor.hpp"

namespace btfkit::model {

struct GridCompletionOptions {
  int max_iterations = 200;
  // Stop when the missing cells change by less than this (RMS change over the RMS of the data).
  double tolerance = 1e-4;
  // Ranks of the fit. 0: the most the sampling identifies, the fewest lights any view saw and the
  // fewest views any light was seen by (a higher rank is free to fit the missing cells to anything).
  Index illum_rank = 0, view_rank = 0;
  void validate() const;  // throws Error
};

struct GridCompletionReport {
  long cells = 0, missing_cells = 0;
  Index illum_rank = 0, view_rank = 0;  // used
  std::vector<double> changes;          // per iteration, as the tolerance measures it
  bool converged = false;
};

// D: texels x lights x views with its missing cells (present[light + lights * view] == 0) filled
// already (assemble_btf fills them with the texel means). Completes them in place. Throws Error,
// before any work, naming a light or view that no image saw (nothing to complete it from), or when
// the sampled cells fall into groups that share no light and no view (a turntable's angles with no
// direction in common): between such groups a model cannot tell the lights' brightness from the
// views', so the missing cells are not determined.
GridCompletionReport complete_grid(Tensor& D, const std::vector<char>& present, const GridCompletionOptions& options = {});

}  // namespace btfkit::model
