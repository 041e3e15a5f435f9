// Bonn UBO2014 .btf files (input/ubo_btf): the fields as written by tests/support/ubo_btf_writer.hpp
// in the documented layout, the colour models against their formulas, and damaged files.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <random>

#include "core/error.hpp"
#include "input/ubo_btf.hpp"
#include "support/temp_dir.hpp"
#include "support/ubo_btf_writer.hpp"

using namespace btfkit;
using btfkit::test::TempDir;
using btfkit::test::UboBtfSpec;

namespace {

constexpr float kDeg = float(M_PI / 180);

// 2 views, 3 lights at known directions, 4x3 texels, three channels in half, float and double.
UboBtfSpec known_spec() {
  UboBtfSpec s = test::random_ubo_spec(2, 3, 4, 3, {{2, 2}, {4, 1}, {8, 3}});
  s.views = {{0, 0}, {60 * kDeg, 90 * kDeg}};
  s.lights = {{0, 0}, {45 * kDeg, 0}, {30 * kDeg, 180 * kDeg}};
  s.channel_names = {"Y", "U", "V"};
  return s;
}

std::string error_of(const std::filesystem::path& file) {
  try {
    input::read_ubo_btf(file);
  } catch (const FileError& e) {
    return e.what();
  }
  return "(read without an error)";
}

std::string error_of(const TempDir& dir, const UboBtfSpec& s) {
  const auto file = dir / "x.btf";
  test::write_ubo_btf(file, s);
  return error_of(file);
}

}  // namespace

TEST_CASE("a UBO2014 .btf file reads back its header, directions and factors as written", "[ubo_btf]") {
  TempDir dir("ubo");
  const UboBtfSpec s = known_spec();
  test::write_ubo_btf(dir / "m.btf", s);
  const input::UboBtf b = input::read_ubo_btf(dir / "m.btf");
  CHECK(b.version == 4);
  CHECK(b.measurement_setup == "test dome");
  CHECK(b.image_sensor == "test camera");
  CHECK(b.light_source == "test LEDs");
  CHECK(b.texels_per_mm == 10.0f);
  CHECK_FALSE(b.cosine_in_data);
  CHECK(b.xml == "<measurement/>");
  CHECK(b.channel_names == std::vector<std::string>{"Y", "U", "V"});
  CHECK(b.width == 4);
  CHECK(b.height == 3);
  REQUIRE(b.views() == 2);
  REQUIRE(b.lights() == 3);
  CHECK(b.angles() == 6);
  CHECK(b.texels() == 12);
  // theta from the normal, phi from +x towards +y (float angles: 1e-7).
  CHECK((b.view_dirs[0] - Eigen::Vector3d(0, 0, 1)).norm() < 1e-7);
  CHECK((b.view_dirs[1] - Eigen::Vector3d(0, std::sqrt(3.0) / 2, 0.5)).norm() < 1e-7);
  CHECK((b.light_dirs[1] - Eigen::Vector3d(std::sqrt(0.5), 0, std::sqrt(0.5))).norm() < 1e-7);
  CHECK((b.light_dirs[2] - Eigen::Vector3d(-0.5, 0, std::sqrt(3.0) / 2)).norm() < 1e-7);
  REQUIRE(b.channels.size() == 3);
  for (size_t c = 0; c < 3; ++c) {
    const auto& want = s.channels[c];
    const auto& got = b.channels[c];
    CHECK(got.components == int(want.components));
    REQUIRE(got.U.size() == want.U.size());
    REQUIRE(got.SxV.size() == want.SxV.size());
    // Half and float exactly as stored; double to the nearest float.
    for (size_t i = 0; i < want.U.size(); ++i) CHECK(got.U[i] == float(test::ubo_stored(want.U[i], want.scalar_size)));
    for (size_t i = 0; i < want.SxV.size(); ++i)
      CHECK(got.SxV[i] == float(test::ubo_stored(want.SxV[i], want.scalar_size)));
  }
  // Halves really are rounded to 11 bits: the first channel's values differ from the doubles.
  CHECK(std::abs(b.channels[0].U[0] - s.channels[0].U[0]) > 1e-9);
  CHECK(std::abs(b.channels[0].U[0] - s.channels[0].U[0]) < 1e-3);
}

