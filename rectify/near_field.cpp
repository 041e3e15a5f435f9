#include "rectify/near_field.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Geometry>

#include "core/radiometry_model.hpp"

namespace btfkit::rectify {

NearFieldSpread near_field_spread(const Eigen::Vector3d& light, const RectMm& s) {
  const double cx = 0.5 * (s.x0 + s.x1), cy = 0.5 * (s.y0 + s.y1);
  const Eigen::Vector3d centre_dir = (light - Eigen::Vector3d(cx, cy, 0)).normalized();
  NearFieldSpread out;
  double lo = std::numeric_limits<double>::infinity(), hi = 0;
  for (double x : {s.x0, cx, s.x1})
    for (double y : {s.y0, cy, s.y1}) {
      const Eigen::Vector3d d = (light - Eigen::Vector3d(x, y, 0)).normalized();
      out.direction_deg = std::max(out.direction_deg, std::atan2(d.cross(centre_dir).norm(), d.dot(centre_dir)) * 180 / M_PI);
      const double e = near_field_factor(light, {x, y});
      lo = std::min(lo, e), hi = std::max(hi, e);
    }
  out.irradiance_ratio = lo > 0 ? hi / lo : std::numeric_limits<double>::infinity();
  return out;
}

}  // namespace btfkit::rectify
