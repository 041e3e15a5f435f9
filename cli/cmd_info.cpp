// btfkit info: what a dataset directory (or a UBO2014 .btf file) holds, checked as it is read.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>

#include <nlohmann/json.hpp>

#include "cli/commands.hpp"
#include "cli/format.hpp"
#include "core/direction.hpp"
#include "core/error.hpp"
#include "core/session.hpp"
#include "input/btf_input.hpp"
#include "input/ubo_btf.hpp"
#include "rectify/rectified_set.hpp"
#include "truth/ground_truth.hpp"

namespace btfkit::cli {
namespace fs = std::filesystem;

namespace {

struct ThetaRange {
  double lo = 1e9, hi = -1e9;
  void add(const Eigen::Vector3d& d) {
    const double t = rad_to_deg(spherical_from_direction(d).theta);
    lo = std::min(lo, t), hi = std::max(hi, t);
  }
};

int session_info(const fs::path& dir, bool verify, bool as_json) {
  SessionReadOptions ro;
  ro.verify_checksums = verify;
  const Session s = read_session(dir, ro);
  std::uint64_t frame_bytes = 0;
  for (const auto& f : s.frames) frame_bytes += f.bytes;
  ThetaRange views, lights;
  for (const auto& v : s.header.views) views.add(v.pose.centre());
  for (const auto& l : s.header.lights) lights.add(l.position_mm);
  std::vector<double> turntable;
  for (const auto& v : s.header.views)
    if (std::find(turntable.begin(), turntable.end(), v.turntable_deg) == turntable.end())
      turntable.push_back(v.turntable_deg);
  std::optional<truth::GroundTruth> truth;
  if (s.has_ground_truth) truth = truth::read_ground_truth(dir);
  const bool complete = long(s.frames.size()) == s.header.planned_frames;

  if (as_json) {
    nlohmann::json j = {{"kind", "session"},
                        {"dir", dir.string()},
                        {"rig", s.header.rig_name},
                        {"created_utc", s.header.created_utc},
                        {"cameras", s.header.cameras.size()},
                        {"views", s.header.views.size()},
                        {"lights", s.header.lights.size()},
                        {"turntable_angles", turntable.size()},
                        {"tags", s.board.tags.size()},
                        {"frames", s.frames.size()},
                        {"planned_frames", s.header.planned_frames},
                        {"complete", complete},
                        {"frame_bytes", frame_bytes},
                        {"checksums_verified", verify},
                        {"ground_truth", truth.has_value()}};
    if (truth) j["ground_truth_frames"] = truth->frames.size();
    std::printf("%s\n", j.dump(2).c_str());
    return 0;
  }
  std::printf("capture session  %s\n", dir.c_str());
  std::printf("  rig        %s (created %s)\n", s.header.rig_name.c_str(), s.header.created_utc.c_str());
  for (const auto& c : s.header.cameras)
    std::printf("  camera     %s: %dx%d, fx %.1f px, %d-bit %s, %d channels\n", c.id.c_str(),
                c.model.width, c.model.height, c.model.fx, c.bit_depth,
                c.transfer == Transfer::SRGB ? "sRGB" : "linear", c.channels);
  std::printf("  views      %zu (theta %.0f..%.0f deg), %zu turntable angle(s)\n",
              s.header.views.size(), views.lo, views.hi, turntable.size());
  std::printf("  lights     %zu (theta %.0f..%.0f deg)\n", s.header.lights.size(), lights.lo, lights.hi);
  std::printf("  board      %s, %zu tags, sample %.1f x %.1f mm\n", s.board.family.c_str(),
              s.board.tags.size(), s.board.sample.width(), s.board.sample.height());
  std::printf("  frames     %zu of %ld planned%s, %s, files present%s\n", s.frames.size(),
              s.header.planned_frames, complete ? " (complete)" : " (INCOMPLETE)",
              format_bytes(frame_bytes).c_str(), verify ? ", checksums verified" : "");
  if (!s.frames.empty())
    std::printf("  exposure   %.0f us, gain %.2f (first frame)\n", s.frames[0].exposure_us,
                s.frames[0].gain);
  if (truth)
    std::printf("  truth      %zu frames: homography, pose, light; ideal textures %dx%d at %.2f "
                "texels/mm; material %s\n",
                truth->frames.size(), truth->header.texture.width(), truth->header.texture.height(),
                truth->header.texture.texels_per_mm, truth->header.material.c_str());
  else
    std::printf("  truth      none (a hardware capture)\n");
  return 0;
}

int rectified_info(const fs::path& dir, bool as_json) {
  const rectify::RectifiedSet set = rectify::read_rectified_set(dir, true);
  long accepted = 0, measured = 0;
  std::vector<double> rms, deviation;
  for (const auto& r : set.records)
    if (r.accepted) {
      ++accepted, rms.push_back(r.quality.rms_px);
      measured += r.pose.has_value();
      if (const auto d = r.view_deviation_deg()) deviation.push_back(*d);
    }
  std::sort(deviation.begin(), deviation.end());
  std::sort(rms.begin(), rms.end());
  const double median_rms = rms.empty() ? NAN : rms[rms.size() / 2];
  const TextureFrame& t = set.header.texture;
  const auto missing = rectify::missing_images(set);
  if (as_json) {
    nlohmann::json j = {{"kind", "rectified"},       {"dir", dir.string()},
                        {"source", set.header.source}, {"source_kind", set.header.source_kind},
                        {"images", set.records.size()}, {"accepted", accepted},
                        {"rejected", long(set.records.size()) - accepted},
                        {"texture_width", t.width()},  {"texture_height", t.height()},
                        {"texels_per_mm", t.texels_per_mm}, {"corner_rms_median_px", median_rms},
                        {"cameras", set.header.cameras.size()}, {"camera_source", set.header.camera_source},
                        {"measured_view_dirs", measured}, {"units", set.header.units},
                        {"view_deviation_max_deg", deviation.empty() ? NAN : deviation.back()}};
    // null: the set does not list its source's images (written before 2026-12-17)
    j["planned"] = set.header.planned ? nlohmann::json(set.header.planned->size()) : nlohmann::json(nullptr);
    j["missing"] = missing ? nlohmann::json(missing->size()) : nlohmann::json(nullptr);
    std::printf("%s\n", j.dump(2).c_str());
    return 0;
  }
  std::printf("rectified set  %s\n", dir.c_str());
  std::printf("  source     %s (%s)\n", set.header.source.c_str(), set.header.source_kind.c_str());
  std::printf("  texture    %dx%d at %.2f texels/mm over %.1f x %.1f mm, %s\n", t.width(), t.height(),
              t.texels_per_mm, t.rect.width(), t.rect.height(), set.header.texture_format.c_str());
  const std::string& u = set.header.units;
  std::printf("  values     %s\n", u == "value_per_us"  ? "radiance per microsecond (merged exposure brackets)"
                                   : u == "reflectance" ? "reflectance (1 = a perfect white diffuser)"
                                                        : "as the photos stored them (linear, 1 = full scale)");
  const auto& cams = set.header.cameras;
  if (cams.empty()) {
    std::printf("  cameras    none (no distortion, no pose measured)\n");
  } else {
    std::string ids;
    for (const auto& [id, model] : cams) ids += (ids.empty() ? "" : ", ") + id;
    std::printf("  cameras    %zu (%s): %s\n", cams.size(), ids.c_str(),
                set.header.camera_source == "session" ? "each its own model, from the session"
                : set.header.camera_source == "file"  ? "one model for all, from a --camera file"
                                                      : "one model for all");
  }
  std::printf("  images     %zu: %ld accepted, %ld rejected; corner RMS median %.4f px\n", set.records.size(),
              accepted, long(set.records.size()) - accepted, median_rms);
  if (missing && !missing->empty())
    std::printf("  INCOMPLETE %zu of the source's %zu images were never rectified (%s): run the same btfkit rectify "
                "again to continue\n",
                missing->size(), set.header.planned->size(), rectify::describe_missing(*missing).c_str());
  if (measured > 0) {
    std::printf("  view dirs  measured for %ld of %ld accepted", measured, accepted);
    if (!deviation.empty())
      std::printf("; from nominal median %.3f deg, max %.3f deg", deviation[deviation.size() / 2], deviation.back());
    std::printf("\n");
  } else {
    std::printf("  view dirs  nominal only (no pose measured)\n");
  }
  return 0;
}

int ubo_btf_info(const fs::path& file, bool as_json) {
  const input::UboBtf b = input::read_ubo_btf(file);
  ThetaRange views, lights;
  for (const auto& d : b.view_dirs) views.add(d);
  for (const auto& d : b.light_dirs) lights.add(d);
  const std::uint64_t tensor_bytes = std::uint64_t(b.texels()) * b.channels.size() * std::uint64_t(b.angles()) * 4;
  nlohmann::json channels = nlohmann::json::array();
  for (size_t c = 0; c < b.channels.size(); ++c)
    channels.push_back({{"name", b.channel_names.at(c)}, {"components", b.channels[c].components}});
  if (as_json) {
    const nlohmann::json j = {{"kind", "Bonn .btf"}, {"file", file}, {"version", b.version},
                              {"measurement_setup", b.measurement_setup}, {"image_sensor", b.image_sensor},
                              {"light_source", b.light_source}, {"texels_per_mm", b.texels_per_mm},
                              {"width", b.width}, {"height", b.height}, {"views", b.views()}, {"lights", b.lights()},
                              {"color_model", input::ubo_color_model_name(b.color_model)}, {"cosine_in_data", b.cosine_in_data},
                              {"channels", channels}, {"tensor_bytes", tensor_bytes}};
    std::printf("%s\n", j.dump(2).c_str());
    return 0;
  }
  std::printf("Bonn .btf %s (UBO2014, version %d)\n", file.c_str(), b.version);
  std::printf("  setup      %s; %s; %s\n", b.measurement_setup.c_str(), b.image_sensor.c_str(), b.light_source.c_str());
  std::printf("  texture    %dx%d texels, %.3g per mm\n", b.width, b.height, b.texels_per_mm);
  std::printf("  views      %d, theta %.1f..%.1f deg\n", b.views(), views.lo, views.hi);
  std::printf("  lights     %d per view, theta %.1f..%.1f deg\n", b.lights(), lights.lo, lights.hi);
  std::printf("  colour     %s; cosine %s the values\n", input::ubo_color_model_name(b.color_model).c_str(),
              b.cosine_in_data ? "in" : "not in");
  for (size_t c = 0; c < b.channels.size(); ++c)
    std::printf("  channel %zu  %s: %d component%s\n", c, b.channel_names.at(c).c_str(), b.channels[c].components,
                b.channels[c].components == 1 ? "" : "s");
  std::printf("  decoded    %s as a float tensor\n", format_bytes(tensor_bytes).c_str());
  return 0;
}

}  // namespace

Command add_info_command(CLI::App& app) {
  struct Options {
    std::string dir;
    bool verify = false, json = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* sub = app.add_subcommand("info", "Summarise and check a dataset directory or a UBO2014 .btf file");
  sub->add_option("DIR", o->dir, "Capture session or rectified set directory, or a Bonn UBO2014 .btf file")->required();
  sub->add_flag("--verify", o->verify, "Also verify every frame's SHA-256");
  sub->add_flag("--json", o->json, "Machine-readable summary on stdout");
  return {sub, [o] {
            const fs::path dir = o->dir;
            if (fs::exists(dir / "session.json")) return session_info(dir, o->verify, o->json);
            if (fs::exists(dir / "manifest.json")) return rectified_info(dir, o->json);
            if (input::is_ubo_btf_file(dir)) return ubo_btf_info(dir, o->json);
            throw FileError(dir, "not a btfkit dataset (no session.json or manifest.json) nor a .btf file");
          }};
}

}  // namespace btfkit::cli