TEST_CASE("a UBO2014 .btf file: older versions, the cosine flag, rotations and the PCA transform", "[ubo_btf]") {
  TempDir dir("ubo");
  SECTION("version 1 has no cosine flag, XML or channel names: R, G, B") {
    UboBtfSpec s = known_spec();
    s.version = 1;
    test::write_ubo_btf(dir / "v1.btf", s);
    const input::UboBtf b = input::read_ubo_btf(dir / "v1.btf");
    CHECK(b.version == 1);
    CHECK(b.xml.empty());
    CHECK(b.channel_names == std::vector<std::string>{"R", "G", "B"});
    CHECK(b.channels[2].SxV.back() == float(s.channels[2].SxV.back()));
  }
  SECTION("version 2 has the cosine flag") {
    UboBtfSpec s = known_spec();
    s.version = 2;
    s.cosine = true;
    test::write_ubo_btf(dir / "v2.btf", s);
    CHECK(input::read_ubo_btf(dir / "v2.btf").cosine_in_data);
  }
  SECTION("the rotations (the signature's final R) are read past") {
    UboBtfSpec s = known_spec();
    s.rotations = {{1, 0, 0, 0, 1, 0, 0, 0, 1}, {0, 1, 0, -1, 0, 0, 0, 0, 1}};
    test::write_ubo_btf(dir / "r.btf", s);
    CHECK(input::read_ubo_btf(dir / "r.btf").channels[0].U.size() == s.channels[0].U.size());
  }
  SECTION("the colour transformation is stored row-major, the mean beside it") {
    UboBtfSpec s = known_spec();
    s.color_model = 3;
    s.transform = {1, 2, 3, 4, 5, 6, 7, 8, 10};
    s.mean = {0.25f, 0.5f, 0.75f};
    test::write_ubo_btf(dir / "pca.btf", s);
    const input::UboBtf b = input::read_ubo_btf(dir / "pca.btf");
    CHECK(b.color_model == input::UboColorModel::Pca);
    CHECK(b.color_transform(0, 1) == 2.0f);
    CHECK(b.color_transform(1, 0) == 4.0f);
    CHECK(b.color_transform(2, 2) == 10.0f);
    CHECK(b.color_mean == Eigen::Vector3f(0.25f, 0.5f, 0.75f));
  }
}

TEST_CASE("UBO2014 colour models are undone as Bonn's btflib does", "[ubo_btf]") {
  // Bonn's YUV inverse, written out (btflib undecorrelate.m).
  auto yuv = [](double Y, double U, double V) {
    return std::array<double, 3>{Y + 1.13983 * V, Y - 0.39465 * U - 0.5806 * V, Y + 2.03211 * U};
  };
  const double eps = 1e-5;
  input::UboBtf b;
  b.channels.resize(3);
  b.color_transform << 1, 2, 3, 4, 5, 6, 7, 8, 10;
  b.color_mean = Eigen::Vector3f(0.25f, 0.5f, 0.75f);
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> uniform(-1.5f, 0.5f);
  const long n = 50;
  std::vector<float> d0(n), d1(n), d2(n);
  for (long i = 0; i < n; ++i) {
    d0[size_t(i)] = uniform(rng);
    d1[size_t(i)] = uniform(rng);
    d2[size_t(i)] = uniform(rng);
  }
  struct Case {
    input::UboColorModel model;
    std::function<std::array<double, 3>(double, double, double)> rgb;
  };
  const std::vector<Case> cases = {
      {input::UboColorModel::Rgb, [](double a, double b_, double c) { return std::array<double, 3>{a, b_, c}; }},
      {input::UboColorModel::Yuv, yuv},
      {input::UboColorModel::Pca,
       [](double a, double b_, double c) {  // the row vector (a, b, c) times T, plus the mean
         return std::array<double, 3>{a * 1 + b_ * 4 + c * 7 + 0.25, a * 2 + b_ * 5 + c * 8 + 0.5,
                                      a * 3 + b_ * 6 + c * 10 + 0.75};
       }},
      {input::UboColorModel::YCoCg,
       [](double Y, double Co, double Cg) { return std::array<double, 3>{Y + Co - Cg, Y + Cg, Y - Co - Cg}; }},
      {input::UboColorModel::YlogUV, [&](double a, double U, double V) { return yuv(std::exp(a) - eps, U, V); }},
      {input::UboColorModel::YlogUlogVlog,
       [&](double a, double U, double V) {
         auto unlog = [&](double x) { return (x < 0 ? -1 : 1) * std::exp(std::abs(x)) * eps; };
         return yuv(std::exp(a) - eps, unlog(U), unlog(V));
       }},
      {input::UboColorModel::YlogUdivYVdivY,
       [&](double a, double u, double v) {
         const double Y = std::exp(a) - eps;
         return yuv(Y, u * (Y + eps), v * (Y + eps));
       }},
      {input::UboColorModel::RgbLog,
       [&](double a, double b_, double c) {
         return std::array<double, 3>{std::exp(a) - eps, std::exp(b_) - eps, std::exp(c) - eps};
       }},
  };
  for (const Case& c : cases) {
    INFO(input::ubo_color_model_name(c.model));
    b.color_model = c.model;
    std::vector<float> out(size_t(3 * n), NAN);
    input::ubo_undecorrelate(b, {d0.data(), d1.data(), d2.data()}, n, out.data());
    for (long i = 0; i < n; ++i) {
      const auto want = c.rgb(d0[size_t(i)], d1[size_t(i)], d2[size_t(i)]);
      for (int k = 0; k < 3; ++k) CHECK(out[size_t(3 * i + k)] == Approx(want[size_t(k)]).epsilon(2e-6).margin(1e-5));
    }
  }
}

