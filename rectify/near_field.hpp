#pragma once
// How much a near LED's light varies over the sample: the direction to the LED seen from the
// sample's corners and edges against the one from its centre, and the irradiance fall-off
// (cos / r^2). A dome a few sample-widths away is not a distant light: under a 300 mm dome a
// 40 mm sample sees each LED's direction change by about +-4 degrees.
#include <Eigen/Core>

#include "core/board.hpp"

namespace btfkit::rectify {

struct NearFieldSpread {
  double direction_deg = 0;    // largest angle between a point's direction to the LED and the centre's
  double irradiance_ratio = 1; // largest over smallest cos / r^2 (1 = uniform)
};

// Over the sample rectangle's centre, corners and edge midpoints (the extremes of both, for an LED
// above the plane). An LED at or below the plane gives irradiance_ratio infinity.
NearFieldSpread near_field_spread(const Eigen::Vector3d& light_pos_mm, const RectMm& sample);

}  // namespace btfkit::rectify
