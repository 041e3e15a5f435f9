#include <unistd.h>

#include <atomic>
#include <catch2/catch.hpp>
#include <cfloat>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "core/error.hpp"
#include "support/temp_dir.hpp"
#include "core/image.hpp"

using btfkit::Image;
using btfkit::ImageLoadOptions;
using btfkit::ImageWriteOptions;
using btfkit::PixelDepth;
using btfkit::Transfer;
using btfkit::load_image;
using btfkit::save_image;
namespace fs = std::filesystem;

using btfkit::test::TempDir;

namespace {

// Uniform values in [0, 1] including both ends exactly; odd sizes catch stride mistakes.
Image noise_image(int w, int h, int c, unsigned seed = 1) {
  Image img(w, h, c);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> uniform(0.0f, 1.0f);
  for (float& v : img.pixels) v = uniform(rng);
  img.pixels[0] = 0.0f;
  img.pixels[1] = 1.0f;
  return img;
}

// Smooth content, what JPEG is meant for.
Image smooth_image(int w, int h, int c) {
  Image img(w, h, c);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int k = 0; k < c; ++k)
        img.at(x, y, k) = 0.5f + 0.4f * std::sin(0.05f * float(x) * float(k + 1) + 0.03f * float(y));
  return img;
}

bool is_alpha(int channels, int k) { return (channels == 4 && k == 3) || (channels == 2 && k == 1); }

// Largest |encode(a) - encode(b)| over colour samples; alpha samples are always compared linearly.
float max_error(const Image& a, const Image& b, const std::function<float(float)>& encode) {
  REQUIRE(a.width == b.width);
  REQUIRE(a.height == b.height);
  REQUIRE(a.channels == b.channels);
  float worst = 0.0f;
  for (size_t i = 0; i < a.pixels.size(); ++i) {
    const bool alpha = is_alpha(a.channels, int(i % size_t(a.channels)));
    const float ea = alpha ? a.pixels[i] : encode(a.pixels[i]);
    const float eb = alpha ? b.pixels[i] : encode(b.pixels[i]);
    worst = std::max(worst, std::abs(ea - eb));
  }
  return worst;
}

float identity(float v) { return v; }

void require_file_error(const std::function<void()>& action, const fs::path& path) {
  try {
    action();
    FAIL("expected btfkit::FileError");
  } catch (const btfkit::FileError& e) {
    INFO(e.what());
    CHECK(e.file() == path);
    CHECK_THAT(std::string(e.what()), Catch::Matchers::Contains(path.string()));
  }
}

std::string read_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void write_bytes(const fs::path& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size()));
}

}  // namespace

TEST_CASE("sRGB transfer functions match IEC 61966-2-1", "[image][srgb]") {
  using btfkit::linear_to_srgb;
  using btfkit::srgb_to_linear;
  CHECK(srgb_to_linear(0.0f) == 0.0f);
  CHECK(linear_to_srgb(0.0f) == 0.0f);
  CHECK(srgb_to_linear(1.0f) == Approx(1.0).margin(1e-7));
  CHECK(linear_to_srgb(1.0f) == Approx(1.0).margin(1e-7));
  // The knee: linear piece below, power piece above.
  CHECK(srgb_to_linear(0.04045f) == Approx(0.04045 / 12.92).epsilon(1e-6));
  CHECK(linear_to_srgb(0.0031308f) == Approx(0.0031308 * 12.92).epsilon(1e-6));
  CHECK(srgb_to_linear(0.02f) == Approx(0.02 / 12.92).epsilon(1e-6));
  CHECK(srgb_to_linear(0.5f) == Approx(0.21404114048223255).epsilon(1e-6));
  CHECK(linear_to_srgb(0.21404114f) == Approx(0.5).epsilon(1e-6));
  CHECK(linear_to_srgb(0.18f) == Approx(1.055 * std::pow(0.18, 1 / 2.4) - 0.055).epsilon(1e-6));

  SECTION("monotonic and mutually inverse on [0, 1]") {
    float previous_linear = -1.0f, previous_srgb = -1.0f;
    for (int i = 0; i <= 100000; ++i) {
      const float v = float(i) / 100000.0f;
      const float lin = srgb_to_linear(v), enc = linear_to_srgb(v);
      REQUIRE(lin >= previous_linear);
      REQUIRE(enc >= previous_srgb);
      previous_linear = lin;
      previous_srgb = enc;
      REQUIRE(linear_to_srgb(srgb_to_linear(v)) == Approx(v).margin(2e-7));
      REQUIRE(srgb_to_linear(linear_to_srgb(v)) == Approx(v).margin(2e-7));
    }
  }
  SECTION("the standard's own step at the encoding knee is negligible") {
    // The IEC pieces do not meet exactly: crossing 0.0031308 the encoding dips ~3e-8, which an
    // exact implementation must show, and which is far below one 16-bit code (1.5e-5).
    const float above = 0.0031308f;  // rounds up, so it is on the power piece
    const float below = std::nextafter(above, 0.0f);
    REQUIRE(double(below) <= 0.0031308);
    REQUIRE(double(above) > 0.0031308);
    const float step = linear_to_srgb(above) - linear_to_srgb(below);
    CHECK(step < 0.0f);
    CHECK(step > -5e-8f);
  }
}

