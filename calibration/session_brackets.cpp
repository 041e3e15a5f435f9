#include "calibration/session_brackets.hpp"

#include <algorithm>
#include <cstdio>
#include <deque>
#include <memory>
#include <mutex>

#include "core/error.hpp"

namespace btfkit::calibration {
using nlohmann::json;

namespace {

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

struct Group {
  int view = 0, light = 0;
  std::vector<const FrameRecord*> frames;  // by exposure, shortest first
};

using DarkKey = std::pair<int, double>;  // view, exposure in microseconds

// The mean of a view's dark frames at one exposure, loaded when first asked for and kept for the
// next few brackets (frames arrive roughly in view order).
class DarkFrames {
 public:
  DarkFrames(const Session& s, std::map<DarkKey, std::vector<const FrameRecord*>> frames, int keep)
      : session_(s), frames_(std::move(frames)), keep_(size_t(keep)) {}

  bool has(int view, double exposure_us) const { return frames_.count({view, exposure_us}) > 0; }
  bool view_has_any(int view) const {
    const auto it = frames_.lower_bound({view, -1.0});
    return it != frames_.end() && it->first.first == view;
  }
  const std::vector<const FrameRecord*>& files(int view, double exposure_us) const {
    return frames_.at({view, exposure_us});
  }

  std::shared_ptr<const Image> mean(int view, double exposure_us) {
    const DarkKey key{view, exposure_us};
    {
      std::lock_guard lock(mutex_);
      for (const auto& [k, image] : cache_)
        if (k == key) return image;
    }
    const auto& list = frames_.at(key);
    std::vector<double> sum;
    Image first;
    for (const FrameRecord* r : list) {
      ImageLoadOptions load;
      load.transfer = session_.header.camera(r->camera).transfer;
      const Image im = load_image(session_.dir / r->file, load);
      if (first.empty()) {
        first = Image(im.width, im.height, im.channels);
        sum.assign(im.pixels.size(), 0.0);
      } else if (im.width != first.width || im.height != first.height || im.channels != first.channels) {
        throw FileError(session_.dir / r->file, "dark frame of another size than the view's first dark frame");
      }
      for (size_t k = 0; k < sum.size(); ++k) sum[k] += im.pixels[k];
    }
    for (size_t k = 0; k < sum.size(); ++k) first.pixels[k] = float(sum[k] / double(list.size()));
    auto image = std::make_shared<const Image>(std::move(first));
    std::lock_guard lock(mutex_);
    cache_.emplace_back(key, image);
    while (cache_.size() > keep_) cache_.pop_front();
    return image;
  }

 private:
  const Session& session_;
  std::map<DarkKey, std::vector<const FrameRecord*>> frames_;
  size_t keep_;
  std::mutex mutex_;
  std::deque<std::pair<DarkKey, std::shared_ptr<const Image>>> cache_;
};

// What the merge or the subtraction of one group needs, shared by every input's `prepare`.
struct Preparation {
  Preparation(const Session& s, const SessionMergeOptions& o, std::map<DarkKey, std::vector<const FrameRecord*>> dark,
              bool subtract, bool bracketed)
      : session(s), options(o), darks(s, std::move(dark), o.dark_cache), subtract_dark(subtract), merge(bracketed) {}
  const Session& session;
  SessionMergeOptions options;
  DarkFrames darks;
  bool subtract_dark;
  bool merge;  // radiance per microsecond (a bracketed session), else values less the dark
  std::map<std::string, SensorNoise> noise;  // per camera, when merging
  std::map<std::pair<int, int>, Group> groups;  // by (view, LED); the inputs point into it

  // The group's images and the black of each (empty when the black level is used).
  void load(const Group& g, std::vector<Image>& images, std::vector<std::shared_ptr<const Image>>& blacks) {
    for (const FrameRecord* r : g.frames) {
      ImageLoadOptions load;
      load.transfer = session.header.camera(r->camera).transfer;
      images.push_back(load_image(session.dir / r->file, load));
      if (subtract_dark) {
        blacks.push_back(darks.mean(g.view, r->exposure_us));
        const Image& d = *blacks.back();
        const Image& im = images.back();
        if (d.width != im.width || d.height != im.height || d.channels != im.channels)
          throw FileError(session.dir / r->file, "is " + std::to_string(im.width) + "x" + std::to_string(im.height) +
                                                     ", its view's dark frames are " + std::to_string(d.width) + "x" +
                                                     std::to_string(d.height));
      }
    }
  }

  HdrOptions hdr_for(const std::vector<std::shared_ptr<const Image>>& blacks) const {
    HdrOptions h = options.hdr;
    h.threads = 1;  // the batch runs brackets in parallel
    h.darks = blacks;
    return h;
  }

