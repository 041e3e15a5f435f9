#include "rectify/batch.hpp"

#include <fnmatch.h>

#include <algorithm>
#include <chrono>
#include <memory>
#include <mutex>
#include <optional>

#include "core/error.hpp"
#include "core/output_paths.hpp"
#include "core/statistics.hpp"
#include "core/parallel.hpp"
#include "rectify/pose.hpp"
#include "rectify/reflectance.hpp"
#include "rectify/truth_check.hpp"
#include "rectify/view_registration.hpp"

namespace btfkit::rectify {
namespace fs = std::filesystem;

FrameContext frame_context(const FrameRecord& r) {
  return {r.view, r.light, r.view_dir, r.light_dir, r.exposure_us, r.gain, r.light_pos_mm, r.turntable_deg};
}

std::vector<BatchInput> inputs_from_session(const Session& s) {
  std::vector<BatchInput> out;
  for (const auto& rec : s.frames) {
    if (rec.light < 0) continue;
    BatchInput in;
    in.index = rec.frame;
    in.path = s.dir / rec.file;
    in.source = rec.file;
    in.camera = rec.camera;
    in.load.transfer = s.header.camera(rec.camera).transfer;
    in.context = frame_context(rec);
    out.push_back(in);
  }
  std::sort(out.begin(), out.end(), [](const BatchInput& a, const BatchInput& b) { return a.index < b.index; });
  return out;
}

std::vector<BatchInput> inputs_from_images(const std::string& spec) {
  static const std::vector<std::string> kExtensions = {".png", ".jpg", ".jpeg", ".tif", ".tiff", ".exr"};
  fs::path dir = spec, pattern;
  if (!fs::is_directory(dir)) {
    dir = fs::path(spec).parent_path();
    pattern = fs::path(spec).filename();
    if (dir.empty()) dir = ".";
    if (pattern.string().find_first_of("*?[") == std::string::npos) {
      if (!fs::exists(spec)) throw FileError(spec, "no such image, directory or pattern");
    }
  }
  if (!fs::is_directory(dir)) throw FileError(dir, "not a directory");
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    const std::string name = e.path().filename().string();
    if (!pattern.empty()) {
      if (fnmatch(pattern.c_str(), name.c_str(), 0) != 0) continue;
    } else {
      std::string ext = e.path().extension().string();
      std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
      if (std::find(kExtensions.begin(), kExtensions.end(), ext) == kExtensions.end()) continue;
    }
    files.push_back(e.path());
  }
  if (files.empty()) throw Error("no images found in '" + spec + "'");
  std::sort(files.begin(), files.end());
  std::vector<BatchInput> out;
  for (size_t i = 0; i < files.size(); ++i) {
    BatchInput in;
    in.index = long(i);
    in.path = files[i];
    in.source = files[i].string();
    out.push_back(in);
  }
  return out;
}

std::map<std::string, CameraModel> session_camera_models(const SessionHeader& header,
                                                         const std::optional<CameraModel>& shared) {
  std::map<std::string, CameraModel> out;
  for (const auto& c : header.cameras) out[c.id] = shared ? *shared : c.model;
  return out;
}

