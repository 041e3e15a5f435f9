#include "model/model_file.hpp"

#include <cmath>
#include <cstdint>
#include <cstring>

#include "core/atomic_file.hpp"
#include "core/checksum.hpp"
#include "core/error.hpp"
#include "core/json_io.hpp"

namespace btfkit::model {
namespace {

constexpr char kMagic[9] = "BTFKITM1";
constexpr size_t kAlign = 64;

size_t aligned(size_t n) { return (n + kAlign - 1) / kAlign * kAlign; }

// Row-major (C order) copy of a column-major matrix.
std::vector<float> c_order(const MatrixXf& m) {
  std::vector<float> out(size_t(m.size()));
  Eigen::Map<Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(out.data(), m.rows(), m.cols()) = m;
  return out;
}

MatrixXf from_c_order(const float* p, Index rows, Index cols) {
  return Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(p, rows, cols);
}

nlohmann::json dirs_json(const std::vector<Eigen::Vector3d>& d) {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& v : d) a.push_back(json_vec3(v));
  return a;
}

}  // namespace

void save_model(const std::filesystem::path& path, const Model& m) {
  const TensorTextures& t = m.tt;
  const Index Rb = t.basis.dim(0), Rl = t.basis.dim(1), Rv = t.basis.dim(2);
  if (t.texels() != Index(m.width) * m.height * m.channels) throw Error("model: basis texels do not match the texture size");
  struct Blob {
    std::string name;
    std::vector<Index> shape;
    const float* data;
    size_t count;
  };
  const std::vector<float> ul = c_order(t.U_illum), uv = c_order(t.U_view), ut = c_order(t.U_texel);
  // The basis buffer is first-index-fastest: in C order T is [R_view, R_illum, height, width,
  // channels] and the core Z [R_view, R_illum, R_texel].
  std::vector<Blob> blobs;
  if (t.texels_truncated()) {
    blobs.push_back({"core", {Rv, Rl, Rb}, t.basis.data(), size_t(t.basis.size())});
    blobs.push_back({"U_texel", {m.height, m.width, m.channels, Rb}, ut.data(), ut.size()});
  } else {
    blobs.push_back({"basis", {Rv, Rl, m.height, m.width, m.channels}, t.basis.data(), size_t(t.basis.size())});
  }
  blobs.push_back({"U_illum", {t.U_illum.rows(), t.U_illum.cols()}, ul.data(), ul.size()});
  blobs.push_back({"U_view", {t.U_view.rows(), t.U_view.cols()}, uv.data(), uv.size()});
  nlohmann::json ranks = {{"illum", Rl}, {"view", Rv}};
  nlohmann::json svs = {{"illum", t.illum_singular_values}, {"view", t.view_singular_values}};
  if (t.texels_truncated()) {
    ranks["texel"] = Rb;
    svs["texel"] = t.texel_singular_values;
  }
  nlohmann::json header = {{"format", "btfkit-model"},
                           {"version", t.texels_truncated() ? 2 : 1},  // 2: texel mode truncated
                           {"kind", "tensortextures"},
                           {"texture", {{"width", m.width}, {"height", m.height}, {"channels", m.channels}}},
                           {"ranks", ranks},
                           {"relative_error", t.relative_error},
                           {"singular_values", svs},
                           {"light_dirs", dirs_json(m.light_dirs)},
                           {"view_dirs", dirs_json(m.view_dirs)},
                           {"metadata", m.metadata}};
  // Offsets depend on the header's length, which depends on the offsets' digits: reserve room.
  size_t offset = 0;
  nlohmann::json list = nlohmann::json::array();
  for (const auto& b : blobs) {
    offset = aligned(offset);
    list.push_back({{"name", b.name}, {"dtype", "<f4"}, {"shape", b.shape}, {"offset", offset}, {"bytes", b.count * 4}});
    offset += b.count * 4;
  }
  std::string payload(offset, '\0');
  for (size_t i = 0; i < blobs.size(); ++i)
    std::memcpy(payload.data() + list[i]["offset"].get<size_t>(), blobs[i].data, blobs[i].count * 4);
  header["sha256"] = sha256_hex(payload);
  // Offsets in the file are from its start: header first, padded to the alignment.
  header["blobs"] = list;
  std::string text = header.dump();
  const size_t data_start = aligned(16 + text.size() + 64);  // room for the offsets' growth
  for (auto& b : header["blobs"]) b["offset"] = b["offset"].get<size_t>() + data_start;
  header["data_offset"] = data_start;
  text = header.dump();
  if (16 + text.size() > data_start) throw Error("model: header grew past its reserved space");
  std::string file(data_start, '\0');
  std::memcpy(file.data(), kMagic, 8);
  const std::uint64_t n = text.size();
  for (int k = 0; k < 8; ++k) file[size_t(8 + k)] = char((n >> (8 * k)) & 0xff);
  std::memcpy(file.data() + 16, text.data(), text.size());
  file += payload;
  write_file_atomically(path, file);
}