TEST_CASE("integer round trips stay within half a code", "[image][io]") {
  TempDir dir;
  const float half_u8 = 0.5f / 255.0f + FLT_EPSILON;
  const float half_u16 = 0.5f / 65535.0f + FLT_EPSILON;
  const auto srgb = [](float v) { return btfkit::linear_to_srgb(v); };

  for (int channels : {1, 3, 4}) {
    DYNAMIC_SECTION(channels << " channels") {
      const Image original = noise_image(37, 23, channels);

      // 8-bit PNG, sRGB (Auto for U8): the error is half a code in the encoded domain.
      const fs::path png8 = dir / "srgb8.png";
      save_image(original, png8, {.depth = PixelDepth::U8});
      CHECK(max_error(original, load_image(png8), srgb) <= half_u8);

      // 8-bit PNG stored linearly: tagged linear, so Auto decodes it linearly.
      const fs::path png8_linear = dir / "linear8.png";
      save_image(original, png8_linear, {.depth = PixelDepth::U8, .transfer = Transfer::Linear});
      CHECK(max_error(original, load_image(png8_linear), identity) <= half_u8);

      // PNG's default depth is 16-bit linear.
      const fs::path png16 = dir / "linear16.png";
      save_image(original, png16);
      CHECK(max_error(original, load_image(png16), identity) <= half_u16);

      const fs::path png16_srgb = dir / "srgb16.png";
      save_image(original, png16_srgb, {.transfer = Transfer::SRGB});
      CHECK(max_error(original, load_image(png16_srgb), srgb) <= half_u16);

      const fs::path tif16 = dir / "linear16.tif";
      save_image(original, tif16);
      CHECK(max_error(original, load_image(tif16), identity) <= half_u16);

      const fs::path tif8 = dir / "srgb8.tiff";
      save_image(original, tif8, {.depth = PixelDepth::U8});
      CHECK(max_error(original, load_image(tif8), srgb) <= half_u8);
    }
  }
}

TEST_CASE("a two-channel PNG is grey plus linear alpha", "[image][io]") {
  TempDir dir;
  const Image original = noise_image(17, 9, 2);
  const fs::path path = dir / "ya.png";
  save_image(original, path, {.depth = PixelDepth::U8});
  const Image loaded = load_image(path);
  CHECK(max_error(original, loaded, btfkit::linear_to_srgb) <= 0.5f / 255.0f + FLT_EPSILON);
}

