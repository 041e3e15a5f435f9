#pragma once
// A small model for the renderer's tests: a random tensor's TensorTextures at full rank over
// sampled directions that include the normal (0, 0, 1) as a view and a light.
#include "model/model_file.hpp"
#include "render/renderer.hpp"
#include "sim/hemisphere.hpp"
#include "sim/random.hpp"

namespace btfkit::test {

inline model::Model render_test_model(int width, int height, model::Index texel_rank = 0) {
  model::Model m;
  m.width = width, m.height = height, m.channels = 3;
  m.light_dirs = sim::ring_directions(sim::auto_rings(9, 70));
  m.view_dirs = sim::ring_directions(sim::auto_rings(7, 65));
  model::Tensor D({model::Index(width) * height * 3, 9, 7});
  for (model::Index k = 0; k < D.size(); ++k)
    D.data()[k] = float(0.5 + 0.15 * sim::standard_normal(std::uint64_t(k) * 7 + 3));
  model::DecompositionOptions o;
  o.illum_rank = 6, o.view_rank = 5, o.texel_rank = texel_rank;
  m.tt = model::decompose(D, o);
  return m;
}

// An orthographic camera looking straight down at the plane, texture upright, the plane's side
// filling the view.
inline render::CameraSpec head_on() {
  render::CameraSpec c;
  c.eye = {0, 0, 2};
  c.up = Eigen::Vector3d::UnitY();
  c.orthographic = true;
  c.ortho_height = 1;
  return c;
}

}  // namespace btfkit::test