Model load_model(const std::filesystem::path& path) {
  const std::string file = read_file(path);
  if (file.size() < 16 || std::memcmp(file.data(), kMagic, 8) != 0)
    throw FileError(path, "not a btfkit model (bad magic)");
  std::uint64_t n = 0;
  for (int k = 0; k < 8; ++k) n |= std::uint64_t(static_cast<unsigned char>(file[size_t(8 + k)])) << (8 * k);
  if (n > file.size() - 16) throw FileError(path, "truncated (header runs past the end of the file)");
  nlohmann::json h;
  try {
    h = parse_json_limited(std::string_view(file).substr(16, n));
  } catch (const std::exception& e) {
    throw FileError(path, std::string("corrupt header: ") + e.what());
  }
  try {
    if (!h.is_object() || h.value("format", "") != "btfkit-model") throw Error("not a btfkit model");
    const int version = h.value("version", 0);
    if (version != 1 && version != 2) throw Error("unsupported model version " + h.value("version", nlohmann::json(0)).dump());
    const size_t data_start = json_whole_field(h, "data_offset", file.size(), "model");
    if (data_start < 16 + n) throw Error("data_offset " + std::to_string(data_start) + " lies inside the header");
    if (sha256_hex(std::string_view(file).substr(data_start)) != json_field<std::string>(h, "sha256", "model"))
      throw Error("checksum mismatch: the array data is damaged or truncated");
    Model m;
    const auto tex = json_field<nlohmann::json>(h, "texture", "model");
    // Each side and their product are bounded so that no size below can overflow.
    m.width = int(json_whole_field(tex, "width", 1 << 20, "model texture"));
    m.height = int(json_whole_field(tex, "height", 1 << 20, "model texture"));
    m.channels = int(json_whole_field(tex, "channels", 4, "model texture"));
    if (m.width == 0 || m.height == 0 || m.channels == 0) throw Error("model texture: a size is 0");
    const auto& blobs = json_field<nlohmann::json>(h, "blobs", "model");
    if (!blobs.is_array()) throw Error("model: 'blobs' must be an array");
    // An array's bytes lie inside the checksummed data, every dimension is positive and the
    // elements are finite float32.
    auto blob = [&](const char* name, size_t dims) {
      for (const auto& b : blobs) {
        if (!b.is_object() || b.value("name", "") != name) continue;
        const std::string what = std::string("array '") + name + "'";
        if (b.value("dtype", "") != "<f4") throw Error(what + ": dtype must be \"<f4\" (little-endian float32)");
        const auto& shape_json = json_field<nlohmann::json>(b, "shape", what);
        if (!shape_json.is_array() || shape_json.size() != dims)
          throw Error(what + ": shape must list " + std::to_string(dims) + " dimensions");
        std::vector<Index> shape;
        std::uint64_t count = 1;
        for (const auto& d : shape_json) {
          const std::uint64_t v = json_whole_number(d, file.size(), what + ": a dimension");
          if (v == 0) throw Error(what + ": a dimension is 0");
          shape.push_back(Index(v));
          if (count > file.size() / v) throw Error(what + " is larger than the file");
          count *= v;
        }
        const std::uint64_t offset = json_whole_field(b, "offset", file.size(), what);
        const std::uint64_t bytes = json_whole_field(b, "bytes", file.size(), what);
        if (count * 4 != bytes) throw Error(what + ": " + std::to_string(bytes) + " bytes do not hold its shape");
        if (offset < data_start || offset % 4 != 0 || bytes > file.size() - offset)
          throw Error(what + " lies outside the file's array data");
        const float* p = reinterpret_cast<const float*>(file.data() + offset);
        for (std::uint64_t i = 0; i < count; ++i)
          if (!std::isfinite(p[i])) throw Error(what + " holds a value that is not finite (element " + std::to_string(i) + ")");
        return std::pair{shape, p};
      }
      throw Error(std::string("no array '") + name + "'");
    };
    const auto svs = json_field_or<nlohmann::json>(h, "singular_values", nlohmann::json::object(), "model");
    const auto [ls, lp] = blob("U_illum", 2);
    const auto [vs, vp] = blob("U_view", 2);
    const Index T = Index(m.width) * m.height * m.channels;
    if (version == 1) {
      const auto [bs, bp] = blob("basis", 5);
      if (bs[2] != m.height || bs[3] != m.width || bs[4] != m.channels || ls[1] != bs[1] || vs[1] != bs[0])
        throw Error("array shapes disagree with each other");
      m.tt.basis = Tensor({T, bs[1], bs[0]});
      std::memcpy(m.tt.basis.data(), bp, size_t(m.tt.basis.size()) * 4);
    } else {
      const auto [cs, cp] = blob("core", 3);
      const auto [ts, tp] = blob("U_texel", 4);
      if (ts[0] != m.height || ts[1] != m.width || ts[2] != m.channels || ts[3] != cs[2] || ls[1] != cs[1] || vs[1] != cs[0])
        throw Error("array shapes disagree with each other");
      m.tt.basis = Tensor({cs[2], cs[1], cs[0]});
      std::memcpy(m.tt.basis.data(), cp, size_t(m.tt.basis.size()) * 4);
      m.tt.U_texel = from_c_order(tp, T, ts[3]);
      m.tt.texel_singular_values = json_field_or<std::vector<double>>(svs, "texel", {}, "model singular_values");
    }
    m.tt.U_illum = from_c_order(lp, ls[0], ls[1]);
    m.tt.U_view = from_c_order(vp, vs[0], vs[1]);
    m.tt.relative_error = h.value("relative_error", 0.0);
    m.tt.illum_singular_values = json_field_or<std::vector<double>>(svs, "illum", {}, "model singular_values");
    m.tt.view_singular_values = json_field_or<std::vector<double>>(svs, "view", {}, "model singular_values");
    for (const auto& d : json_field<std::vector<std::array<double, 3>>>(h, "light_dirs", "model"))
      m.light_dirs.emplace_back(d[0], d[1], d[2]);
    for (const auto& d : json_field<std::vector<std::array<double, 3>>>(h, "view_dirs", "model"))
      m.view_dirs.emplace_back(d[0], d[1], d[2]);
    if (Index(m.light_dirs.size()) != ls[0] || Index(m.view_dirs.size()) != vs[0])
      throw Error("direction lists disagree with the mode matrices");
    m.metadata = h.value("metadata", nlohmann::json::object());
    return m;
  } catch (const FileError&) {
    throw;
  } catch (const std::exception& e) {
    throw FileError(path, e.what());
  }
}

}  // namespace btfkit::model