  rectify::PreparedPhoto prepare(const Group& g) {
    std::vector<Image> images;
    std::vector<std::shared_ptr<const Image>> blacks;
    load(g, images, blacks);
    rectify::PreparedPhoto out;
    if (merge) {
      HdrOptions h = hdr_for(blacks);
      const SensorNoise& n = noise.at(g.frames.front()->camera);
      h.gain = n.gain;
      h.read_noise = n.read_noise;
      std::vector<double> t;
      for (const FrameRecord* r : g.frames) t.push_back(r->exposure_us);
      HdrResult m = merge_bracket(images, t, h);
      out.photo = std::move(m.radiance);
      out.valid = std::move(m.samples_used);
      for (float& v : out.valid.pixels) v = v > 0 ? 1.0f : 0.0f;
      out.hdr = {{"exposures_us", t},
                 {"saturated_per_exposure", m.saturated_per_exposure},
                 {"all_saturated", m.all_saturated},
                 {"no_valid_sample", m.no_valid_sample},
                 {"dark_brighter", m.dark_brighter},
                 {"samples_below_black", m.samples_below_black}};
      return out;
    }
    // One exposure: the value less its black; saturation is judged on the value as stored.
    Image& im = images.front();
    const double thr = options.hdr.white_level * (1 - options.hdr.saturation_margin);
    out.valid = Image(im.width, im.height, 1, 1.0f);
    long saturated = 0, below = 0;
    const size_t C = size_t(im.channels);
    for (size_t p = 0; p < size_t(im.width) * size_t(im.height); ++p) {
      bool sat = false;
      for (size_t c = 0; c < C; ++c) {
        float& v = im.pixels[p * C + c];
        sat = sat || !(v < thr);
        v -= float(subtract_dark ? blacks.front()->pixels[p * C + c] : options.hdr.black_level);
        below += v < 0;
      }
      if (sat) out.valid.pixels[p] = 0, ++saturated;
    }
    out.photo = std::move(im);
    out.hdr = {{"saturated", saturated}, {"samples_below_black", below}};
    return out;
  }

