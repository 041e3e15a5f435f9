// The data tensor of a UBO2014 .btf file (input/ubo_btf_data) against the definition: per texel,
// light and view, a plain double dot product of the stored factors, then Bonn's colour model.
#include <catch2/catch.hpp>

#include <cmath>

#include "input/ubo_btf_data.hpp"
#include "support/temp_dir.hpp"
#include "support/ubo_btf_writer.hpp"

using namespace btfkit;
using btfkit::test::TempDir;

namespace {

// Decorrelated channel c of texel p at angle a, from the spec's values as the file holds them.
double stored_value(const test::UboBtfSpec& s, size_t c, size_t a, size_t p) {
  const auto& ch = s.channels[c];
  double sum = 0;
  for (size_t k = 0; k < ch.components; ++k)
    sum += test::ubo_stored(ch.U[a * ch.components + k], ch.scalar_size) *
           test::ubo_stored(ch.SxV[p * ch.components + k], ch.scalar_size);
  return sum;
}

}  // namespace

TEST_CASE("a .btf file's data tensor equals the factors' products, texel by texel", "[ubo_btf]") {
  TempDir dir("ubo");
  // Model 11 (log luminance, chroma over luminance), the three channels of different ranks.
  test::UboBtfSpec s = test::random_ubo_spec(3, 4, 5, 4, {{2, 3}, {2, 1}, {4, 2}}, 11, 3);
  for (double& u : s.channels[0].U) u = 0.2 * u - 0.5;  // a log luminance in a plausible range
  test::write_ubo_btf(dir / "m.btf", s);
  const input::UboBtf btf = input::read_ubo_btf(dir / "m.btf");
  const model::BtfData data = input::assemble_ubo_btf(btf, 2);
  REQUIRE(data.D.shape() == std::vector<model::Index>{5 * 4 * 3, 4, 3});
  CHECK(data.width == 5);
  CHECK(data.height == 4);
  CHECK(data.channels == 3);
  CHECK(data.light_dirs == btf.light_dirs);
  CHECK(data.view_dirs == btf.view_dirs);
  CHECK(data.missing_images == 0);
  CHECK(data.filled_values == 0);
  CHECK(data.present == std::vector<char>(12, 1));
  const double eps = 1e-5;
  double largest = 0;
  for (size_t v = 0; v < 3; ++v)
    for (size_t l = 0; l < 4; ++l)
      for (size_t y = 0; y < 4; ++y)
        for (size_t x = 0; x < 5; ++x) {
          const size_t a = v * 4 + l, p = y * 5 + x;  // the file's angle (views outer) and texel (x fastest)
          const double Y = std::exp(stored_value(s, 0, a, p)) - eps;
          const double U = stored_value(s, 1, a, p) * (Y + eps), V = stored_value(s, 2, a, p) * (Y + eps);
          const double rgb[3] = {Y + 1.13983 * V, Y - 0.39465 * U - 0.5806 * V, Y + 2.03211 * U};
          for (size_t c = 0; c < 3; ++c) {
            const float got = data.D.at({model::Index(p * 3 + c), model::Index(l), model::Index(v)});
            largest = std::max(largest, std::abs(got - rgb[c]));
          }
        }
  CHECK(largest < 2e-6);

  SECTION("a block of texels decodes alone, into rows with a stride") {
    const long first = 7, count = 6, ld = count * 3 + 5;
    std::vector<float> out(size_t(ld * btf.angles()), -99.0f);
    input::decode_ubo_texels(btf, first, count, out.data(), ld);
    for (long a = 0; a < btf.angles(); ++a) {
      for (long i = 0; i < count * 3; ++i)
        REQUIRE(out[size_t(a * ld + i)] == data.D.data()[(first * 3 + i) + data.D.dim(0) * a]);
      for (long i = count * 3; i < ld; ++i) REQUIRE(out[size_t(a * ld + i)] == -99.0f);  // untouched
    }
    CHECK_THROWS_WITH(input::decode_ubo_texels(btf, 18, 3, out.data(), ld),
                      Catch::Contains("texels 18 to 21 are not a block of the file's 20"));
  }
  SECTION("a log luminance that overflows a float is refused, naming the texel, light and view") {
    test::UboBtfSpec big = s;
    for (auto& x : big.channels[0].SxV) x = 0;
    big.channels[0].SxV[size_t(7 * 3)] = 100;  // texel (2, 1): exp(100 U) overflows where U > 0.9
    big.channels[0].U.assign(big.channels[0].U.size(), 0);
    big.channels[0].U[size_t((2 * 4 + 1) * 3)] = 1;  // view 2, light 1
    test::write_ubo_btf(dir / "big.btf", big);
    CHECK_THROWS_WITH(input::assemble_ubo_btf(input::read_ubo_btf(dir / "big.btf"), 2),
                      Catch::Contains("big.btf: decodes to a value that is not finite at texel (2, 1), light 1, view 2"));
  }
}
