// btfkit synth: one texture from a model, for any view and light direction.
#include <cstdio>
#include <memory>

#include "cli/commands.hpp"
#include "core/output_paths.hpp"
#include "core/atomic_file.hpp"
#include "core/direction.hpp"
#include "core/error.hpp"
#include "model/synthesis.hpp"

namespace btfkit::cli {

namespace {
Eigen::Vector3d parse_direction(const std::string& text, const char* what) {
  double theta = 0, phi = 0;
  char extra = 0;
  if (std::sscanf(text.c_str(), "%lf,%lf%c", &theta, &phi, &extra) != 2 || theta < 0 || theta > 90)
    throw Error(std::string("synth: --") + what + " must be theta,phi in degrees with 0 <= theta <= 90, not '" + text + "'");
  return direction_from_spherical({deg_to_rad(theta), deg_to_rad(phi)});
}
}  // namespace

Command add_synth_command(CLI::App& app) {
  struct Options {
    std::string model, view, light, out;
  };
  auto o = std::make_shared<Options>();
  CLI::App* sub = app.add_subcommand("synth", "Synthesise a texture from a model for a view and a light direction");
  sub->add_option("MODEL", o->model, "Model file (.btfm)")->required()->check(CLI::ExistingFile);
  sub->add_option("--view", o->view, "View direction theta,phi in degrees")->required();
  sub->add_option("--light", o->light, "Light direction theta,phi in degrees")->required();
  sub->add_option("--out", o->out, "Image to write (.exr float; .png/.tif 16-bit linear)")->required();
  return {sub, [o] {
            const Eigen::Vector3d v = parse_direction(o->view, "view"), l = parse_direction(o->light, "light");
            refuse_output_inside_input(o->out, o->model);
            const model::Model m = model::load_model(o->model);
            const model::Synthesizer s(m);
            bool clamped = false;
            const Image img = s.render(v, l, &clamped);
            ImageWriteOptions w;
            w.transfer = Transfer::Linear;
            // As its help says: .exr float (the default for .exr would be half), .png/.tif 16-bit.
            const std::string ext = std::filesystem::path(o->out).extension().string();
            if (ext == ".exr" || ext == ".EXR") w.depth = PixelDepth::Float;
            write_atomically(o->out, [&](const std::filesystem::path& tmp) { save_image(img, tmp, w); });
            std::printf("btfkit synth: %dx%d texture -> %s%s\n", img.width, img.height, o->out.c_str(),
                        clamped ? " (a direction lies outside the sampled ones: clamped to their boundary)" : "");
            return 0;
          }};
}

}  // namespace btfkit::cli
