// btfkit render: a model on a plane, a cylinder, a sphere or a mesh, as frames and a video.
#include <chrono>
#include <cstdio>
#include <memory>
#include <regex>

#include <nlohmann/json.hpp>

#include "cli/commands.hpp"
#include "cli/common_options.hpp"
#include "cli/invocation.hpp"
#include "core/atomic_file.hpp"
#include "core/direction.hpp"
#include "core/error.hpp"
#include "core/json_io.hpp"
#include "core/output_paths.hpp"
#include "core/progress.hpp"
#include "model/model_file.hpp"
#include "render/animation.hpp"
#include "render/frame_files.hpp"

namespace btfkit::cli {
namespace {

std::vector<double> parse_numbers(const std::string& text, size_t count, const std::string& option) {
  std::vector<double> v;
  size_t pos = 0;
  const std::string sep = option == "--size" ? "x" : ",";
  for (size_t i = 0; i < count; ++i) {
    const size_t end = i + 1 < count ? text.find(sep, pos) : text.size();
    if (end == std::string::npos) break;
    const std::string part = text.substr(pos, end - pos);
    char* stop = nullptr;
    const double x = std::strtod(part.c_str(), &stop);
    if (part.empty() || *stop != '\0' || !std::isfinite(x)) break;
    v.push_back(x);
    pos = end + 1;
  }
  if (v.size() != count)
    throw Error("render: " + option + " must be " + std::to_string(count) + " numbers separated by '" + sep + "', not '" +
                text + "'");
  return v;
}

Eigen::Vector3d direction_option(const std::string& text, const std::string& option) {
  const auto v = parse_numbers(text, 2, option);
  if (v[0] < 0 || v[0] > 180) throw Error("render: " + option + " theta must be 0 to 180 degrees, not '" + text + "'");
  return direction_from_spherical({deg_to_rad(v[0]), deg_to_rad(v[1])});
}

// The video's path as render.json keeps it: relative to the frames' folder when inside it (the
// folder can move), else absolute (render.json is read from anywhere).
std::string video_path_for_json(const std::filesystem::path& video, const std::filesystem::path& out) {
  const std::filesystem::path v = resolved_path(video), o = resolved_path(out);
  return path_within(v, o) ? v.lexically_relative(o).string() : v.string();
}

}  // namespace

Command add_render_command(CLI::App& app) {
  struct Options {
    std::string model, geometry = "plane", out, size = "512x512", orbit = "light", light_dir, light_pos, tile = "1,1",
                format = "both", video, camera = "45,-90";
    int frames = 1, threads = 0;
    double fov = 35, exposure = 1, power = 0, fps = 24;
    bool orthographic = false, no_shadows = false, json = false, quiet = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* sub = app.add_subcommand("render", "Render a model on a plane, cylinder, sphere or OBJ mesh: frames and a video");
  sub->add_option("MODEL", o->model, "Model file (.btfm)")->required()->check(CLI::ExistingFile);
  sub->add_option("--geometry", o->geometry, "plane, cylinder, sphere or a Wavefront .obj with UVs and normals (default plane)");
  sub->add_option("--out", o->out, "Folder for the frames (frame_0000.exr/.png, ...) and render.json")->required();
  sub->add_option("--size", o->size, "Frame size WxH in pixels (default 512x512)");
  sub->add_option("--frames", o->frames, "Frames of the animation (default 1)")->check(CLI::Range(1, 100000));
  sub->add_option("--orbit", o->orbit, "What turns about the vertical axis over the frames: light (default), view, both, none")
      ->check(CLI::IsMember({"none", "light", "view", "both"}));
  auto* dir = sub->add_option("--light-dir", o->light_dir,
                              "Directional light towards theta,phi in degrees (z up; default 45,-45 when no --light-pos)");
  sub->add_option("--light-pos", o->light_pos, "Point light at X,Y,Z (scene units; the shapes fit in the unit cube)")
      ->excludes(dir);
  sub->add_option("--power", o->power,
                  "Point light: irradiance scale power/r^2 (default 0: 1 at the shape's centre)")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--camera", o->camera, "Camera direction theta,phi in degrees from the shape's centre (default 45,-90)");
  sub->add_option("--fov", o->fov, "Vertical field of view, degrees (default 35)")->check(CLI::Range(1.0, 120.0));
  sub->add_flag("--orthographic", o->orthographic, "Parallel projection (the view direction is the same at every pixel)");
  sub->add_option("--tile", o->tile, "Texture repeats U,V over the surface (default 1,1)");
  sub->add_option("--format", o->format, "Frame files: exr (linear float), png (8-bit sRGB) or both (default)")
      ->check(CLI::IsMember({"exr", "png", "both"}));
  sub->add_option("--exposure", o->exposure, "Scale before the sRGB curve, for PNG frames and the video (default 1)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--video", o->video, "Also write the frames as a video (.mp4 through FFmpeg, or .avi Motion JPEG)");
  sub->add_option("--fps", o->fps, "Video frame rate (default 24)")->check(CLI::Range(1.0, 240.0));
  sub->add_flag("--no-shadows", o->no_shadows, "No shadow rays (meshes)");
  add_threads_option(sub, o->threads, "Render threads");
  sub->add_flag("--json", o->json, "Print the summary (render.json) on stdout");
  sub->add_flag("-q,--quiet", o->quiet, "No progress");
  return {sub, [o] {
            const auto size = parse_numbers(o->size, 2, "--size");
            render::RenderOptions ro;
            ro.width = int(size[0]), ro.height = int(size[1]);
            if (double(ro.width) != size[0] || double(ro.height) != size[1])
              throw Error("render: --size must be whole pixels, not '" + o->size + "'");
            const auto tile = parse_numbers(o->tile, 2, "--tile");
            ro.tile = {tile[0], tile[1]};
            ro.shadows = !o->no_shadows;
            ro.threads = o->threads;
            ro.validate();
            render::FrameFileOptions fo;
            fo.exr = o->format != "png", fo.png = o->format != "exr", fo.exposure = o->exposure;
            const render::Orbit orbit = render::parse_orbit(o->orbit);
            refuse_output_inside_input(o->out, o->model);
            const model::Model m = model::load_model(o->model);
            const std::unique_ptr<render::Geometry> geometry = render::make_geometry(o->geometry);
            const auto cam = parse_numbers(o->camera, 2, "--camera");
            render::CameraSpec camera = render::camera_looking_at(*geometry, cam[0], cam[1], o->fov);
            if (o->orthographic) {
              camera.orthographic = true;
              camera.ortho_height = 2 * geometry->radius() / 0.9;
            }
            render::LightSpec light;
            if (!o->light_pos.empty()) {
              const auto p = parse_numbers(o->light_pos, 3, "--light-pos");
              light.point = true, light.position = {p[0], p[1], p[2]};
            } else {
              light.direction = direction_option(o->light_dir.empty() ? "45,-45" : o->light_dir, "--light-dir");
            }
            light.power = o->power;
            const model::TexelSynthesizer synth(m);
            std::filesystem::create_directories(o->out);
            // Frames of an earlier rendering here would mix with these ones.
            const std::regex frame_file(R"(frame_\d{4,}\.(exr|png))");
            for (const auto& e : std::filesystem::directory_iterator(o->out))
              if (std::regex_match(e.path().filename().string(), frame_file)) std::filesystem::remove(e.path());
            std::unique_ptr<render::VideoFile> video;
            if (!o->video.empty()) video = std::make_unique<render::VideoFile>(o->video, ro.width, ro.height, o->fps);
            nlohmann::json frames = nlohmann::json::array();
            Progress progress("render", o->frames, "frames", ProgressOptions{!o->quiet && !o->json});
            const auto t0 = std::chrono::steady_clock::now();
            long clamped = 0;
            for (int f = 0; f < o->frames; ++f) {
              const auto [c, l] = render::orbit_frame(camera, light, geometry->centre(), orbit, f, o->frames);
              render::RenderStats stats;
              const Image img = render::render_frame(*geometry, synth, c, l, ro, &stats);
              render::write_frame(img, o->out, f, fo);
              if (video) video->add(img, o->exposure);
              clamped += stats.clamped;
              frames.push_back({{"index", f}, {"eye", json_vec3(c.eye)},
                                {l.point ? "light_pos" : "light_dir", json_vec3(l.point ? l.position : l.direction)},
                                {"pixels_on_shape", stats.hits}, {"pixels_lit", stats.lit},
                                {"pixels_clamped", stats.clamped}});
              progress.advance();
            }
            const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
            progress.finish();
            if (video) video->finish();
            const nlohmann::json summary = {
                {"command", invocation()}, {"model", o->model}, {"geometry", o->geometry}, {"width", ro.width}, {"height", ro.height},
                {"tile", {ro.tile.x(), ro.tile.y()}}, {"orbit", o->orbit}, {"frames", frames},
                {"formats", o->format}, {"exposure", o->exposure}, {"seconds", seconds},
                {"frames_per_second", o->frames / seconds},
                {"video", o->video.empty() ? nlohmann::json(nullptr)
                                           : nlohmann::json({{"path", video_path_for_json(o->video, o->out)}, {"codec", video->codec()}})}};
            write_file_atomically(std::filesystem::path(o->out) / "render.json", summary.dump(2) + "\n");
            if (o->json) {
              std::printf("%s\n", summary.dump(2).c_str());
              return 0;
            }
            std::printf("btfkit render: %d frame%s of %dx%d (%s) -> %s in %s (%.2f frames/s)\n", o->frames,
                        o->frames == 1 ? "" : "s", ro.width, ro.height, o->geometry.c_str(), o->out.c_str(),
                        format_duration(seconds).c_str(), o->frames / seconds);
            if (video) std::printf("  video: %s (%s)\n", o->video.c_str(), video->codec().c_str());
            if (clamped)
              std::printf("  %ld pixel%s saw a direction outside the sampled ones (clamped to their boundary)\n", clamped,
                          clamped == 1 ? "" : "s");
            return 0;
          }};
}

}  // namespace btfkit::cli
