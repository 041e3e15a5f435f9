#pragma once
// Writes small Bonn UBO2014 .btf files ("!DFMF08FCR") in the layout of docs/formats.md, for the
// reader's tests: every field is written as given, so a test can also write the wrong things
// (a signature, a count, a direction, trailing bytes). Half floats are converted with Imath's
// functions, not Eigen's that the reader uses.
#define IMATH_HALF_NO_LOOKUP_TABLE
#include <Imath/half.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <random>
#include <string>
#include <vector>

namespace btfkit::test {

struct UboBtfSpec {
  struct Channel {
    std::uint8_t scalar_size = 2;  // 2 half, 4 float, 8 double
    std::uint32_t components = 1;
    std::vector<double> S, U, SxV;  // U angles x components and SxV texels x components, row-major
    std::optional<std::uint32_t> rows, cols;  // written instead of the true counts
  };
  std::string signature = "!DFMF08FCR";
  std::uint32_t version = 4;
  std::int64_t header_size_change = 0;  // added to the true header size
  std::string setup = "test dome", sensor = "test camera", light_source = "test LEDs";
  float texels_per_mm = 10;
  bool cosine = false;
  std::string xml = "<measurement/>";
  std::vector<std::string> channel_names = {"R", "G", "B"};
  std::vector<std::array<float, 2>> views, lights;  // (theta, phi), radians
  // Per view, its lights if they are not `lights` (for files whose views disagree).
  std::vector<std::optional<std::vector<std::array<float, 2>>>> view_lights;
  std::uint32_t width = 1, height = 1;
  std::optional<std::uint32_t> views_count;  // written instead of views.size()
  std::vector<std::array<float, 9>> rotations;
  std::int32_t color_model = 0;
  std::array<float, 3> mean{};
  std::array<float, 9> transform{1, 0, 0, 0, 1, 0, 0, 0, 1};  // row-major
  std::vector<Channel> channels;
  std::string trailing;  // bytes after the last channel

