// btfkit eval: how well a model reproduces its data, against PCA at the same storage, and how well
// it predicts directions it was not built from. The evaluation is model/evaluate's; this parses
// and prints.
#include <cstdio>
#include <memory>

#include <nlohmann/json.hpp>

#include "input/btf_input.hpp"
#include "cli/commands.hpp"
#include "cli/common_options.hpp"
#include "cli/format.hpp"
#include "core/error.hpp"
#include "core/json_io.hpp"
#include "model/evaluate.hpp"
#include "model/model_file.hpp"

namespace btfkit::cli {

Command add_eval_command(CLI::App& app) {
  struct Options {
    std::string model, input, novel, directions = "measured";
    int holdout = 4, threads = 0;
    bool json = false, per_image = false, allow_incomplete = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* sub = app.add_subcommand("eval", "Evaluate a model: error per image, PCA at matched storage, held-out directions");
  sub->add_option("MODEL", o->model, "Model file (.btfm)")->required()->check(CLI::ExistingFile);
  sub->add_option("INPUT", o->input, "The rectified set, Bonn folder, Bonn .zip or UBO2014 .btf it was built from")->required();
  sub->add_option("--holdout", o->holdout, "Lights and views to leave out, one at a time, for the interpolation test (default 4 each)")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--novel", o->novel,
                  "A second capture of the material at other directions (rectified set, Bonn folder/zip or .btf): "
                  "predict each of its images from the model")
      ->check(CLI::ExistingPath);
  sub->add_option("--directions", o->directions,
                  "Rectified sets (INPUT and --novel): view directions measured (default; per view, the mean of its "
                  "photos' measured directions) or nominal (the session's)")
      ->check(CLI::IsMember({"measured", "nominal"}));
  sub->add_flag("--per-image", o->per_image, "Print every image's row, not only the summary");
  sub->add_flag("--allow-incomplete", o->allow_incomplete,
                "Evaluate on rectified sets whose rectification stopped early (refused otherwise)");
  add_threads_option(sub, o->threads, "Decode threads");
  sub->add_flag("--json", o->json, "Machine-readable results on stdout");
  return {sub, [o] {
            const model::Model m = model::load_model(o->model);
            std::string kind;
            input::BtfInputOptions in;
            in.threads = o->threads;
            // Bonn images are decoded as the model was built from them.
            try {
              in.transfer = parse_transfer(json_field_or<std::string>(m.metadata, "transfer", "auto", "metadata"));
            } catch (const std::exception& e) {
              throw FileError(o->model, e.what());
            }
            in.directions = rectify::parse_direction_source(o->directions);
            in.allow_incomplete = o->allow_incomplete;
            const model::BtfData data = input::load_btf_input(o->input, in, kind);
            model::EvaluationOptions eo;
            eo.holdout = o->holdout;
            eo.data_name = o->input;
            model::Evaluation e = model::evaluate(m, data, eo);
            if (!o->novel.empty()) {
              std::string novel_kind;
              e.novel = model::evaluate_novel(m, input::load_btf_input(o->novel, in, novel_kind), o->novel, e.peak);
            }
            if (o->json) {
              std::printf("%s\n", model::to_json(e, {o->model, o->input, o->directions}).dump(2).c_str());
              return 0;
            }
            std::printf("btfkit eval: %s on %s (%ld images; RMSE in the data's units, %s; PSNR against %g)\n",
                        o->model.c_str(), o->input.c_str(), long(e.images), e.units.c_str(), e.peak);
            if (!o->novel.empty()) std::printf("  view directions of --novel: %s\n", o->directions.c_str());
            if (o->per_image) {
              std::printf("  %-6s %-6s %-14s %-14s\n", "light", "view", "TT RMSE", "PCA RMSE");
              for (const model::ImageScore& r : e.per_image)
                std::printf("  %-6ld %-6ld %-14.5g %-14.5g\n", long(r.light), long(r.view), r.tensortextures_rmse, r.pca_rmse);
            }
            std::printf("  %-34s %-12s %-10s %s\n", "", "RMSE", "PSNR", "storage (floats)");
            std::printf("  %-34s %-12.5g %-10.2f %ld\n", "TensorTextures, sampled images", e.tensortextures.rmse,
                        e.tensortextures.psnr_db, long(e.tensortextures.storage_floats));
            // Filled values (no image, masked texels) are never scored: say how much of each figure's data they were.
            auto filled = [](const model::Coverage& c) {
              return c.filled_fraction > 0 ? ", " + format_percent(c.filled_fraction) + " of its values filled, not scored" : std::string();
            };
            std::printf("  %-34s %-12.5g %-10.2f %ld (%ld components)\n", "PCA at matched storage", e.pca.rmse, e.pca.psnr_db,
                        long(e.pca.storage_floats), long(e.pca.components));
            if (e.tensortextures.coverage.filled_fraction > 0)
              std::printf("  (both over the %ld measured values: %s of the data were filled, not scored)\n",
                          long(e.tensortextures.coverage.measured_values),
                          format_percent(e.tensortextures.coverage.filled_fraction).c_str());
            const model::HeldOut& lights = e.held_out_lights;
            if (!lights.slices.empty())
              std::printf("  %-34s %-12.5g %-10.2f (%zu lights left out, one at a time%s)\n", "TensorTextures, held-out lights",
                          lights.rmse, lights.psnr_db, lights.slices.size(), filled(lights.coverage).c_str());
            const model::HeldOut& views = e.held_out_views;
            if (!views.slices.empty())
              std::printf("  %-34s %-12.5g %-10.2f (%zu views left out, one at a time%s)\n", "TensorTextures, held-out views",
                          views.rmse, views.psnr_db, views.slices.size(), filled(views.coverage).c_str());
            if (e.novel) {
              const model::NovelEvaluation& n = *e.novel;
              std::printf("  %-34s %-12.5g %-10.2f (%ld images of %s", "TensorTextures, new directions", n.rmse, n.psnr_db,
                          n.images, o->novel.c_str());
              if (n.clamped) std::printf(", %ld outside the sampled directions", n.clamped);
              std::printf("%s)\n  %-34s %-12.5g %-10.2f (for comparison)\n", filled(n.coverage).c_str(),
                          "  nearest sampled pair instead", n.nearest_rmse, n.nearest_psnr_db);
            }
            return 0;
          }};
}

}  // namespace btfkit::cli