TEST_CASE("damaged or foreign .btf files are one clear error naming the file", "[ubo_btf][hostile]") {
  TempDir dir("ubo");
  const auto file = dir / "x.btf";
  const UboBtfSpec good = known_spec();
  REQUIRE(error_of(dir, good) == "(read without an error)");

  SECTION("every truncation of the file, at every byte, says where the file ends") {
    const std::string bytes = test::ubo_btf_bytes(good);
    for (size_t n = 0; n < bytes.size(); ++n) {
      std::ofstream(file, std::ios::binary | std::ios::trunc) << bytes.substr(0, n);
      const std::string e = error_of(file);
      INFO(n << " bytes: " << e);
      REQUIRE(e.find(file.string()) != std::string::npos);
      REQUIRE(e.find("truncated: the file ends inside ") != std::string::npos);
    }
  }
  SECTION("other signatures are named, and so is the one btfkit reads") {
    UboBtfSpec s = good;
    s.signature = "!FMF12FCER";
    CHECK_THAT(error_of(dir, s), Catch::Contains("has the signature '!FMF12FCER' (Bonn's full matrix factorisation, FMF): "
                                                 "btfkit reads only Bonn's UBO2014 format '!DFMF08FCR'"));
    s.signature = "!PVF06FCR_";
    CHECK_THAT(error_of(dir, s), Catch::Contains("'!PVF06FCR_' (Bonn's per-view factorisation, PVF)"));
    std::ofstream(file, std::ios::binary | std::ios::trunc) << std::string("PK\x03\x04\x14\0\0\0\0\0 and more", 20);
    CHECK_THAT(error_of(file), Catch::Contains("has the signature 'PK" + std::string(8, '?') + "'"));
  }
  SECTION("bytes after the last channel") {
    UboBtfSpec s = good;
    s.trailing = "xyz";
    CHECK_THAT(error_of(dir, s), Catch::Contains("has 3 bytes after its last channel"));
  }
  SECTION("a header whose size is not its fields'") {
    UboBtfSpec s = good;
    s.header_size_change = 4;
    CHECK_THAT(error_of(dir, s), Catch::Contains("its header says it is"));
  }
  SECTION("an unknown version") {
    UboBtfSpec s = good;
    s.version = 5;
    CHECK_THAT(error_of(dir, s), Catch::Contains("has header version 5: btfkit reads versions 1 to 4"));
  }
  SECTION("a count no file could hold is refused before anything is allocated") {
    UboBtfSpec s = good;
    s.views_count = 0xffffffffu;
    CHECK_THAT(error_of(dir, s), Catch::Contains("views is 4294967295: it must be from 1 to 65535"));
    s = good;
    s.width = 100000;
    s.height = 100000;
    CHECK_THAT(error_of(dir, s), Catch::Contains("has a texture of 100000x100000 texels"));
    s = good;
    s.width = 10000;  // 10^8 texels: allowed, but its factors are not in the file
    s.height = 10000;
    for (auto& c : s.channels) c.cols = 100000000;
    CHECK_THAT(error_of(dir, s), Catch::Contains("truncated: the file ends inside channel 0's factors"));
  }
  SECTION("views whose lights differ") {
    UboBtfSpec s = good;
    s.view_lights = {std::nullopt, std::vector<std::array<float, 2>>{{0, 0}, {45 * kDeg, 0}}};
    CHECK_THAT(error_of(dir, s), Catch::Contains("view 1 has 2 lights, view 0 has 3: btfkit needs the same lights for every view"));
    s.view_lights = {std::nullopt, std::vector<std::array<float, 2>>{{0, 0}, {45 * kDeg, 0}, {31 * kDeg, 180 * kDeg}}};
    const std::string e = error_of(dir, s);
    CHECK_THAT(e, Catch::Contains("view 1's light 2 is ") && Catch::Contains(" degrees from view 0's"));
    CHECK(std::stod(e.substr(e.find("light 2 is ") + 11)) == Approx(1.0).epsilon(1e-4));
  }
  SECTION("a direction below the surface or not finite") {
    UboBtfSpec s = good;
    s.lights[1][0] = 100 * kDeg;
    CHECK_THAT(error_of(dir, s), Catch::Contains("view 0's light 1 points below the surface (theta = 100.0"));
    s = good;
    s.views[1][1] = NAN;
    CHECK_THAT(error_of(dir, s), Catch::Contains("view 1's direction is not finite"));
  }
  SECTION("factors that are not finite, in half, float or double") {
    for (size_t c : {0, 1, 2}) {
      UboBtfSpec s = good;
      s.channels[c].SxV[5] = c == 0 ? 1e6 : INFINITY;  // 1e6 is beyond a half: infinite
      CHECK_THAT(error_of(dir, s), Catch::Contains("channel " + std::to_string(c) + "'s SxV holds a value that is not finite"));
    }
    UboBtfSpec s = good;
    s.channels[1].U[0] = NAN;
    CHECK_THAT(error_of(dir, s), Catch::Contains("channel 1's U holds a value that is not finite"));
  }
  SECTION("factorisations of the wrong size, the other layout, or components that cannot be") {
    UboBtfSpec s = good;
    s.channels[1].rows = 7;
    CHECK_THAT(error_of(dir, s), Catch::Contains("channel 1 is a 7 x 12 factorisation, but the file's 2 views x 3 lights "
                                                 "and 4x3 texels need 6 x 12"));
    s = good;
    s.channels[0].rows = 12;
    s.channels[0].cols = 6;
    CHECK_THAT(error_of(dir, s), Catch::Contains("channel 0 has its texels in U and its directions in SxV"));
    s = good;
    s.channels[2].components = 0;
    CHECK_THAT(error_of(dir, s), Catch::Contains("channel 2 has 0 components: it must have from 1 to 6"));
    s = good;
    s.channels[0].scalar_size = 3;
    CHECK_THAT(error_of(dir, s), Catch::Contains("channel 0 has scalars of 3 bytes"));
  }
  SECTION("colour models btfkit does not decode, and channel counts that do not fit the model") {
    UboBtfSpec s = good;
    s.color_model = 2;
    CHECK_THAT(error_of(dir, s), Catch::Contains("uses colour model 2 (CIELAB"));
    s.color_model = 7;
    CHECK_THAT(error_of(dir, s), Catch::Contains("uses colour model 7: btfkit decodes the colour models 0, 1, 3, 4, 9, 10, 11 and 12"));
    s = test::random_ubo_spec(2, 3, 4, 3, {{2, 2}}, 11);
    CHECK_THAT(error_of(dir, s), Catch::Contains("has 1 channels, but its colour model Ylog_UdivY_VdivY (11) is of 3"));
    s.color_model = 0;  // one channel of plain values is fine
    CHECK(error_of(dir, s) == "(read without an error)");
  }
}