  SensorNoise estimate(const std::string& camera, const std::vector<const Group*>& ordered) {
    std::string why = "it has no bracket of two or more exposures";
    int tried = 0;
    for (const Group* g : ordered) {
      if (g->frames.size() < 2 || g->frames.front()->camera != camera) continue;
      if (tried++ == 8) break;
      std::vector<Image> images;
      std::vector<std::shared_ptr<const Image>> blacks;
      load(*g, images, blacks);
      std::vector<double> t;
      for (const FrameRecord* r : g->frames) t.push_back(r->exposure_us);
      try {
        HdrOptions h = hdr_for(blacks);
        h.threads = options.hdr.threads;
        return estimate_sensor_noise(images, t, h);
      } catch (const Error& e) {
        why = e.what();
      }
    }
    const std::string hint = subtract_dark || options.hdr.black_level > 0
                                 ? ""
                                 : "; no dark frame or black level was subtracted: does the sensor have a black level "
                                   "(--black-level)?";
    throw Error("rectify: cannot estimate the gain and read noise of camera '" + camera + "' from its brackets (" +
                why + "); give them (--gain, --read-noise)" + hint);
  }
};

}  // namespace

void SessionMergeOptions::validate() const {
  hdr.validate();
  if (dark_cache < 1) throw Error("session merge: dark_cache must be at least 1");
  if (!hdr.darks.empty() || !hdr.dark.empty())
    throw Error("session merge: the dark frames come from the session; give none in the HDR options");
}

SessionInputs session_inputs(const Session& s, const SessionMergeOptions& options) {
  options.validate();
  SessionInputs out;
  std::map<std::pair<int, int>, Group> groups;
  std::map<DarkKey, std::vector<const FrameRecord*>> dark_frames;
  for (const FrameRecord& r : s.frames) {
    if (r.light < 0) {
      dark_frames[{r.view, r.exposure_us}].push_back(&r);
      ++out.dark_frames;
      continue;
    }
    Group& g = groups[{r.view, r.light}];
    g.view = r.view, g.light = r.light;
    g.frames.push_back(&r);
  }
  bool bracketed = false;
  for (auto& [key, g] : groups) {
    std::sort(g.frames.begin(), g.frames.end(),
              [](const FrameRecord* a, const FrameRecord* b) { return a->exposure_us < b->exposure_us; });
    for (size_t i = 1; i < g.frames.size(); ++i)
      if (g.frames[i]->exposure_us == g.frames[i - 1]->exposure_us)
        throw Error("session " + s.dir.string() + ": frames " + std::to_string(g.frames[i - 1]->frame) + " and " +
                    std::to_string(g.frames[i]->frame) + " are both of view " + std::to_string(g.view) + ", LED " +
                    std::to_string(g.light) + " at " + num(g.frames[i]->exposure_us) +
                    " us: a bracket needs a different exposure for each frame");
    for (const FrameRecord* r : g.frames)
      if (!(r->exposure_us > 0))
        throw FileError(s.dir / r->file, "records no exposure time: a bracket cannot be merged without one");
    bracketed = bracketed || g.frames.size() > 1;
  }
  const bool subtract = options.use_dark_frames && out.dark_frames > 0;
  if (!bracketed && !subtract && options.hdr.black_level == 0) {
    out.inputs = rectify::inputs_from_session(s);
    return out;
  }

  auto prep = std::make_shared<Preparation>(s, options, dark_frames, subtract, bracketed);
  prep->groups = std::move(groups);
  if (subtract)
    for (const auto& [key, g] : prep->groups)
      for (const FrameRecord* r : g.frames)
        if (!prep->darks.has(g.view, r->exposure_us))
          throw FileError(s.dir / r->file, "view " + std::to_string(g.view) + " has " +
                                               (prep->darks.view_has_any(g.view) ? "dark frames, but none at " : "no dark frame at ") +
                                               num(r->exposure_us) + " us, the exposure of this frame (--no-dark: use none)");
  std::vector<const Group*> ordered;
  for (const auto& [key, g] : prep->groups) ordered.push_back(&g);
  std::sort(ordered.begin(), ordered.end(),
            [](const Group* a, const Group* b) { return a->frames.front()->frame < b->frames.front()->frame; });
  // Brackets: units per microsecond, and each camera's noise model once, up front.
  json noise = json::object();
  if (bracketed) {
    out.units = "value_per_us";
    for (const auto& cam : s.header.cameras) {
      const bool used = std::any_of(ordered.begin(), ordered.end(),
                                    [&](const Group* g) { return g->frames.front()->camera == cam.id; });
      if (!used) continue;
      SensorNoise n;
      if (options.hdr.gain && options.hdr.read_noise) {
        n.gain = *options.hdr.gain, n.read_noise = *options.hdr.read_noise;
      } else {
        n = prep->estimate(cam.id, ordered);
      }
      prep->noise[cam.id] = n;
      out.noise[cam.id] = n;
      noise[cam.id] = {{"gain", n.gain}, {"read_noise", n.read_noise}, {"estimated", n.estimated},
                       {"samples", n.samples}};
    }
  }
  std::vector<double> exposures;
  for (const Group* g : ordered) {
    // The bracket's first frame in the plan names it (its index, its record fields).
    const FrameRecord& first = **std::min_element(
        g->frames.begin(), g->frames.end(), [](const FrameRecord* a, const FrameRecord* b) { return a->frame < b->frame; });
    rectify::BatchInput in;
    in.index = first.frame;
    in.path = s.dir / first.file;
    in.source = first.file;
    in.camera = first.camera;
    in.load.transfer = s.header.camera(first.camera).transfer;
    in.context = rectify::frame_context(first);
    if (bracketed) in.context.exposure_us.reset();  // a merge has no one exposure
    in.sources = json::array();
    for (const FrameRecord* r : g->frames) {
      json dark = json::array();
      if (subtract)
        for (const FrameRecord* d : prep->darks.files(g->view, r->exposure_us)) dark.push_back(d->file);
      in.sources.push_back({{"frame", r->frame}, {"file", r->file}, {"exposure_us", r->exposure_us}, {"dark", dark}});
      if (std::find(exposures.begin(), exposures.end(), r->exposure_us) == exposures.end())
        exposures.push_back(r->exposure_us);
    }
    if (bracketed) in.truth_scale = first.exposure_us;
    in.prepare = [prep, g] { return prep->prepare(*g); };
    out.brackets += g->frames.size() > 1;
    out.inputs.push_back(std::move(in));
  }
  std::sort(exposures.begin(), exposures.end());
  const HdrOptions& h = options.hdr;
  out.radiometry = {{"dark_frames", {{"in_session", out.dark_frames}, {"subtracted", subtract}}},
                    {"black_level", subtract ? json(nullptr) : json(h.black_level)},
                    {"white_level", h.white_level},
                    {"saturation_margin", h.saturation_margin}};
  if (bracketed)
    out.radiometry["merge"] = {{"exposures_us", exposures},
                               {"weighting", h.weighting == HdrWeighting::Equal ? "equal" : "noise_optimal"},
                               {"noise_floor_sigmas", h.noise_floor_sigmas},
                               {"where", "photo, before rectification"},
                               {"noise", noise}};
  return out;
}

}  // namespace btfkit::calibration
