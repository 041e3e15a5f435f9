// btfkit report: the report page of a run (render/report.hpp), from a run's folder or its parts.
#include <algorithm>
#include <cstdio>
#include <memory>

#include <nlohmann/json.hpp>

#include "cli/commands.hpp"
#include "cli/common_options.hpp"
#include "cli/invocation.hpp"
#include "core/atomic_file.hpp"
#include "core/error.hpp"
#include "core/json_io.hpp"
#include "core/output_paths.hpp"
#include "input/btf_input.hpp"
#include "model/model_file.hpp"
#include "rectify/rectified_set.hpp"
#include "render/report.hpp"

namespace btfkit::cli {

Command add_report_command(CLI::App& app) {
  struct Options {
    std::string dir, out, session, rectified, model, novel, directions = "measured";
    std::vector<std::string> renders;
    int holdout = 4, threads = 0;
    bool json = false, quiet = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* sub = app.add_subcommand(
      "report", "Write a run's report page (index.html): contact sheets, rectification quality, spectra, "
                "error against storage, predictions and renderings");
  sub->add_option("DIR", o->dir,
                  "A run's folder: its session/, rectified/, model.btfm, novel-rectified/ and render/*/ are used "
                  "where they exist (the demo's layout); the options below name them one by one")
      ->check(CLI::ExistingDirectory);
  sub->add_option("--out", o->out, "Folder of the report (index.html and its pictures; default DIR/report)");
  sub->add_option("--session", o->session, "The capture session (contact sheet of its frames)")->check(CLI::ExistingDirectory);
  sub->add_option("--rectified", o->rectified, "The rectified set the model was built from")->check(CLI::ExistingDirectory);
  sub->add_option("--model", o->model, "The model (.btfm)")->check(CLI::ExistingFile);
  sub->add_option("--novel", o->novel, "A rectified set at other directions (predictions)")->check(CLI::ExistingPath);
  sub->add_option("--render", o->renders, "A `btfkit render` output folder (repeatable)")->check(CLI::ExistingDirectory);
  sub->add_option("--holdout", o->holdout, "Lights and views left out one at a time (default 4 each)")
      ->check(CLI::Range(0, 1000));
  sub->add_option("--directions", o->directions, "View directions of rectified sets: measured (default) or nominal")
      ->check(CLI::IsMember({"measured", "nominal"}));
  add_threads_option(sub, o->threads, "Decode threads");
  sub->add_flag("--json", o->json, "Print the report's numbers (report.json) on stdout");
  sub->add_flag("-q,--quiet", o->quiet, "No progress lines");
  return {sub, [o] {
            const std::filesystem::path dir = o->dir;
            auto pick = [&](const std::string& given, const char* name) -> std::filesystem::path {
              if (!given.empty()) return given;
              if (!dir.empty() && std::filesystem::exists(dir / name)) return dir / name;
              return {};
            };
            render::ReportInputs in;
            in.session = pick(o->session, "session");
            in.rectified = pick(o->rectified, "rectified");
            in.model_file = pick(o->model, "model.btfm");
            const std::filesystem::path novel = pick(o->novel, "novel-rectified");
            if (in.model_file.empty()) throw Error("report: no model: give --model, or a DIR holding model.btfm");
            if (in.rectified.empty()) throw Error("report: no data: give --rectified, or a DIR holding rectified/");
            for (const auto& r : o->renders) in.renders.emplace_back(r);
            if (o->renders.empty() && !dir.empty() && std::filesystem::is_directory(dir / "render"))
              for (const auto& e : std::filesystem::directory_iterator(dir / "render"))
                if (std::filesystem::exists(e.path() / "render.json")) in.renders.push_back(e.path());
            std::sort(in.renders.begin(), in.renders.end());
            const std::filesystem::path out = !o->out.empty() ? std::filesystem::path(o->out)
                                              : !dir.empty()   ? dir / "report"
                                                               : throw Error("report: give --out, or a DIR");
            for (const auto& input : {in.session, in.rectified, in.model_file, novel})
              if (!input.empty()) refuse_output_inside_input(out, input);
            const model::Model m = model::load_model(in.model_file);
            input::BtfInputOptions bi;
            bi.threads = o->threads;
            bi.transfer = parse_transfer(json_field_or<std::string>(m.metadata, "transfer", "auto", "metadata"));
            bi.directions = rectify::parse_direction_source(o->directions);
            std::string kind;
            const model::BtfData data = input::load_btf_input(in.rectified, bi, kind);
            model::BtfData novel_data;
            in.model = &m, in.data = &data, in.data_name = in.rectified.string();
            if (!novel.empty()) {
              novel_data = input::load_btf_input(novel, bi, kind);
              in.novel = &novel_data, in.novel_name = novel.string();
            }
            // How the inputs were made: as recorded (the model's build, each rendering), or the
            // command that reproduces the numbers (eval) and the set's source (rectify).
            in.commands["eval"] = "btfkit eval " + in.model_file.string() + " " + in.rectified.string() +
                                  (novel.empty() ? "" : " --novel " + novel.string());
            in.commands["build"] = json_field_or<std::string>(m.metadata, "command", "", "metadata");
            const rectify::RectifiedSet set = rectify::read_rectified_set(in.rectified, false);
            in.commands["rectify"] = "btfkit rectify " + set.header.source + " --out " + in.rectified.string();
            std::string renders;
            for (const auto& r : in.renders) {
              const nlohmann::json j = nlohmann::json::parse(read_file(r / "render.json"), nullptr, false);
              if (j.is_object() && j.contains("command")) renders += (renders.empty() ? "" : "; ") + j["command"].get<std::string>();
            }
            in.commands["render"] = renders;
            in.commands["report"] = invocation();
            render::ReportOptions ro;
            ro.evaluation.holdout = o->holdout;
            const bool quiet = o->quiet || o->json;
            const render::ReportSummary s = render::write_report(in, out, ro, [&](const std::string& what) {
              if (!quiet) std::fprintf(stderr, "btfkit report: %s\n", what.c_str());
            });
            if (o->json) {
              std::printf("%s\n", read_file(out / "report.json").c_str());
              return 0;
            }
            std::printf("btfkit report: %s (%ld files); open it in a browser\n", s.index.c_str(), s.files);
            return 0;
          }};
}

}  // namespace btfkit::cli
