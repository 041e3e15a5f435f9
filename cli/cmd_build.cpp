// btfkit build: the TensorTextures model of a rectified set or Bonn BTF data (folder, .zip, UBO2014 .btf).
#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <optional>
#include <cstdio>
#include <memory>
#include <sstream>

#include <nlohmann/json.hpp>

#include "cli/commands.hpp"
#include "cli/common_options.hpp"
#include "cli/invocation.hpp"
#include "cli/distribution.hpp"
#include "cli/transfer_option.hpp"
#include "cli/format.hpp"
#include "core/error.hpp"
#include "core/json_io.hpp"
#include "core/memory.hpp"
#include "core/progress.hpp"
#include "core/output_paths.hpp"
#include "input/btf_input.hpp"
#include "model/grid_completion.hpp"
#include "model/model_file.hpp"
#include "model/out_of_core.hpp"

namespace btfkit::cli {
namespace fs = std::filesystem;
namespace {

nlohmann::json view_directions_json(const rectify::ModelViewDirections& d) {
  nlohmann::json views = nlohmann::json::array();
  for (const auto& v : d.views) {
    if (v.dir.isZero()) continue;
    views.push_back({{"view", v.view}, {"dir", json_vec3(v.dir)}, {"images", v.images}, {"measured", v.measured},
                     {"spread_deg", v.spread_deg}, {"from_nominal_deg", v.from_nominal_deg}, {"nominal", v.fell_back}});
  }
  return {{"source", rectify::direction_source_name(d.source)}, {"images", d.images},
          {"without_pose", d.without_pose}, {"views_nominal", d.views_fell_back},
          {"max_spread_deg", d.max_spread_deg}, {"views", views}};
}

void print_view_directions(const rectify::ModelViewDirections& d) {
  double max_from_nominal = 0;
  int worst_view = -1;
  for (const auto& v : d.views)
    if (v.measured && v.spread_deg == d.max_spread_deg) worst_view = v.view;
  for (const auto& v : d.views) max_from_nominal = std::max(max_from_nominal, v.from_nominal_deg);
  if (d.source == rectify::DirectionSource::Nominal) {
    std::printf("  views      nominal directions (the session's)");
  } else {
    std::printf("  views      measured directions: per view, the mean over its images");
    if (worst_view >= 0) std::printf("; spread max %.4f deg (view %d)", d.max_spread_deg, worst_view);
  }
  if (d.images > d.without_pose) std::printf("; measured vs nominal up to %.3f deg", max_from_nominal);
  std::printf("\n");
  if (d.source == rectify::DirectionSource::Measured && d.without_pose > 0)
    std::printf("  note       %ld of %ld images have no measured pose (rectified without a camera model); "
                "%ld view(s) use their nominal direction\n",
                d.without_pose, d.images, d.views_fell_back);
}

// decompose_streamed with a progress line per pass; across the processes of btfkit-mpi, the
// Grams summed and T gathered onto the first process (which alone returns all of T).
model::TensorTextures decompose_out_of_core(model::TexelBlockSource& source, const model::DecompositionOptions& d,
                                            const model::MemoryPlan& memory, bool quiet, const Distribution& procs,
                                            model::Index texels, int channels, const fs::path& scratch) {
  model::StreamingOptions so;
  so.scratch_dir = scratch;
  so.block_rows = memory.block_rows;
  so.max_basis_bytes = memory.model_share_bytes;
  std::unique_ptr<Progress> progress;
  int current = 0;
  if (!quiet)
    so.progress = [&](int pass, int passes, const std::string& name, model::Index done) {
      if (pass != current) {
        if (progress) progress->finish();
        current = pass;
        progress = std::make_unique<Progress>("pass " + std::to_string(pass) + "/" + std::to_string(passes) + " " + name,
                                              long(source.texels()), "rows");
      }
      progress->advance(long(done) - progress->done());
    };
  if (procs.size > 1) {
    so.sum = [&](model::MatrixXd& m) { procs.sum(m.data(), size_t(m.size())); };
    so.gather = [&](model::Tensor& basis) {
      std::vector<int> counts(size_t(procs.size)), offsets(size_t(procs.size));
      for (int r = 0; r < procs.size; ++r) {
        const model::RowRange slab = model::process_slab(texels, channels, r, procs.size);
        counts[size_t(r)] = int(slab.rows);
        offsets[size_t(r)] = int(slab.first);
      }
      const model::Index cells = basis.dim(1) * basis.dim(2), rows = basis.dim(0);
      model::Tensor whole;
      if (procs.rank == 0) whole = model::Tensor::uninitialized({texels, basis.dim(1), basis.dim(2)});
      for (model::Index c = 0; c < cells; ++c)  // per (light, view) column of T: each slab into its rows
        procs.gather(basis.data() + c * rows, procs.rank == 0 ? whole.data() + c * texels : nullptr, counts, offsets);
      if (procs.rank != 0) return false;
      basis = std::move(whole);
      return true;
    };
  }
  model::TensorTextures t = model::decompose_streamed(source, d, so);
  if (progress) progress->finish();
  return t;
}

}  // namespace

Command add_build_command(CLI::App& app) {
  struct Options {
    std::string input, out, ranks, method = "sthosvd", transfer = "auto", directions = "measured", fill, memory_limit,
        scratch;
    double target_error = 0, turntable_angle = NAN, hooi_tolerance = model::DecompositionOptions{}.hooi_tolerance;
    int threads = 0, hooi_sweeps = model::DecompositionOptions{}.hooi_iterations;
    bool json = false, truncate_texels = false, allow_incomplete = false, out_of_core = false, quiet = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* sub = app.add_subcommand("build", "Build a TensorTextures model (N-mode SVD) from a rectified set or Bonn BTF data");
  sub->add_option("INPUT", o->input, "Rectified set directory, a folder of Bonn BTF images, a Bonn .zip, or a Bonn UBO2014 .btf file")->required();
  sub->add_option("--out", o->out, "Model file to write (.btfm)")->required();
  sub->add_option("--ranks", o->ranks, "Ranks kept: texel,illum,view (0 = all; a texel rank truncates the texel mode too)");
  sub->add_option("--target-error", o->target_error, "Instead of ranks: the largest relative error allowed")
      ->check(CLI::Range(0.0, 1.0));
  sub->add_flag("--truncate-texels", o->truncate_texels, "With --target-error: truncate the texel mode as well (the error budget shared by three modes)");
  sub->add_option("--method", o->method, "hosvd, sthosvd (default) or hooi")->check(CLI::IsMember({"hosvd", "sthosvd", "hooi"}));
  sub->add_option("--hooi-sweeps", o->hooi_sweeps, "HOOI: at most this many sweeps (default 100)")->check(CLI::Range(1, 100000));
  sub->add_option("--hooi-tolerance", o->hooi_tolerance,
                  "HOOI: stop when a sweep improves the relative error by less than this fraction of it (default 1e-8)")
      ->check(CLI::Range(0.0, 1.0));
  add_transfer_option(sub, o->transfer);
  sub->add_option("--directions", o->directions,
                  "Rectified sets: view directions measured (default; per view, the mean of its photos' measured "
                  "directions) or nominal (the session's)")
      ->check(CLI::IsMember({"measured", "nominal"}));
  sub->add_option("--fill", o->fill,
                  "Cells of the (light, view) grid without an image: mean (each texel's mean; the default, except for "
                  "a turntable session, which must choose) or complete (an iterated low-rank fit, docs/model.md)")
      ->check(CLI::IsMember({"complete", "mean"}));
  sub->add_option("--turntable-angle", o->turntable_angle,
                  "Rectified sets: only the images taken at this turntable angle (degrees)");
  add_threads_option(sub, o->threads, "Decode threads");
  sub->add_flag("--allow-incomplete", o->allow_incomplete,
                "Model a rectified set whose rectification stopped early (refused otherwise, naming what is missing)");
  sub->add_flag("--out-of-core", o->out_of_core,
                "Build without holding the data tensor: images are decoded once into a scratch file and read back "
                "in blocks, a .btf file's blocks decoded as needed (automatic when the build would not fit in "
                "--memory-limit; docs/model-performance.md)");
  sub->add_option("--memory-limit", o->memory_limit,
                  "Memory the build may use, e.g. 8G, 512M (default: 80% of this machine's memory); a build that "
                  "would not fit runs out of core");
  sub->add_option("--scratch", o->scratch, "Out of core: the folder of the scratch files, the decoded images and their projection (default: the model's folder)");
  sub->add_flag("-q,--quiet", o->quiet, "No progress lines (out of core)");
  sub->add_flag("--json", o->json, "Machine-readable summary on stdout");
  return {sub, [o] {
            const auto start = std::chrono::steady_clock::now();
            model::DecompositionOptions d;
            d.method = model::parse_method(o->method);
            d.target_error = o->target_error;
            d.hooi_iterations = o->hooi_sweeps;
            d.hooi_tolerance = o->hooi_tolerance;
            if (o->truncate_texels && !(o->target_error > 0))
              throw Error("build: --truncate-texels goes with --target-error (with --ranks, give the texel rank)");
            d.truncate_texels = o->truncate_texels;
            if (!o->ranks.empty()) {
              if (o->target_error > 0) throw Error("build: give --ranks or --target-error, not both");
              // Strictly decimal whole numbers: "1e3" or "0x10" are refused, not read as 1 and 0.
              const Error bad("build: --ranks must be three whole numbers texel,illum,view (0: full rank), not '" + o->ranks + "'");
              std::stringstream ss(o->ranks);
              std::string part;
              std::vector<long> r;
              while (std::getline(ss, part, ',')) {
                long v = -1;
                const auto [end, ec] = std::from_chars(part.data(), part.data() + part.size(), v);
                if (ec != std::errc() || end != part.data() + part.size() || v < 0)
                  throw bad;
                r.push_back(v);
              }
              if (r.size() != 3 || o->ranks.back() == ',')
                throw bad;
              d.texel_rank = r[0];
              d.illum_rank = r[1];
              d.view_rank = r[2];
            }
            input::BtfInputOptions in;
            in.threads = o->threads;
            in.allow_incomplete = o->allow_incomplete;
            refuse_output_inside_input(o->out, o->input);
            in.transfer = parse_transfer(o->transfer);
            in.directions = rectify::parse_direction_source(o->directions);
            if (!std::isnan(o->turntable_angle)) in.turntable_angle = o->turntable_angle;
            const input::BtfInputPlan plan = input::plan_btf_input(o->input, in);
            const std::string& kind = plan.kind;
            const rectify::ModelViewDirections& dirs = plan.view_directions;
            const input::TensorRows rows = input::tensor_rows(plan);
            // btfkit-mpi: this process's slab of texel rows; the first gathers all of T.
            const Distribution& procs = distribution();
            const model::RowRange slab = procs.size > 1
                                             ? model::process_slab(rows.rows, rows.channels, procs.rank, procs.size)
                                             : model::RowRange{0, rows.rows};
            const bool quiet = o->quiet || procs.rank != 0;
            model::MemoryPlanInput mi;
            mi.texels = slab.rows;
            mi.model_texels = procs.rank == 0 ? rows.rows : slab.rows;
            mi.lights = plan.lights;
            mi.views = plan.views;
            mi.channels = rows.channels;
            mi.decomposition = d;
            mi.memory_limit = o->memory_limit.empty() ? 0.8 * double(physical_memory_bytes()) / procs.local_size
                                                      : parse_byte_size(o->memory_limit, "--memory-limit");
            mi.force_out_of_core = o->out_of_core || procs.size > 1;
            mi.resident_bytes = double(resident_bytes());
            const model::MemoryPlan memory = model::plan_memory(mi);
            if (memory.out_of_core && o->fill == "complete")
              throw Error("build: --fill complete needs the data tensor in memory, and this build runs out of core (" +
                          std::string(o->out_of_core ? "--out-of-core" : "it would not fit in the memory limit") +
                          "): use --fill mean, or a larger --memory-limit");
            const fs::path scratch = !o->scratch.empty() ? fs::path(o->scratch)
                                                         : fs::absolute(o->out).parent_path();
            if (memory.out_of_core && !plan.btf) refuse_output_inside_input(scratch / ".scratch", o->input);
            std::optional<Progress> images_progress;
            if (memory.out_of_core && !plan.btf && !quiet)
              images_progress.emplace("decode images", long(plan.images.size()), "images");
            input::StreamedInput streamed;
            model::BtfData data;
            if (memory.out_of_core)
              streamed = input::stream_btf_input(
                  plan, scratch, memory.block_rows, o->threads,
                  [&](long) {
                    if (images_progress) images_progress->advance();  // from the decoding threads
                  },
                  slab);
            else
              data = input::assemble_btf_input(plan, o->threads);
            if (images_progress) images_progress->finish();
            if (memory.out_of_core) data = std::move(streamed.data);
            if (procs.size > 1) {  // each process counted its slab's
              double filled = double(data.filled_values);
              procs.sum(&filled, 1);
              data.filled_values = long(filled);
            }
            const model::Index T = rows.rows, L = plan.lights, V = plan.views;
            const double load_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
            std::optional<model::GridCompletionReport> completion;
            if (data.missing_images > 0 && data.turntable && o->fill.empty())
              throw Error("build: a turntable session: each LED at each angle is a light, seen only by the views at that "
                          "angle, so " + std::to_string(data.missing_images) + " of " +
                          std::to_string(L * V) + " (light, view) cells have no image. Build one "
                          "angle at a time (--turntable-angle DEG), or fill the cells knowingly: --fill mean (each texel's "
                          "mean) or --fill complete (a low-rank completion; only directions shared between angles, on "
                          "the turntable's axis, tie them together, and on a simulated session it was less accurate than "
                          "the means: docs/model.md)");
            if (data.missing_images > 0 && o->fill == "complete") {
              try {
                completion = model::complete_grid(data.D, data.present);
              } catch (const Error& e) {
                if (!data.turntable) throw Error(std::string("build: ") + e.what() + " (--fill mean: each texel's mean instead)");
                throw Error("build: a turntable session: each LED at each angle is a light, seen only by the views at "
                            "that angle, so " + std::to_string(data.missing_images) + " of " +
                            std::to_string(L * V) + " (light, view) cells have no image, and the "
                            "angles share no light or view direction: no model can relate them (" + e.what() +
                            "). Add a camera or LED on the turntable's axis (its direction is the same at every angle), "
                            "or build one angle at a time (--turntable-angle DEG)");
              }
            }
            model::Model m;
            m.tt = memory.out_of_core
                       ? decompose_out_of_core(*streamed.source, d, memory, quiet, procs, rows.rows, rows.channels, scratch)
                       : model::decompose(data.D, d);
            if (procs.rank != 0) return 0;  // the first process writes the model and reports
            m.width = data.width;
            m.height = data.height;
            m.channels = data.channels;
            m.light_dirs = data.light_dirs;
            m.view_dirs = data.view_dirs;
            const double total_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
            m.metadata = {{"source", o->input}, {"source_kind", kind}, {"method", o->method},
                          {"transfer", o->transfer}, {"filled_values", data.filled_values}, {"missing_images", data.missing_images},
                          {"units", data.units}, {"fill", o->fill.empty() ? "mean" : o->fill},
                          {"turntable", data.turntable}, {"repeated_images", data.repeated_images},
                          {"unrectified_images", data.unrectified_images}, {"out_of_core", memory.out_of_core},
                          {"processes", procs.size}, {"command", invocation()}};
            if (!std::isnan(o->turntable_angle)) m.metadata["turntable_angle_deg"] = o->turntable_angle;
            if (!data.light_positions_mm.empty()) {
              nlohmann::json positions = nlohmann::json::array();
              for (const auto& p : data.light_positions_mm) positions.push_back(json_vec3(p));
              m.metadata["light_positions_mm"] = positions;  // per light, the order of light_dirs
            }
            nlohmann::json completion_json;
            if (completion)
              completion_json = {{"missing_cells", completion->missing_cells}, {"cells", completion->cells},
                                 {"illum_rank", completion->illum_rank}, {"view_rank", completion->view_rank},
                                 {"iterations", completion->changes.size()}, {"changes", completion->changes},
                                 {"converged", completion->converged}};
            if (completion) m.metadata["completion"] = completion_json;
            if (!dirs.views.empty()) m.metadata["view_directions"] = o->directions;
            model::save_model(o->out, m);
            const auto& t = m.tt;
            const std::uint64_t storage = std::uint64_t(t.storage_floats()) * 4;
            const std::uint64_t data_bytes = std::uint64_t(T) * std::uint64_t(L) * std::uint64_t(V) * 4;
            const std::uint64_t peak = peak_resident_bytes();
            const nlohmann::json memory_json = {{"out_of_core", memory.out_of_core}, {"limit_bytes", mi.memory_limit},
                                                {"block_rows", memory.block_rows}, {"peak_rss_bytes", peak},
                                                {"processes", procs.size}, {"command", invocation()}};
            nlohmann::json svs = {{"illum", t.illum_singular_values}, {"view", t.view_singular_values}};
            if (t.texels_truncated()) svs["texel"] = t.texel_singular_values;  // of T's texel unfolding
            if (o->json) {
              nlohmann::json j = {{"out", o->out}, {"input", o->input}, {"input_kind", kind}, {"method", o->method},
                                  {"texels", T}, {"lights", L}, {"views", V}, {"memory", memory_json},
                                  {"ranks", {{"texel", t.texels_truncated() ? t.U_texel.cols() : T},
                                             {"illum", t.U_illum.cols()}, {"view", t.U_view.cols()}}},
                                  {"singular_values", svs},
                                  {"storage_bytes", storage}, {"data_bytes", data_bytes},
                                  {"relative_error", t.relative_error}, {"hooi_errors", t.hooi_errors},
                                  {"hooi_converged", t.hooi_converged},
                                  {"filled_values", data.filled_values}, {"missing_images", data.missing_images},
                                  {"unrectified_images", data.unrectified_images},
                                  {"completion", completion_json},
                                  {"seconds", {{"load", load_s}, {"total", total_s}}}};
              if (!dirs.views.empty()) j["view_directions"] = view_directions_json(dirs);
              std::printf("%s\n", j.dump(2).c_str());
              return 0;
            }
            std::printf("btfkit build: %s %s -> %s (%s)\n", kind.c_str(), o->input.c_str(), o->out.c_str(), o->method.c_str());
            std::printf("  data       %ld texels (%dx%dx%d) x %ld lights x %ld views, %s", long(T), data.width,
                        data.height, data.channels, long(L), long(V), format_bytes(data_bytes).c_str());
            if (data.filled_values) std::printf(", %ld values filled (masked or missing)", data.filled_values);
            if (data.unrectified_images)
              std::printf("\n  note       incomplete set: %ld of its source's images were never rectified (--allow-incomplete)",
                          data.unrectified_images);
            if (completion)
              std::printf("\n  completion %ld of %ld cells had no image: completed at ranks %ld, %ld in %zu iterations "
                          "(last change %.2g; %s)",
                          completion->missing_cells, completion->cells, long(completion->illum_rank),
                          long(completion->view_rank), completion->changes.size(),
                          completion->changes.empty() ? 0.0 : completion->changes.back(),
                          completion->converged ? "converged" : "stopped at the iteration limit");
            std::printf("\n  ranks      illum %ld of %ld, view %ld of %ld, ", long(t.U_illum.cols()), long(L),
                        long(t.U_view.cols()), long(V));
            if (t.texels_truncated())
              std::printf("texel %ld of %ld\n", long(t.U_texel.cols()), long(t.texel_singular_values.size()));
            else
              std::printf("texel mode kept whole\n");
            auto print_sv = [](const char* name, const std::vector<double>& sv) {
              std::printf("  sv %-7s", name);
              for (size_t k = 0; k < sv.size(); ++k) std::printf("%s%.4g", k ? " " : " ", sv[k]);
              std::printf("\n");
            };
            print_sv("illum", t.illum_singular_values);
            print_sv("view", t.view_singular_values);
            if (t.texels_truncated()) print_sv("texel", t.texel_singular_values);
            if (!dirs.views.empty()) print_view_directions(dirs);
            std::printf("  storage    %s (%.1f%% of the data)\n", format_bytes(storage).c_str(), 100.0 * double(storage) / double(data_bytes));
            std::printf("  error      %.5f relative (RMS over the input)\n", t.relative_error);
            if (d.method == model::Method::Hooi)
              std::printf("  hooi       %zu sweeps, %s\n", t.hooi_errors.size(),
                          t.hooi_converged ? "converged" : "stopped at --hooi-sweeps before the tolerance");
            std::printf("  time       %s (load %s)\n", format_duration(total_s).c_str(), format_duration(load_s).c_str());
            std::printf("  memory     peak %s of the %s limit", format_bytes(peak).c_str(),
                        format_bytes(std::uint64_t(mi.memory_limit)).c_str());
            if (memory.out_of_core)
              std::printf(", out of core in blocks of %ld texel rows (%s)", long(memory.block_rows),
                          format_bytes(std::uint64_t(memory.block_bytes)).c_str());
            std::printf("\n");
            return 0;
          }};
}

}  // namespace btfkit::cli