TEST_CASE("alpha is stored as given, not premultiplied", "[image][io]") {
  TempDir dir;
  Image original(4, 1, 4);
  for (int x = 0; x < 4; ++x) {
    original.at(x, 0, 0) = 0.8f;
    original.at(x, 0, 1) = 0.4f;
    original.at(x, 0, 2) = 0.2f;
    original.at(x, 0, 3) = 0.25f * float(x);  // including fully transparent
  }
  // 16-bit PNG/TIFF: half a code; half-float EXR: 2^-11 relative, values here are <= 0.8.
  const std::pair<const char*, float> cases[] = {{"rgba.png", 0.5f / 65535.0f + FLT_EPSILON},
                                                 {"rgba.tif", 0.5f / 65535.0f + FLT_EPSILON},
                                                 {"rgba.exr", 0.8f * std::ldexp(1.0f, -11)}};
  for (const auto& [name, bound] : cases) {
    const fs::path path = dir / name;
    save_image(original, path);
    INFO(name);
    CHECK(max_error(original, load_image(path), identity) <= bound);
  }
}

TEST_CASE("float round trips", "[image][io]") {
  TempDir dir;
  for (int channels : {1, 3, 4}) {
    Image original = noise_image(19, 11, channels, 7);
    // Floats keep what integers clamp: radiance above 1, negatives, tiny values.
    original.pixels[2] = 37.5f;
    original.pixels[3] = -0.25f;
    original.pixels[4] = 1e-6f;
    original.pixels[5] = 3e-8f;  // a half subnormal

    const fs::path exr_half = dir / "half.exr";  // Auto for .exr is half
    save_image(original, exr_half);
    const Image half = load_image(exr_half);
    REQUIRE(half.pixels.size() == original.pixels.size());
    for (size_t i = 0; i < original.pixels.size(); ++i) {
      // Round to nearest half: relative 2^-11 for normals, absolute 2^-25 for subnormals.
      const float v = original.pixels[i];
      const float bound = std::max(std::abs(v) * std::ldexp(1.0f, -11), std::ldexp(1.0f, -25));
      INFO("channels " << channels << " sample " << i << " value " << v);
      REQUIRE(std::abs(half.pixels[i] - v) <= bound);
    }

    const fs::path exr_float = dir / "float.exr";
    save_image(original, exr_float, {.depth = PixelDepth::Float});
    CHECK(load_image(exr_float).pixels == original.pixels);

    const fs::path tif_float = dir / "float.tif";
    save_image(original, tif_float, {.depth = PixelDepth::Float});
    CHECK(load_image(tif_float).pixels == original.pixels);
  }
}

TEST_CASE("JPEG round trip is close on smooth content", "[image][io]") {
  TempDir dir;
  for (int channels : {1, 3}) {
    const Image original = smooth_image(64, 48, channels);
    const fs::path path = dir / "smooth.jpg";
    save_image(original, path);  // Auto: 8-bit sRGB, quality 95
    const Image loaded = load_image(path);
    REQUIRE(loaded.channels == channels);
    double sum = 0;
    float worst = 0;
    for (size_t i = 0; i < original.pixels.size(); ++i) {
      const float err = std::abs(btfkit::linear_to_srgb(loaded.pixels[i]) - btfkit::linear_to_srgb(original.pixels[i]));
      sum += err;
      worst = std::max(worst, err);
    }
    INFO("channels " << channels << " mean " << sum / double(original.pixels.size()) << " max " << worst);
    CHECK(sum / double(original.pixels.size()) < 2.0 / 255.0);
    CHECK(worst < 12.0f / 255.0f);  // 4:2:0 chroma subsampling dominates the worst case
  }
}

TEST_CASE("integer formats clamp to 0..1", "[image][io]") {
  TempDir dir;
  Image original(5, 1, 1);
  original.pixels = {-0.5f, 1.5f, std::nanf(""), 0.25f, 1.0f};
  const fs::path path = dir / "clamped.png";
  save_image(original, path);
  const Image loaded = load_image(path);
  CHECK(loaded.pixels[0] == 0.0f);
  CHECK(loaded.pixels[1] == 1.0f);
  CHECK(loaded.pixels[2] == 0.0f);
  CHECK(loaded.pixels[3] == std::round(0.25f * 65535.0f) / 65535.0f);
  CHECK(loaded.pixels[4] == 1.0f);
}

