// Writes a synthetic Bonn BTF folder for the out-of-core benchmark (bench/out_of_core.sh):
// lights x views textures of width x height RGB, uncompressed float EXR (decoding is then a copy,
// so the build's time is its own plus the disk's), named in the Bonn form with distinct whole-
// degree angles (theta 5..85 in steps of 10, phi in steps of 40). Each texture is a rank-4
// separable BTF plus 1% noise, so the model's error is known in order of magnitude.
//   build/bench/make_bonn_folder DIR [lights views width height]
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <OpenImageIO/imageio.h>

#include "core/parallel.hpp"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: make_bonn_folder DIR [lights views width height]\n");
    return 2;
  }
  const std::filesystem::path dir = argv[1];
  const int L = argc > 2 ? std::stoi(argv[2]) : 81, V = argc > 3 ? std::stoi(argv[3]) : 81;
  const int W = argc > 4 ? std::stoi(argv[4]) : 256, H = argc > 5 ? std::stoi(argv[5]) : 256;
  std::filesystem::create_directories(dir);
  auto angle = [](int i, int& theta, int& phi) {
    theta = 5 + (i / 9) % 9 * 10;
    phi = i % 9 * 40;
  };
  auto hash = [](unsigned x) {
    x ^= x >> 16, x *= 0x7feb352dU, x ^= x >> 15, x *= 0x846ca68bU, x ^= x >> 16;
    return float(x) / 4294967296.0f;
  };
  btfkit::parallel_for(size_t(L) * size_t(V), 0, [&](size_t cell) {
    const int l = int(cell % size_t(L)), v = int(cell / size_t(L));
    std::vector<float> px(size_t(W) * H * 3);
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x)
        for (int c = 0; c < 3; ++c) {
          float value = 0;
          for (int k = 0; k < 4; ++k)
            value += std::cos(0.07f * float(k + 1) * float(l) + float(k)) * std::cos(0.05f * float(k + 2) * float(v)) *
                     (0.5f + 0.5f * std::sin(0.1f * float(x * (k + 1)) + 0.13f * float(y) + float(c)));
          const size_t i = (size_t(y) * W + x) * 3 + c;
          px[i] = value + 0.01f * (hash(unsigned(i + cell * 7919u)) - 0.5f);
        }
    int tl, pl, tv, pv;
    angle(l, tl, pl);
    angle(v, tv, pv);
    char name[64];
    std::snprintf(name, sizeof name, "tl%03d pl%03d tv%03d pv%03d.exr", tl, pl, tv, pv);
    const std::string path = (dir / name).string();
    auto out = OIIO::ImageOutput::create(path);
    OIIO::ImageSpec spec(W, H, 3, OIIO::TypeDesc::FLOAT);
    spec.attribute("compression", "none");
    if (!out || !out->open(path, spec) || !out->write_image(OIIO::TypeDesc::FLOAT, px.data()) || !out->close()) {
      std::fprintf(stderr, "make_bonn_folder: cannot write %s\n", path.c_str());
      std::exit(1);
    }
  });
  std::printf("make_bonn_folder: %d x %d textures of %dx%d in %s\n", L, V, W, H, dir.c_str());
  return 0;
}
