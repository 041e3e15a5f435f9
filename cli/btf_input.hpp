#pragma once
// What `btfkit build` and `btfkit eval` read: a rectified set (btfkit rectify's output) or a
// folder in the Bonn BTF layout or a downloaded Bonn .zip (read in place), as a data tensor.
#include <filesystem>
#include <optional>
#include <string>

#include "model/btf_data.hpp"
#include "rectify/view_directions.hpp"

namespace btfkit::cli {

struct BtfInputOptions {
  TransferCurve transfer = Transfer::Auto;  // Bonn images: sRGB for 8-bit files (their JPEGs are)
  int threads = 0;
  // Rectified sets: each view's direction from the measured poses (the mean over its images) or
  // the session's nominal one (rectify/view_directions.hpp). Bonn data has only its file names'.
  rectify::DirectionSource directions = rectify::DirectionSource::Measured;
  // Rectified sets: only the images taken at this turntable angle (degrees).
  std::optional<double> turntable_angle;
  // Rectified sets: model a set whose rectification stopped before every image of its source was
  // done (otherwise refused, naming the views and lights missing).
  bool allow_incomplete = false;
};

// `kind` receives "rectified set", "Bonn folder" or "Bonn zip". Throws with a clear message otherwise.
// `view_directions`, if given, receives how a rectified set's view directions were found (left
// empty, with no views, for Bonn data).
model::BtfData load_btf_input(const std::filesystem::path& input, const BtfInputOptions& o, std::string& kind,
                              rectify::ModelViewDirections* view_directions = nullptr);

}  // namespace btfkit::cli