TEST_CASE("an explicit load transfer overrides the file's tag", "[image][io]") {
  TempDir dir;
  const Image original = noise_image(9, 7, 3);
  const fs::path path = dir / "srgb.png";
  save_image(original, path, {.depth = PixelDepth::U8});
  // Decoding as linear returns the stored sRGB code values themselves.
  const Image raw = load_image(path, {.transfer = Transfer::Linear});
  REQUIRE(raw.pixels.size() == original.pixels.size());
  float worst = 0;
  for (size_t i = 0; i < raw.pixels.size(); ++i)
    worst = std::max(worst, std::abs(raw.pixels[i] - btfkit::linear_to_srgb(original.pixels[i])));
  CHECK(worst <= 0.5f / 255.0f + FLT_EPSILON);
}

TEST_CASE("PNG compression level is applied", "[image][io]") {
  TempDir dir;
  const Image original = smooth_image(128, 96, 3);
  const fs::path stored = dir / "level0.png", packed = dir / "level9.png";
  save_image(original, stored, {.png_compression = 0});
  save_image(original, packed, {.png_compression = 9});
  CHECK(fs::file_size(stored) > fs::file_size(packed));
  CHECK(load_image(stored).pixels == load_image(packed).pixels);
}

TEST_CASE("depths a format cannot hold are refused", "[image][io][errors]") {
  TempDir dir;
  const Image rgb = noise_image(8, 8, 3);

  const fs::path jpg = dir / "photo.jpg";
  save_image(rgb, jpg);
  const std::string before = read_bytes(jpg);
  require_file_error([&] { save_image(rgb, jpg, {.depth = PixelDepth::U16}); }, jpg);
  CHECK(read_bytes(jpg) == before);  // refused before the existing file was touched

  require_file_error([&] { save_image(noise_image(8, 8, 4), dir / "rgba.jpg"); }, dir / "rgba.jpg");
  require_file_error([&] { save_image(rgb, dir / "half.png", {.depth = PixelDepth::Half}); }, dir / "half.png");
  require_file_error([&] { save_image(rgb, dir / "u8.exr", {.depth = PixelDepth::U8}); }, dir / "u8.exr");
  require_file_error([&] { save_image(rgb, dir / "srgb.exr", {.transfer = Transfer::SRGB}); }, dir / "srgb.exr");
  require_file_error([&] { save_image(rgb, dir / "image.notaformat"); }, dir / "image.notaformat");

  Image inconsistent(4, 4, 3);
  inconsistent.pixels.pop_back();
  require_file_error([&] { save_image(inconsistent, dir / "bad.png"); }, dir / "bad.png");
  CHECK_FALSE(fs::exists(dir / "bad.png"));
}

// What survives where (OpenImageIO 2.4):
//   EXR   exposure and gain, as header attributes (float, so exposure is float-rounded);
//   PNG   exposure and gain, as tEXt chunks written in decimal (exact), because OIIO's PNG writer
//         drops numeric attributes;
//   TIFF  exposure only (EXIF ExposureTime); OIIO's TIFF writer drops other named attributes;
//   JPEG  exposure only (EXIF ExposureTime).
TEST_CASE("acquisition metadata round trips where the format keeps it", "[image][metadata]") {
  TempDir dir;
  Image original = noise_image(16, 8, 3);
  const double exposure = 1.0 / 60.0, gain = 2.5;
  original.meta.exposure_s = exposure;
  original.meta.gain = gain;
  const auto float_rounded = [](double v) { return Approx(double(float(v))).epsilon(1e-6); };

  SECTION("EXR keeps both") {
    const fs::path path = dir / "meta.exr";
    save_image(original, path);
    const Image loaded = load_image(path);
    REQUIRE(loaded.meta.exposure_s);
    CHECK(*loaded.meta.exposure_s == float_rounded(exposure));
    REQUIRE(loaded.meta.gain);
    CHECK(*loaded.meta.gain == gain);
  }
  SECTION("PNG keeps both, exactly") {
    const fs::path path = dir / "meta.png";
    save_image(original, path);
    const Image loaded = load_image(path);
    CHECK(loaded.meta.exposure_s == exposure);
    CHECK(loaded.meta.gain == gain);
  }
  SECTION("TIFF keeps exposure, drops gain, and stays linear") {
    const fs::path path = dir / "meta.tif";
    save_image(original, path);
    const Image loaded = load_image(path);
    REQUIRE(loaded.meta.exposure_s);
    CHECK(*loaded.meta.exposure_s == float_rounded(exposure));
    CHECK_FALSE(loaded.meta.gain);
    // OIIO reads an EXIF block without a ColorSpace tag as sRGB; save_image must prevent that.
    CHECK(max_error(original, loaded, identity) <= 0.5f / 65535.0f + FLT_EPSILON);
  }
  SECTION("JPEG keeps exposure") {
    const fs::path path = dir / "meta.jpg";
    save_image(original, path);
    const Image loaded = load_image(path);
    REQUIRE(loaded.meta.exposure_s);
    // OIIO writes JPEG's EXIF ExposureTime as a rational of about 5 significant digits.
    CHECK(*loaded.meta.exposure_s == Approx(exposure).epsilon(1e-4));
    CHECK_FALSE(loaded.meta.gain);
  }
  SECTION("absent metadata stays absent") {
    for (const char* name : {"plain.exr", "plain.png", "plain.tif", "plain.jpg"}) {
      save_image(noise_image(4, 4, 3), dir / name);
      const Image loaded = load_image(dir / name);
      INFO(name);
      CHECK_FALSE(loaded.meta.exposure_s);
      CHECK_FALSE(loaded.meta.gain);
    }
  }
}

