// btfkit hdr: merge an exposure bracket into one linear radiance image (docs/radiometry.md). The
// merge is calibration/hdr_merge; this file reads the photos, converts DN options to value units,
// writes the outputs crash-safely and prints the summary.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "calibration/hdr_merge.hpp"
#include "cli/commands.hpp"
#include "cli/common_options.hpp"
#include "cli/transfer_option.hpp"
#include "core/atomic_file.hpp"
#include "core/error.hpp"
#include "core/image.hpp"

namespace btfkit::cli {
namespace fs = std::filesystem;

namespace {

struct HdrCommandOptions {
  std::vector<std::string> images;
  std::vector<double> exposures_us;
  std::string dark, out, transfer = "auto";
  std::vector<std::string> darks;  // one per image
  double black_level_dn = 0, white_level_dn = -1, gain_dn = 0, read_noise_dn = 0, margin = 0.02;
  int bits = 16, threads = 0;
  bool json = false, quiet = false;
};

// "merged.exr" -> "merged.samples.png", beside it.
fs::path samples_path(const fs::path& out) { return fs::path(out).replace_extension(".samples.png"); }

nlohmann::json summary_json(const HdrCommandOptions& o, const calibration::HdrResult& r, double full_scale) {
  nlohmann::json exposures = nlohmann::json::array();
  for (size_t i = 0; i < o.images.size(); ++i)
    exposures.push_back({{"image", o.images[i]},
                         {"exposure_us", o.exposures_us[i]},
                         {"saturated_pixels", r.saturated_per_exposure[i]}});
  const auto& n = r.noise;
  return {{"output", o.out},
          {"samples", samples_path(o.out).string()},
          {"width", r.radiance.width},
          {"height", r.radiance.height},
          {"channels", r.radiance.channels},
          {"unit", "linear value (1 = full scale) per microsecond of exposure"},
          {"bits", o.bits},
          {"saturation_threshold", r.saturation_threshold},
          {"saturation_threshold_dn", r.saturation_threshold * full_scale},
          {"exposures", exposures},
          {"noise",
           {{"estimated", n.estimated},
            {"samples", n.samples},
            {"gain", n.gain},
            {"read_noise", n.read_noise},
            {"gain_dn_per_electron", n.gain * full_scale},
            {"read_noise_dn", n.read_noise * full_scale},
            {"read_noise_electrons", n.read_noise / n.gain}}},
          {"pixels", r.pixels()},
          {"all_saturated", r.all_saturated},
          {"no_valid_sample", r.no_valid_sample},
          {"dark_brighter", r.dark_brighter},
          {"samples_below_black", r.samples_below_black},
          {"masked", r.masked()}};
}

void print_summary(const HdrCommandOptions& o, const calibration::HdrResult& r, double full_scale) {
  const double pixels = double(r.pixels());
  std::printf("btfkit hdr: %zu exposures merged into %s (%dx%dx%d, radiance in value per microsecond)\n",
              o.images.size(), o.out.c_str(), r.radiance.width, r.radiance.height, r.radiance.channels);
  std::printf("  saturated at %.6g (%.1f DN at %d bits):\n", r.saturation_threshold, r.saturation_threshold * full_scale,
              o.bits);
  for (size_t i = 0; i < o.images.size(); ++i)
    std::printf("  %-32s %10.6g us: %ld pixels saturated (%.2f%%)\n", fs::path(o.images[i]).filename().c_str(),
                o.exposures_us[i], r.saturated_per_exposure[i], 100.0 * double(r.saturated_per_exposure[i]) / pixels);
  const auto& n = r.noise;
  std::printf("  sensor noise %s: gain %.4g of full scale per electron (%.4g DN/e-, %.0f e- full scale), read noise %.4g (%.3g DN, "
              "%.3g e-)\n",
              n.estimated ? ("estimated from " + std::to_string(n.samples) + " exposure-pair samples").c_str() : "given",
              n.gain, n.gain * full_scale, 1 / n.gain, n.read_noise, n.read_noise * full_scale, n.read_noise / n.gain);
  std::printf("  masked %ld pixels (%.3f%%): %ld saturated in every exposure (kept as a lower bound, count 0), %ld "
              "without a valid sample (%ld where the dark is brighter than the photo)\n",
              r.masked(), 100.0 * double(r.masked()) / pixels, r.all_saturated, r.no_valid_sample, r.dark_brighter);
  if (r.samples_below_black > 0)
    std::printf("  %ld samples below the black, kept as measured (noise around black)\n", r.samples_below_black);
  std::printf("  samples used per pixel: %s\n", samples_path(o.out).c_str());
}

}  // namespace

Command add_hdr_command(CLI::App& app) {
  auto o = std::make_shared<HdrCommandOptions>();
  CLI::App* sub = app.add_subcommand(
      "hdr", "Merge an exposure bracket into one linear radiance image (noise-optimal weights, float EXR)");
  sub->add_option("--images", o->images, "The bracket's photos, linear (16-bit TIFF/PNG, EXR) or 8-bit with --transfer")
      ->required()
      ->check(CLI::ExistingFile);
  sub->add_option("--exposures-us", o->exposures_us, "Exposure of each photo in microseconds, comma-separated")
      ->required()
      ->delimiter(',');
  auto* dark = sub->add_option("--dark", o->dark, "Dark frame to subtract (a mean of dark frames, same size)")
                   ->check(CLI::ExistingFile);
  auto* darks = sub->add_option("--darks", o->darks,
                                "One dark frame per photo, in their order, comma-separated (dark current grows with the "
                                "exposure: each exposure's own mean dark frame)")
                    ->delimiter(',')
                    ->excludes(dark)
                    ->check(CLI::ExistingFile);
  sub->add_option("--black-level", o->black_level_dn, "Black level to subtract, DN at --bits (default 0)")
      ->excludes(dark)
      ->excludes(darks)
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--white-level", o->white_level_dn, "Clipping level, DN at --bits (default: full scale)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--bits", o->bits, "Bit depth the DN options refer to (default 16)")->check(CLI::Range(1, 32));
  sub->add_option("--saturation-margin", o->margin,
                  "Samples at or above white level x (1 - margin) are dropped as saturated (default 0.02)")
      ->check(CLI::Range(0.0, 0.5));
  sub->add_option("--gain", o->gain_dn, "Sensor gain, DN per electron at --bits (variance slope; default: estimated)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--read-noise", o->read_noise_dn, "Read noise, DN at --bits (default: estimated)")
      ->check(CLI::PositiveNumber);
  add_transfer_option(sub, o->transfer);
  add_threads_option(sub, o->threads);
  sub->add_option("--out", o->out, "Merged radiance to write (float EXR); NAME.samples.png beside it")->required();
  sub->add_flag("--json", o->json, "Print the summary as JSON on stdout");
  sub->add_flag("--quiet,-q", o->quiet, "Print nothing but errors");
  return {sub, [o, sub] {
            const fs::path out = o->out;
            if (out.extension() != ".exr" && out.extension() != ".EXR")
              throw Error("hdr: --out " + o->out + " must be an .exr file (the merge is float radiance)");
            if (o->exposures_us.size() != o->images.size())
              throw Error("hdr: " + std::to_string(o->exposures_us.size()) + " exposures for " +
                          std::to_string(o->images.size()) + " images: give one exposure per image");
            const double full_scale = std::ldexp(1.0, o->bits) - 1;
            calibration::HdrOptions h;
            h.black_level = o->black_level_dn / full_scale;
            if (o->white_level_dn > 0) h.white_level = o->white_level_dn / full_scale;
            h.saturation_margin = o->margin;
            h.threads = o->threads;
            if (sub->count("--gain")) h.gain = o->gain_dn / full_scale;
            if (sub->count("--read-noise")) h.read_noise = o->read_noise_dn / full_scale;
            h.validate();
            ImageLoadOptions load;
            load.transfer = parse_transfer(o->transfer);
            std::vector<Image> images;
            images.reserve(o->images.size());
            for (const auto& f : o->images) images.push_back(load_image(f, load));
            if (!o->dark.empty()) h.dark = load_image(o->dark, load);
            for (const auto& f : o->darks) h.darks.push_back(std::make_shared<const Image>(load_image(f, load)));
            const calibration::HdrResult r = calibration::merge_bracket(images, o->exposures_us, h);

            Image counts = r.samples_used;  // 8-bit PNG of the count itself: DN = samples used
            for (float& v : counts.pixels) v = std::min(v, 255.0f) / 255.0f;
            ImageWriteOptions float_exr, count_png;
            float_exr.depth = PixelDepth::Float;
            count_png.depth = PixelDepth::U8;
            count_png.transfer = Transfer::Linear;
            // The count first, inside the radiance's write: a complete .exr always has its count beside it.
            write_atomically(out, [&](const fs::path& tmp) {
              save_image(r.radiance, tmp, float_exr);
              write_atomically(samples_path(out), [&](const fs::path& tmp2) { save_image(counts, tmp2, count_png); });
            });
            if (o->json) std::printf("%s\n", summary_json(*o, r, full_scale).dump(2).c_str());
            else if (!o->quiet) print_summary(*o, r, full_scale);
            return 0;
          }};
}

}  // namespace btfkit::cli