// Not a test: the fuzz target's seeds (tests/fuzz/corpus/ubo_btf/), written by scripts/fuzz-seeds.sh
// through this hidden case into the folder named by BTFKIT_FUZZ_SEED_DIR.
TEST_CASE("write the UBO2014 .btf fuzz seeds", "[.fuzz-seeds]") {
  const char* dir = std::getenv("BTFKIT_FUZZ_SEED_DIR");
  REQUIRE(dir);
  UboBtfSpec s = known_spec();  // half, float and double channels, version 4
  s.color_model = 11;
  test::write_ubo_btf(std::filesystem::path(dir) / "ylog-half-float-double.btf", s);
  s = test::random_ubo_spec(3, 2, 2, 2, {{2, 1}}, 0, 5);  // one plain channel, version 1
  s.version = 1;
  test::write_ubo_btf(std::filesystem::path(dir) / "rgb-v1-one-channel.btf", s);
  s = test::random_ubo_spec(1, 4, 3, 2, {{4, 2}, {4, 1}, {4, 1}}, 3, 6);  // PCA, with rotations
  s.transform = {1, 2, 3, 4, 5, 6, 7, 8, 10};
  s.rotations = {{1, 0, 0, 0, 1, 0, 0, 0, 1}};
  test::write_ubo_btf(std::filesystem::path(dir) / "pca-rotations.btf", s);
}
