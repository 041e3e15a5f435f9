// btfkit build and eval on Bonn UBO2014 .btf files (written by tests/support/ubo_btf_writer.hpp).
#include <cstdio>
#include <fstream>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "core/image.hpp"
#include "support/run_btfkit.hpp"
#include "support/temp_dir.hpp"
#include "support/ubo_btf_writer.hpp"

using Catch::Matchers::Contains;
using Catch::Matchers::StartsWith;
namespace fs = std::filesystem;
using btfkit::test::run_btfkit;

// Under AddressSanitizer a process keeps freed memory in its quarantine (256 MB by default) and
// maps shadow memory besides, so its resident size says nothing of btfkit's own: the memory limit
// is checked in the release tree only (there the build peaked at 210 MiB under 256 MiB).
#if defined(__SANITIZE_ADDRESS__)
#define BTFKIT_UNDER_ASAN
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define BTFKIT_UNDER_ASAN
#endif
#endif

namespace {

// 5 lights x 4 views, 6x5 texels, RGB (colour model 0) in floats. Each component's angular
// factor is separable, U[(v, l), k] = a_k(l) b_k(v), with a and b shared by the channels: the
// tensor then has rank exactly 2 in the light and the view modes.
btfkit::test::UboBtfSpec separable_spec() {
  btfkit::test::UboBtfSpec s = btfkit::test::random_ubo_spec(4, 5, 6, 5, {{4, 2}, {4, 2}, {4, 2}}, 0, 11);
  const double a[2][5] = {{1.0, 0.9, 0.8, 0.7, 0.6}, {0.3, -0.2, 0.4, -0.1, 0.2}};
  const double b[2][4] = {{1.0, 0.8, 0.9, 0.7}, {-0.3, 0.2, 0.25, -0.1}};
  for (auto& ch : s.channels)
    for (size_t v = 0; v < 4; ++v)
      for (size_t l = 0; l < 5; ++l)
        for (size_t k = 0; k < 2; ++k) ch.U[(v * 5 + l) * 2 + k] = a[k][l] * b[k][v];
  return s;
}

}  // namespace

TEST_CASE("btfkit build and eval read a UBO2014 .btf file", "[cli][model][ubo_btf]") {
  btfkit::test::TempDir dir("cli-ubo");
  const fs::path file = dir / "carpet.btf", model = dir / "m.btfm";
  btfkit::test::write_ubo_btf(file, separable_spec());
  const auto b = run_btfkit("build " + file.string() + " --out " + model.string() + " --ranks 0,2,2 --json", dir.path);
  INFO(b.err);
  REQUIRE(b.code == 0);
  const auto j = nlohmann::json::parse(b.out);
  CHECK(j["input_kind"] == "Bonn .btf");
  CHECK(j["lights"] == 5);
  CHECK(j["views"] == 4);
  CHECK(j["texels"] == 6 * 5 * 3);
  // Rank 2 in both modes: kept whole at ranks 2, 2 (float rounding only), not at rank 1 (below).
  // The reported error is sqrt(||D||^2 - ||T||^2) / ||D|| from float-summed Grams: its floor is
  // about sqrt(float epsilon) = 2.4e-4, not zero (the reconstruction itself is checked by eval).
  CHECK(j["relative_error"].get<double>() < 1e-3);
  CHECK(j["singular_values"]["illum"][1].get<double>() > 1e-2 * j["singular_values"]["illum"][0].get<double>());
  // (Singular values come from the Gram matrices of float data: zero shows as about sqrt(1e-7).)
  CHECK(j["singular_values"]["illum"][2].get<double>() < 1e-3 * j["singular_values"]["illum"][0].get<double>());
  const auto b1 = run_btfkit("build " + file.string() + " --out " + (dir / "m1.btfm").string() + " --ranks 0,1,2 --json",
                             dir.path);
  REQUIRE(b1.code == 0);
  CHECK(nlohmann::json::parse(b1.out)["relative_error"].get<double>() > 0.01);
  const auto e = run_btfkit("eval " + model.string() + " " + file.string() + " --holdout 0 --json", dir.path);
  INFO(e.err);
  REQUIRE(e.code == 0);
  const auto ej = nlohmann::json::parse(e.out);
  CHECK(ej["images"] == 20);
  CHECK(ej["tensortextures"]["rmse"].get<double>() < 1e-5);

  SECTION("btfkit info summarises the file") {
    const auto i = run_btfkit("info " + file.string() + " --json", dir.path);
    REQUIRE(i.code == 0);
    const auto ij = nlohmann::json::parse(i.out);
    CHECK(ij["kind"] == "Bonn .btf");
    CHECK(ij["views"] == 4);
    CHECK(ij["lights"] == 5);
    CHECK(ij["width"] == 6);
    CHECK(ij["height"] == 5);
    CHECK(ij["color_model"] == "RGB (0)");
    CHECK(ij["channels"][2]["components"] == 2);
    CHECK(ij["tensor_bytes"] == 6 * 5 * 3 * 20 * 4);
    const auto text = run_btfkit("info " + file.string(), dir.path);
    CHECK_THAT(text.out, Contains("views      4, theta 0.0..60.0 deg") && Contains("lights     5 per view, theta 0.0..60.0 deg"));
  }
  SECTION("a Bonn folder of the same values, as EXR images, builds the same model") {
    // The expected texture of each (light, view): the factors' products, in double here.
    const auto s = separable_spec();
    fs::create_directories(dir / "folder");
    for (int v = 0; v < 4; ++v)
      for (int l = 0; l < 5; ++l) {
        btfkit::Image img(6, 5, 3);
        for (int p = 0; p < 30; ++p)
          for (int c = 0; c < 3; ++c) {
            const auto& ch = s.channels[size_t(c)];
            double sum = 0;
            for (size_t k = 0; k < 2; ++k)
              sum += double(float(ch.U[size_t((v * 5 + l) * 2) + k])) * double(float(ch.SxV[size_t(p) * 2 + k]));
            img.pixels[size_t(p * 3 + c)] = float(sum);
          }
        char name[64];
        std::snprintf(name, sizeof name, "tl%03d pl%03d tv%03d pv%03d.exr", 15 * l, 70 * l, 20 * v, 50 * v);
        btfkit::save_image(img, dir / "folder" / name, {btfkit::PixelDepth::Float});
      }
    const auto f = run_btfkit("build " + (dir / "folder").string() + " --out " + (dir / "f.btfm").string() +
                                  " --ranks 0,2,2 --json",
                              dir.path);
    REQUIRE(f.code == 0);
    const auto jf = nlohmann::json::parse(f.out);
    for (const char* mode : {"illum", "view"})
      for (size_t k = 0; k < 2; ++k)
        CHECK(jf["singular_values"][mode][k].get<double>() ==
              Approx(j["singular_values"][mode][k].get<double>()).epsilon(1e-5));
  }
  SECTION("another Bonn format, or --transfer, is a one-line error and writes no model") {
    auto s = separable_spec();
    s.signature = "!FMF12FCER";
    btfkit::test::write_ubo_btf(dir / "fmf.btf", s);
    const auto r = run_btfkit("build " + (dir / "fmf.btf").string() + " --out " + (dir / "x.btfm").string(), dir.path);
    CHECK(r.code == 1);
    CHECK_THAT(r.err, StartsWith("btfkit: error: ") && Contains("fmf.btf: has the signature '!FMF12FCER'"));
    CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
    const auto t = run_btfkit("build " + file.string() + " --transfer srgb --out " + (dir / "x.btfm").string(), dir.path);
    CHECK(t.code == 1);
    CHECK_THAT(t.err, Contains("carpet.btf: is a .btf file, whose values are linear as stored: --transfer does not apply"));
    CHECK_FALSE(fs::exists(dir / "x.btfm"));
  }
}