namespace {

// The camera id an input is rectified with (see BatchInput::camera).
std::string camera_id(const BatchInput& in, const RectifiedSetHeader& header) {
  if (!in.camera.empty()) {
    if (!header.cameras.empty() && !header.camera_of(in.camera))
      throw Error("rectify: " + in.source + " was taken by camera '" + in.camera +
                  "', which has no lens model in the set's cameras");
    return in.camera;
  }
  if (header.cameras.size() == 1) return header.cameras.begin()->first;
  if (header.cameras.empty()) return "";
  throw Error("rectify: " + in.source + " names no camera and the set has " + std::to_string(header.cameras.size()));
}

// A record's errors against a simulated session's truth. Reflectance is compared with the truth's:
// its ideal texture over its ideal white diffuser (when the truth has that).
nlohmann::json truth_errors(const RectifiedImage& r, const BatchInput& in, const std::string& camera,
                            const truth::GroundTruth& truth, const RectifiedSetHeader& header, bool reflectance) {
  const truth::FrameTruth& t = truth.frame(in.index);
  Image ideal = load_image(truth.dir / t.texture_file);
  double scale = in.truth_scale;
  if (reflectance) {
    if (t.white_file.empty()) {
      ideal = Image();
    } else {
      const Image white = load_image(truth.dir / t.white_file);
      for (size_t k = 0; k < ideal.pixels.size() && k < white.pixels.size(); ++k)
        ideal.pixels[k] = white.pixels[k] > 0 ? ideal.pixels[k] / white.pixels[k] : 0.0f;
    }
    scale = 1;
  }
  const TruthErrors e = compare_with_truth(r, t, truth.header.camera_of(camera), header.board.sample,
                                           ideal.empty() ? nullptr : &ideal, scale);
  nlohmann::json j = {{"homography_error_px", e.homography_px}};
  if (!e.corner_errors_px.empty())  // none: no corners of its own
    j["corner_error_median_px"] = upper_median(e.corner_errors_px);
  if (!r.texture.empty() && ideal.width == r.texture.width && ideal.height == r.texture.height) {
    j["texture_psnr_db"] = e.texture_psnr_db;  // else not compared (another texel density, no white)
    j["texture_rmse"] = e.texture_rmse;
  }
  if (r.pose) {
    j["view_dir_error_deg"] = angle_deg(view_direction(*r.pose), t.view_dir);
    j["camera_centre_error_mm"] = (r.pose->centre() - t.pose.centre()).norm();
  }
  if (in.context.view_dir) j["view_dir_nominal_error_deg"] = angle_deg(*in.context.view_dir, t.view_dir);
  return j;
}

}  // namespace

