// Files and conditions from outside: sizes checked before anything is allocated, damage reported,
// and writes that fail part-way leave nothing half-written.
#include <sys/resource.h>

#include <csignal>
#include <cstring>
#include <fstream>

#include <catch2/catch.hpp>

#include "core/atomic_file.hpp"
#include "core/camera_model.hpp"
#include "core/error.hpp"
#include "core/image.hpp"
#include "core/json_io.hpp"
#include "core/jsonl_appender.hpp"
#include "core/output_paths.hpp"
#include "core/parallel.hpp"
#include "core/texture_frame.hpp"
#include "support/temp_dir.hpp"

using namespace btfkit;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

// CRC-32 as PNG chunks carry it (the zlib polynomial, bit by bit: a few bytes only).
std::uint32_t crc32_of(const std::string& bytes) {
  std::uint32_t c = 0xffffffffu;
  for (unsigned char b : bytes) {
    c ^= b;
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
  }
  return ~c;
}

void put_u32_be(std::string& s, std::uint32_t v) {
  for (int k = 3; k >= 0; --k) s += char((v >> (8 * k)) & 0xff);
}

// A valid PNG signature and header claiming width x height RGB, then a tiny IDAT and IEND.
std::string png_claiming(std::uint32_t width, std::uint32_t height) {
  auto chunk = [](const std::string& type, const std::string& data) {
    std::string c;
    put_u32_be(c, std::uint32_t(data.size()));
    const std::string body = type + data;
    c += body;
    put_u32_be(c, crc32_of(body));
    return c;
  };
  std::string ihdr;
  put_u32_be(ihdr, width);
  put_u32_be(ihdr, height);
  ihdr += std::string("\x08\x02\x00\x00\x00", 5);  // 8-bit RGB, no interlace
  const std::string idat("\x78\x9c\x63\x00\x00\x00\x01\x00\x01", 9);  // zlib of one zero byte
  return std::string("\x89PNG\r\n\x1a\n", 8) + chunk("IHDR", ihdr) + chunk("IDAT", idat) + chunk("IEND", "");
}


}  // namespace

TEST_CASE("an image header claiming too many pixels is refused before its pixels are allocated", "[core][hostile]") {
  test::TempDir dir("hostile-png");
  const std::string claim = png_claiming(20000, 20000);
  REQUIRE(claim.size() < 100);
  std::ofstream(dir / "big.png", std::ios::binary) << claim;
  CHECK_THROWS_WITH(load_image(dir / "big.png"), Contains("big.png") && Contains("is 20000x20000 pixels") &&
                                                     Contains("more than the 150000000") && Contains("BTFKIT_MAX_IMAGE_PIXELS"));
  CHECK_THROWS_WITH(decode_image(claim, "in/zip.png"), Contains("in/zip.png: is 20000x20000"));
  // The limit is the option's when given: a 64 x 64 image over a limit of 4000 pixels.
  save_image(Image(64, 64, 3), dir / "small.png");
  CHECK_THROWS_WITH(load_image(dir / "small.png", {.max_pixels = 4000}), Contains("is 64x64 pixels, more than the 4000"));
  CHECK(load_image(dir / "small.png", {.max_pixels = 4096}).width == 64);
}

TEST_CASE("a truncated JPEG is an error, not a photo grey where the data stopped", "[core][hostile]") {
  test::TempDir dir("hostile-jpeg");
  Image im(96, 64, 3);
  for (size_t k = 0; k < im.pixels.size(); ++k) im.pixels[k] = float((k * 37) % 101) / 100.0f;
  save_image(im, dir / "whole.jpg");
  const std::string bytes = test::slurp(dir / "whole.jpg");
  CHECK(load_image(dir / "whole.jpg").width == 96);
  std::ofstream(dir / "cut.jpg", std::ios::binary) << bytes.substr(0, bytes.size() * 2 / 3);
  CHECK_THROWS_WITH(load_image(dir / "cut.jpg"), Contains("cut.jpg") && Contains("Premature end of JPEG file") &&
                                                     Contains("damaged or truncated"));
  CHECK_THROWS_WITH(decode_image(bytes.substr(0, bytes.size() * 2 / 3), "z/cut.jpg"), Contains("z/cut.jpg"));
}

TEST_CASE("a device that never ends is refused after kMaxStreamBytes", "[core][hostile]") {
  CHECK_THROWS_WITH(read_file("/dev/zero"), Contains("/dev/zero: is not a regular file and gives more than 64 MiB"));
}

TEST_CASE("a journal append cut short by a file-size limit is cut back to whole lines", "[core][hostile][jsonl]") {
  test::TempDir dir("hostile-fsize");
  const fs::path path = dir / "j.jsonl";
  const nlohmann::json record = {{"payload", std::string(3000, 'x')}};
  const size_t line = record.dump().size() + 1;
  struct rlimit before {};
  REQUIRE(getrlimit(RLIMIT_FSIZE, &before) == 0);
  const auto old_handler = std::signal(SIGXFSZ, SIG_IGN);  // as btfkit's main: EFBIG instead of a kill
  {
    JsonlAppender j(path);
    j.append(record);
    struct rlimit limited = before;
    limited.rlim_cur = rlim_t(line + line / 2);  // the second record stops half-way
    REQUIRE(setrlimit(RLIMIT_FSIZE, &limited) == 0);
    CHECK_THROWS_WITH(j.append(record), Contains("j.jsonl") && Contains("File too large"));
    REQUIRE(setrlimit(RLIMIT_FSIZE, &before) == 0);
    CHECK(fs::file_size(path) == line);  // no torn line left behind
    j.append({{"after", 1}});
  }
  std::signal(SIGXFSZ, old_handler);
  std::vector<nlohmann::json> lines;
  for_each_jsonl_record(path, [&](long, const nlohmann::json& r) { lines.push_back(r); });
  REQUIRE(lines.size() == 2);
  CHECK(lines[1]["after"] == 1);
}