  std::uint32_t angles() const { return std::uint32_t(views.size() * lights.size()); }
  std::uint32_t texels() const { return width * height; }
};

// A value as the file holds it (rounded to the channel's scalar), as double.
inline double ubo_stored(double v, std::uint8_t scalar_size) {
  if (scalar_size == 2) return double(imath_half_to_float(imath_float_to_half(float(v))));
  if (scalar_size == 4) return double(float(v));
  return v;
}

inline std::string ubo_btf_bytes(const UboBtfSpec& s) {
  std::string out;
  auto raw = [&](const void* p, size_t n) { out.append(static_cast<const char*>(p), n); };
  auto u32 = [&](std::uint32_t v) {
    for (int i = 0; i < 4; ++i) out.push_back(char((v >> (8 * i)) & 0xff));
  };
  auto f32 = [&](float v) {
    std::uint32_t u;
    std::memcpy(&u, &v, 4);
    u32(u);
  };
  auto fixed = [&](const std::string& text, size_t n) {
    std::string t = text.substr(0, n);
    t.resize(n, '\0');
    out += t;
  };
  auto scalar = [&](double v, std::uint8_t size) {
    if (size == 2) {
      const std::uint16_t h = imath_float_to_half(float(v));
      out.push_back(char(h & 0xff));
      out.push_back(char(h >> 8));
    } else if (size == 4) {
      f32(float(v));
    } else {
      raw(&v, 8);  // little-endian, as this machine
    }
  };
  out += s.signature;
  const size_t header_at = out.size();  // the size counts itself: patched when the header is written
  u32(0);
  u32(s.version);
  fixed(s.setup, 80);
  fixed(s.sensor, 80);
  fixed(s.light_source, 80);
  f32(s.texels_per_mm);
  for (int c = 0; c < 3; ++c) f32(1.0f);
  if (s.version > 1) u32(s.cosine ? 1 : 0);
  if (s.version > 2) {
    u32(std::uint32_t(s.xml.size()));
    out += s.xml;
  }
  if (s.version > 3) {
    u32(std::uint32_t(s.channel_names.size()));
    for (const auto& n : s.channel_names) {
      u32(std::uint32_t(n.size()));
      out += n;
    }
  }
  const auto size = std::uint32_t(std::int64_t(out.size() - header_at) + s.header_size_change);
  for (int i = 0; i < 4; ++i) out[header_at + size_t(i)] = char((size >> (8 * i)) & 0xff);
  u32(s.views_count.value_or(std::uint32_t(s.views.size())));
  for (size_t v = 0; v < s.views.size(); ++v) {
    f32(s.views[v][0]);
    f32(s.views[v][1]);
    const auto& lights = v < s.view_lights.size() && s.view_lights[v] ? *s.view_lights[v] : s.lights;
    u32(std::uint32_t(lights.size()));
    for (const auto& l : lights) {
      f32(l[0]);
      f32(l[1]);
    }
  }
  u32(s.width);
  u32(s.height);
  if (!s.signature.empty() && s.signature.back() == 'R') {
    u32(std::uint32_t(s.rotations.size()));
    for (const auto& r : s.rotations)
      for (float x : r) f32(x);
  }
  std::uint32_t most = 0;
  for (const auto& c : s.channels) most = std::max(most, c.components);
  u32(most);
  u32(std::uint32_t(s.color_model));
  for (float m : s.mean) f32(m);
  for (float t : s.transform) f32(t);
  for (const auto& c : s.channels) {
    out.push_back(char(c.scalar_size));
    u32(c.components);
    u32(c.rows.value_or(s.angles()));
    u32(c.cols.value_or(s.texels()));
    for (double v : c.S) scalar(v, c.scalar_size);
    for (double v : c.U) scalar(v, c.scalar_size);
    for (double v : c.SxV) scalar(v, c.scalar_size);
  }
  out += s.trailing;
  return out;
}

// A valid file of `views` x `lights` directions (view i at theta 20i mod 90, phi 50i mod 360
// degrees; light j at theta 15j mod 90, phi 70j mod 360), width x height texels, one channel per (scalar size, components), its
// factors uniform in [-1, 1] from `seed`.
inline UboBtfSpec random_ubo_spec(std::uint32_t views, std::uint32_t lights, std::uint32_t width, std::uint32_t height,
                                  const std::vector<std::pair<std::uint8_t, std::uint32_t>>& channels,
                                  std::int32_t color_model = 0, unsigned seed = 1) {
  UboBtfSpec s;
  const float deg = float(M_PI / 180);
  for (std::uint32_t i = 0; i < views; ++i)
    s.views.push_back({float(20 * i % 90) * deg, float(50 * i % 360) * deg});
  for (std::uint32_t j = 0; j < lights; ++j)
    s.lights.push_back({float(15 * j % 90) * deg, float(70 * j % 360) * deg});
  s.width = width;
  s.height = height;
  s.color_model = color_model;
  s.channel_names.clear();
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uniform(-1, 1);
  for (const auto& [size, components] : channels) {
    UboBtfSpec::Channel c;
    c.scalar_size = size;
    c.components = components;
    for (std::uint32_t k = 0; k < components; ++k) c.S.push_back(1.0 + k);
    for (std::uint32_t i = 0; i < s.angles() * components; ++i) c.U.push_back(uniform(rng));
    for (std::uint32_t i = 0; i < s.texels() * components; ++i) c.SxV.push_back(uniform(rng));
    s.channels.push_back(c);
    std::string name = "c";  // appended, not concatenated: GCC 12 warns falsely at -O3
    name += std::to_string(s.channels.size() - 1);
    s.channel_names.push_back(name);
  }
  return s;
}

inline void write_ubo_btf(const std::filesystem::path& file, const UboBtfSpec& s) {
  std::ofstream(file, std::ios::binary) << ubo_btf_bytes(s);
}

}  // namespace btfkit::test