BatchSummary rectify_batch(const std::vector<BatchInput>& inputs, RectifiedSetHeader header,
                           const fs::path& out_dir, const RectifyOptions& options,
                           const BatchOptions& batch, const truth::GroundTruth* truth) {
  const auto start = std::chrono::steady_clock::now();
  header.texture.validate();
  // What can be refused is refused before anything is written. Nothing is written into a
  // session (capture's alone), nor beside the photos of a folder (a set below them is fine: the
  // folder's listing does not descend).
  if (header.source_kind == "session") {
    refuse_output_inside_input(out_dir, header.source);
  } else {
    const fs::path pattern(header.source);
    const bool is_pattern = pattern.filename().string().find_first_of("*?") != std::string::npos;
    const fs::path folder = is_pattern ? (pattern.has_parent_path() ? pattern.parent_path() : fs::path(".")) : pattern;
    if (resolved_path(out_dir) == resolved_path(folder))
      throw Error("--out " + out_dir.string() + " is the folder of the photos: choose another place");
  }
  std::vector<std::string> camera_of_input;
  for (const auto& in : inputs) {
    camera_of_input.push_back(camera_id(in, header));
    if (batch.radiometry) check_reflectance_input(*batch.radiometry, in.context, camera_of_input.back(), in.source);
  }
  header.planned.emplace();
  for (const auto& in : inputs)
    header.planned->push_back({in.index, in.context.view, in.context.light, in.context.turntable_deg});
  RectifiedSetWriter writer(out_dir, header, batch.force);
  std::vector<const BatchInput*> todo;
  std::vector<std::string> cameras;  // per todo entry
  for (size_t i = 0; i < inputs.size(); ++i)
    if (!writer.done(inputs[i].index)) todo.push_back(&inputs[i]), cameras.push_back(camera_of_input[i]);

  BatchSummary summary;
  summary.total = long(inputs.size());
  summary.skipped = summary.total - long(todo.size());
  summary.records = writer.existing();

  const int threads = resolve_thread_count(batch.threads);
  const int workers = std::max(1, std::min(threads, int(todo.size())));
  RectifyOptions per_worker = options;
  per_worker.detector.threads = std::max(1, threads / workers);
  per_worker.warp.threads = per_worker.detector.threads;
  std::vector<std::unique_ptr<Rectifier>> rectifiers(static_cast<size_t>(workers));
  auto rectifier = [&](int w) -> Rectifier& {
    if (!rectifiers[size_t(w)])
      rectifiers[size_t(w)] = std::make_unique<Rectifier>(header.board, std::nullopt, header.texture, per_worker);
    return *rectifiers[size_t(w)];
  };
  // The photo of an input (its record learns how it was made or decoded). Errors name the step:
  // the photo could not be read or prepared (a later failure to measure it is its own message).
  auto photo_of = [](const BatchInput& in, RectifiedRecord& rec) {
    PreparedPhoto prepared;
    try {
      if (in.prepare) {
        prepared = in.prepare();
        rec.hdr = prepared.hdr;
      } else {
        prepared.photo = load_image(in.path, in.load);
        rec.transfer = prepared.photo.meta.decoded_with.name();
        rec.decoded = describe_decoding(prepared.photo.meta);
      }
    } catch (const std::exception& e) {
      throw Error(std::string(in.prepare ? "cannot prepare the photo: " : "cannot read image: ") + e.what());
    }
    return prepared;
  };

  // One registration per view (view_registration.hpp): the frames of a view (camera, view index
  // and turntable angle) are measured first, then all warped with one homography.
  std::vector<std::string> view_of(todo.size());  // empty: registered alone
  auto key = [](const std::string& camera, const FrameContext& c) {
    return camera + "\x1f" + std::to_string(*c.view) + "\x1f" + std::to_string(c.turntable_deg.value_or(0));
  };
  if (!batch.per_frame)
    for (size_t i = 0; i < todo.size(); ++i)
      if (todo[i]->context.view) view_of[i] = key(cameras[i], todo[i]->context);
  std::vector<RectifiedImage> measured(todo.size());
  std::vector<double> measure_s(todo.size(), 0);
  std::vector<size_t> grouped;
  for (size_t i = 0; i < todo.size(); ++i)
    if (!view_of[i].empty()) grouped.push_back(i);
  if (!grouped.empty()) {
    Progress measuring("register", long(grouped.size()), "images", batch.progress);
    parallel_for_workers(grouped.size(), workers, [&](size_t g, int w) {
      const size_t i = grouped[g];
      RectifiedRecord scratch;
      std::optional<PreparedPhoto> p;
      try {
        p = photo_of(*todo[i], scratch);
      } catch (const std::exception& e) {  // photo_of names its step
        measured[i].quality.reason = e.what();
      }
      if (p) {
        const auto t0 = std::chrono::steady_clock::now();
        try {
          measured[i] = rectifier(w).measure(p->photo, header.camera_of(cameras[i]));
        } catch (const std::exception& e) {  // the Rectifier turns what is in the photo into verdicts
          measured[i] = RectifiedImage{};
          measured[i].quality.reason = stage_failure("rectification", e.what());
        }
        measure_s[i] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      }
      measuring.advance();
    });
    measuring.finish();
  }
  std::map<std::string, ViewRegistration> views;
  for (const RectifiedRecord& r : writer.existing())  // a view begun in an earlier run keeps its homography
    if (r.registration == "view" && r.context.view && r.view_frames > 0) {
      ViewRegistration v;
      v.ok = true;
      v.homography = r.homography;
      v.frames = int(r.view_frames);
      v.pose = r.pose;
      v.pose_rms_px = r.pose_rms_px;
      views.emplace(key(r.camera, r.context), v);
    }
  {
    std::map<std::string, std::vector<const RectifiedImage*>> frames;
    std::map<std::string, std::string> camera_of_view;
    for (size_t i : grouped) frames[view_of[i]].push_back(&measured[i]), camera_of_view[view_of[i]] = cameras[i];
    for (const auto& [k, f] : frames)
      if (!views.count(k)) {
        ViewRegistration v;
        try {
          v = register_view(f, header.camera_of(camera_of_view[k]), per_worker);
        } catch (const std::exception& e) {  // the view's frames are rejected with this, the batch goes on
          v = ViewRegistration{};
          v.reason = stage_failure("registration", e.what());
        }
        views.emplace(k, v);
      }
  }

  std::mutex mutex;
  Progress progress("rectify", long(todo.size()), "images", batch.progress);
  parallel_for_workers(todo.size(), workers, [&](size_t i, int w) {
    const BatchInput& in = *todo[i];
    RectifiedRecord rec;
    rec.index = in.index;
    rec.source = in.source;
    rec.camera = cameras[i];
    rec.context = in.context;
    rec.sources = in.sources;
    RectifiedImage r;
    const CameraModel* cam = header.camera_of(rec.camera);
    // Each stage's failure is a verdict that names it (reading, then the Rectifier's own stages,
    // the reflectance); the truth comparison's failure is recorded beside an accepted texture.
    std::optional<PreparedPhoto> prepared;
    try {
      prepared = photo_of(in, rec);
    } catch (const std::exception& e) {  // an unreadable image is a verdict, not the end of the batch
      r.quality.reason = e.what();
    }
    if (prepared) {
      const auto t0 = std::chrono::steady_clock::now();
      try {
        const Image* valid = prepared->valid.empty() ? nullptr : &prepared->valid;
        if (view_of[i].empty()) {
          rec.registration = "frame";
          r = rectifier(w).rectify(prepared->photo, cam, valid);
        } else {
          const ViewRegistration& v = views.at(view_of[i]);
          rec.registration = "view";
          r = std::move(measured[i]);
          const bool other_size = cam && (prepared->photo.width != cam->width || prepared->photo.height != cam->height);
          if (!v.ok) {
            r.quality.reason += " (and its view could not be registered: " + v.reason + ")";
          } else if (other_size) {
            // Not the view's picture: its own verdict (the size mismatch) stands.
          } else {
            if (r.quality.accepted)
              rec.frame_deviation_px = homography_error_px(r.homography, v.homography, header.board.sample);
            else
              rec.frame_reason = r.quality.reason;
            rec.view_frames = v.frames;
            r.homography = v.homography;
            r.quality.refinement = v.refinement;  // of the homography it is warped with
            r.pose = v.pose;
            r.pose_rms_px = v.pose_rms_px;
            rectifier(w).warp(r, prepared->photo, v.homography, cam, valid);
          }
        }
      } catch (const std::exception& e) {  // the Rectifier turns what is in the photo into verdicts
        r = RectifiedImage{};
        r.quality.reason = stage_failure("rectification", e.what());
      }
      if (batch.radiometry && r.quality.accepted) {
        try {
          to_reflectance(r.texture, r.mask, header.texture, *batch.radiometry, in.context, rec.camera);
        } catch (const std::exception& e) {
          r.quality.accepted = false;
          r.quality.reason = stage_failure("reflectance", e.what());
        }
      }
      rec.seconds = measure_s[i] + std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (truth && (!r.corners.empty() || r.quality.accepted)) {
        try {
          rec.truth = truth_errors(r, in, rec.camera, *truth, header, batch.radiometry != nullptr);
        } catch (const std::exception& e) {  // the texture stands; the record says why it was not compared
          rec.truth = nullptr;
          rec.truth_error = stage_failure("truth comparison", e.what());
        }
      }
    }
    rec.accepted = r.quality.accepted;
    rec.reason = r.quality.reason;
    rec.quality = r.quality;
    rec.homography = r.homography;
    rec.pose = r.pose;
    rec.pose_rms_px = r.pose_rms_px;
    rec = writer.write(rec, rec.accepted ? &r.texture : nullptr, rec.accepted ? &r.mask : nullptr);
    {
      std::lock_guard lock(mutex);
      summary.records.push_back(rec);
      summary.stage_seconds.detect_s += r.times.detect_s;
      summary.stage_seconds.refine_s += r.times.refine_s;
      summary.stage_seconds.warp_s += r.times.warp_s;
    }
    progress.advance();
  });
  progress.finish();
  std::sort(summary.records.begin(), summary.records.end(),
            [](const RectifiedRecord& a, const RectifiedRecord& b) { return a.index < b.index; });
  for (const auto& r : summary.records) {
    (r.accepted ? summary.accepted : summary.rejected)++;
    summary.measured_poses += r.pose.has_value();
    const auto deviation = r.view_deviation_deg();
    if (deviation && *deviation > batch.max_view_deviation_deg) summary.view_deviating.push_back(r.index);
    if (r.registration == "view") {
      ++summary.registered_by_view;
      if (r.frame_deviation_px && *r.frame_deviation_px > batch.max_frame_deviation_px) summary.off_their_view.push_back(r.index);
      if (r.accepted && !r.frame_reason.empty()) ++summary.rescued;
    }
  }
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

}  // namespace btfkit::rectify