TEST_CASE("a file write cut short by a file-size limit leaves no temporary and no file", "[core][hostile]") {
  test::TempDir dir("hostile-fsize-atomic");
  struct rlimit before {};
  REQUIRE(getrlimit(RLIMIT_FSIZE, &before) == 0);
  const auto old_handler = std::signal(SIGXFSZ, SIG_IGN);
  struct rlimit limited = before;
  limited.rlim_cur = 4096;
  REQUIRE(setrlimit(RLIMIT_FSIZE, &limited) == 0);
  CHECK_THROWS_WITH(write_file_atomically(dir / "big.bin", std::string(100000, 'x')),
                    Contains((dir / "big.bin").string() + ": cannot write: File too large") && !Contains(".tmp-"));
  REQUIRE(setrlimit(RLIMIT_FSIZE, &before) == 0);
  std::signal(SIGXFSZ, old_handler);
  CHECK(dir.entries().empty());
}

TEST_CASE("stale temporaries of btfkit's naming are removed, nothing else", "[core][hostile]") {
  test::TempDir dir("hostile-stale");
  const fs::path tmp = temporary_sibling(dir / "000001.exr");
  std::ofstream(tmp) << "half";
  std::ofstream(dir / "000001.exr") << "done";
  std::ofstream(dir / ".hidden") << "mine";
  std::ofstream(dir / "notes.tmp-1.txt") << "mine too";
  CHECK(remove_stale_temporaries(dir.path) == 1);
  CHECK(dir.entries() == std::vector<std::string>{".hidden", "000001.exr", "notes.tmp-1.txt"});
}

TEST_CASE("path_within resolves dots and links, and refuse_output_inside_input names both", "[core][hostile]") {
  test::TempDir dir("hostile-paths");
  fs::create_directories(dir / "s/truth");
  fs::create_directory_symlink(dir / "s", dir / "link");
  CHECK(path_within(dir / "s/truth", dir / "s"));
  CHECK(path_within(dir / "s/./truth/../truth/new", dir / "s"));
  CHECK(path_within(dir / "link/truth", dir / "s"));
  CHECK(path_within(dir / "s/", dir / "s"));
  CHECK_FALSE(path_within(dir / "s2", dir / "s"));
  CHECK_FALSE(path_within(dir / "s/..", dir / "s"));
  CHECK_THROWS_WITH(refuse_output_inside_input(dir / "link/truth", dir / "s"),
                    Contains("--out ") && Contains("lies inside the input") && Contains("never writes into what it reads"));
  CHECK_THROWS_WITH(refuse_output_inside_input(dir / "s/", dir / "s", "--model"), Contains("--model") && Contains(" is the input"));
  CHECK_NOTHROW(refuse_output_inside_input(dir / "out", dir / "s"));
}

TEST_CASE("thread counts beyond kMaxThreads are refused", "[core][hostile]") {
  CHECK(resolve_thread_count(kMaxThreads) == kMaxThreads);
  CHECK_THROWS_WITH(resolve_thread_count(100000), Contains("100000 threads asked for: the most is 256"));
  CHECK_THROWS_WITH(parallel_for(4, 100000, [](size_t) {}), Contains("the most is 256"));
}

TEST_CASE("sizes from files are bounded: texture frames and cameras", "[core][hostile]") {
  TextureFrame t{{-200000, -200000, 200000, 200000}, 4};  // a 400 m sample
  CHECK_THROWS_WITH(t.validate(), Contains("texture frame") && Contains("1600000.000000 x 1600000.000000 texels") &&
                                      Contains("BTFKIT_MAX_IMAGE_PIXELS"));
  t = {{-20, -20, 20, 20}, 1e6};  // --texels-per-mm 1e6
  CHECK_THROWS_WITH(t.validate(), Contains("more than the 150000000"));
  t = {{-20, -20, 20, 20}, 0.001};
  CHECK_THROWS_WITH(t.validate(), Contains("less than one texel"));
  t = {{-20, -20, 20, 20}, 4};
  CHECK_NOTHROW(t.validate());
  nlohmann::json cam = {{"width", 100000}, {"height", 100000}, {"fx", 1000}, {"fy", 1000}, {"cx", 50000}, {"cy", 50000},
                        {"distortion", {{"k1", 0}, {"k2", 0}, {"k3", 0}, {"p1", 0}, {"p2", 0}}}};
  CHECK_THROWS_WITH(cam.get<CameraModel>(), Contains("camera: 100000x100000 pixels is more than the 150000000"));
  cam["width"] = cam["height"] = 4000;
  CHECK(cam.get<CameraModel>().width == 4000);
}
