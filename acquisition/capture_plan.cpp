#include "acquisition/capture_plan.hpp"

#include <string>

#include "core/error.hpp"
#include "core/session.hpp"

namespace btfkit::acquisition {

void CapturePlan::validate() const {
  if (views.empty()) throw Error("capture plan: no views");
  if (lights < 0 || dark_frames < 0) throw Error("capture plan: negative light or dark-frame count");
  if (lights == 0 && dark_frames == 0) throw Error("capture plan: neither LEDs nor dark frames to take");
  if (exposures_us.empty()) throw Error("capture plan: the exposure bracket is empty");
  for (double e : exposures_us)
    if (!(e > 0)) throw Error("capture plan: exposure " + std::to_string(e) + " us is not positive");
  for (const auto& v : views)
    if (v.camera < 0) throw Error("capture plan: a view names camera " + std::to_string(v.camera));
  // Counted in floating point, so that no product overflows before it is compared.
  if (double(lights) > double(kMaxDirectionIndex) || double(views.size()) > double(kMaxDirectionIndex))
    throw Error("capture plan: more than " + std::to_string(kMaxDirectionIndex) + " lights or views");
  const double frames = double(views.size()) * (double(lights) + double(dark_frames)) * double(exposures_us.size());
  if (frames > double(kMaxFrameIndex))
    throw Error("capture plan: " + std::to_string(frames) + " frames, more than the " + std::to_string(kMaxFrameIndex) +
                " a session may hold");
}

std::vector<PlannedFrame> schedule(const CapturePlan& plan) {
  plan.validate();
  std::vector<PlannedFrame> out;
  out.reserve(static_cast<size_t>(plan.frame_count()));
  for (int v = 0; v < int(plan.views.size()); ++v) {
    auto add = [&](int light) {
      for (int e = 0; e < int(plan.exposures_us.size()); ++e)
        out.push_back({long(out.size()), v, light, e, plan.exposures_us[size_t(e)]});
    };
    for (int d = 0; d < plan.dark_frames; ++d) add(-1);
    for (int l = 0; l < plan.lights; ++l) add(l);
  }
  return out;
}

}  // namespace btfkit::acquisition