TEST_CASE("a .btf file larger than the memory limit builds out of core, under the limit, to the in-memory model",
          "[cli][model][ubo_btf][streamed]") {
  btfkit::test::TempDir dir("cli-ubo-big");
  // 40 x 40 directions of 128 x 128 RGB texels: a 315 MB tensor from a file of under 1 MB.
  const fs::path file = dir / "big.btf";
  btfkit::test::write_ubo_btf(file, btfkit::test::random_ubo_spec(40, 40, 128, 128, {{4, 4}, {4, 3}, {4, 2}}, 0, 21));
  const std::string ranks = " --ranks 0,6,5 --json -q";
  const auto mem = run_btfkit("build " + file.string() + " --out " + (dir / "a.btfm").string() + ranks, dir.path);
  const auto ooc = run_btfkit("build " + file.string() + " --out " + (dir / "b.btfm").string() + ranks +
                                  " --memory-limit 256M",
                              dir.path);
  INFO(mem.err << ooc.err);
  REQUIRE(mem.code == 0);
  REQUIRE(ooc.code == 0);
  const auto a = nlohmann::json::parse(mem.out), b = nlohmann::json::parse(ooc.out);
  CHECK(a["data_bytes"] == 40 * 40 * 128 * 128 * 3 * 4);
  CHECK(a["memory"]["out_of_core"] == false);
  CHECK(a["memory"]["peak_rss_bytes"].get<double>() > 256.0 * 1048576);  // in memory it would not fit
  CHECK(b["memory"]["out_of_core"] == true);                            // so it chose out of core itself
#ifndef BTFKIT_UNDER_ASAN
  CHECK(b["memory"]["peak_rss_bytes"].get<double>() <= 256.0 * 1048576);
#endif
  for (const char* mode : {"illum", "view"})
    for (size_t k = 0; k < a["singular_values"][mode].size(); ++k)
      CHECK(b["singular_values"][mode][k].get<double>() ==
            Approx(a["singular_values"][mode][k].get<double>()).epsilon(1e-6).margin(1e-6 * a["singular_values"][mode][0].get<double>()));
  CHECK(b["relative_error"].get<double>() == Approx(a["relative_error"].get<double>()).epsilon(1e-6));
}
