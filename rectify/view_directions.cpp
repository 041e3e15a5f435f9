#include "rectify/view_directions.hpp"

#include <algorithm>

#include "core/error.hpp"
#include "rectify/pose.hpp"

namespace btfkit::rectify {

DirectionSource parse_direction_source(const std::string& name) {
  if (name == "measured") return DirectionSource::Measured;
  if (name == "nominal") return DirectionSource::Nominal;
  throw Error("directions must be \"measured\" or \"nominal\", not '" + name + "'");
}

const char* direction_source_name(DirectionSource s) { return s == DirectionSource::Measured ? "measured" : "nominal"; }

ModelViewDirections model_view_directions(const std::vector<RectifiedRecord>& records, DirectionSource source) {
  ModelViewDirections out;
  out.source = source;
  std::vector<const RectifiedRecord*> used;
  int views = 0;
  for (const auto& r : records) {
    const FrameContext& c = r.context;
    if (!c.view || !c.view_dir || (c.light && *c.light < 0)) continue;
    if (*c.view < 0) throw Error("rectified record " + std::to_string(r.index) + ": negative view index");
    views = std::max(views, *c.view + 1);
  }
  out.views.resize(size_t(views));
  std::vector<Eigen::Vector3d> measured_sum(size_t(views), Eigen::Vector3d::Zero());
  std::vector<Eigen::Vector3d> rejected_nominal(size_t(views), Eigen::Vector3d::Zero());
  for (int v = 0; v < views; ++v) out.views[size_t(v)].view = v;
  for (const auto& r : records) {
    const FrameContext& c = r.context;
    if (!c.view || !c.view_dir || (c.light && *c.light < 0)) continue;
    if (r.accepted) used.push_back(&r);
    else rejected_nominal[size_t(*c.view)] += *c.view_dir;
  }
  for (const RectifiedRecord* r : used) {
    const size_t v = size_t(*r->context.view);
    ViewDirectionEstimate& e = out.views[v];
    ++e.images;
    e.nominal += *r->context.view_dir;
    if (const auto m = r->measured_view_dir()) {
      ++e.measured;
      measured_sum[v] += *m;
    } else {
      ++out.without_pose;
    }
  }
  out.images = long(used.size());
  for (auto& e : out.views) {
    if (e.images == 0) {  // every image of the view rejected: the model fills it; its nominal direction
      if (rejected_nominal[size_t(e.view)].norm() > 0) e.dir = e.nominal = rejected_nominal[size_t(e.view)].normalized();
      continue;
    }
    e.nominal.normalize();
    const Eigen::Vector3d mean = e.measured ? Eigen::Vector3d(measured_sum[size_t(e.view)].normalized()) : e.nominal;
    if (e.measured) e.from_nominal_deg = angle_deg(mean, e.nominal);
    e.fell_back = source == DirectionSource::Measured && e.measured == 0;
    out.views_fell_back += e.fell_back;
    e.dir = source == DirectionSource::Measured ? mean : e.nominal;
  }
  for (const RectifiedRecord* r : used)
    if (const auto m = r->measured_view_dir()) {
      ViewDirectionEstimate& e = out.views[size_t(*r->context.view)];
      e.spread_deg = std::max(e.spread_deg, angle_deg(*m, measured_sum[size_t(e.view)].normalized()));
      out.max_spread_deg = std::max(out.max_spread_deg, e.spread_deg);
    }
  return out;
}

}  // namespace btfkit::rectify