TEST_CASE("unreadable files throw FileError naming the file", "[image][errors]") {
  TempDir dir;
  SECTION("missing") {
    const fs::path path = dir / "missing.png";
    require_file_error([&] { load_image(path); }, path);
  }
  SECTION("garbage with a .png extension") {
    const fs::path path = dir / "garbage.png";
    std::string garbage(4096, '\0');
    std::mt19937 rng(3);
    for (char& ch : garbage) ch = char(rng() & 0xFF);
    write_bytes(path, garbage);
    require_file_error([&] { load_image(path); }, path);
  }
  SECTION("truncated PNG") {
    const fs::path path = dir / "truncated.png";
    save_image(noise_image(64, 64, 3), path);  // noise barely compresses: ~24 KiB of IDAT
    const std::string bytes = read_bytes(path);
    write_bytes(path, bytes.substr(0, bytes.size() / 2));
    require_file_error([&] { load_image(path); }, path);
  }
  SECTION("empty file") {
    const fs::path path = dir / "empty.exr";
    write_bytes(path, "");
    require_file_error([&] { load_image(path); }, path);
  }
}

TEST_CASE("load and save run concurrently on different files", "[image][threads]") {
  TempDir dir;
  constexpr int threads = 4, rounds = 6;
  const char* extensions[] = {"png", "tif", "exr", "jpg"};
  auto job_path = [&](const std::string& tag, int t, int r) {
    return dir / (tag + std::to_string(t) + "-" + std::to_string(r) + "." + extensions[(t + r) % 4]);
  };
  auto job_image = [](int t, int r) { return noise_image(96, 64, 3, unsigned(t * 100 + r)); };

  // Reference results, one file at a time; the concurrent run must reproduce them bit for bit.
  std::vector<std::vector<float>> expected(threads * rounds);
  for (int t = 0; t < threads; ++t)
    for (int r = 0; r < rounds; ++r) {
      save_image(job_image(t, r), job_path("ref", t, r));
      expected[size_t(t * rounds + r)] = load_image(job_path("ref", t, r)).pixels;
    }

  std::vector<int> mismatches(threads, 0);
  std::vector<std::thread> workers;
  for (int t = 0; t < threads; ++t) {
    workers.emplace_back([&, t] {
      for (int r = 0; r < rounds; ++r) {
        try {
          save_image(job_image(t, r), job_path("par", t, r));
          if (load_image(job_path("par", t, r)).pixels != expected[size_t(t * rounds + r)]) ++mismatches[size_t(t)];
        } catch (...) {
          ++mismatches[size_t(t)];  // Catch2 v2 assertions are not thread-safe: count, check later
        }
      }
    });
  }
  for (auto& w : workers) w.join();
  for (int t = 0; t < threads; ++t) CHECK(mismatches[size_t(t)] == 0);
}
