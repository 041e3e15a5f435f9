#include "input/bonn_btf.hpp"

#include <algorithm>
#include <cstdio>
#include <map>

#include "core/direction.hpp"
#include "core/error.hpp"

namespace btfkit::input {

std::optional<BonnName> parse_bonn_name(const std::string& name) {
  BonnName b;
  char sep[3] = {0, 0, 0}, ext[8] = {0};
  int consumed = 0;
  if (std::sscanf(name.c_str(), "tl%3d%cpl%3d%ctv%3d%cpv%3d.%7s%n", &b.theta_light, &sep[0], &b.phi_light, &sep[1],
                  &b.theta_view, &sep[2], &b.phi_view, ext, &consumed) != 8 ||
      consumed != int(name.size()))
    return std::nullopt;
  for (char c : sep)
    if (c != ' ' && c != '_') return std::nullopt;
  std::string e = ext;
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  if (e != "jpg" && e != "jpeg" && e != "png" && e != "exr") return std::nullopt;
  if (b.theta_light < 0 || b.theta_light > 90 || b.theta_view < 0 || b.theta_view > 90) return std::nullopt;
  return b;
}

namespace {

// Numbers the distinct light and view directions (sorted by angle) and lists the entries in name
// order.
BonnSet make_set(std::vector<std::pair<std::filesystem::path, BonnName>> found) {
  std::map<std::pair<int, int>, int> lights, views;
  for (const auto& [_, b] : found) {
    lights.emplace(std::pair{b.theta_light, b.phi_light}, 0);
    views.emplace(std::pair{b.theta_view, b.phi_view}, 0);
  }
  BonnSet set;
  auto number = [](std::map<std::pair<int, int>, int>& m, std::vector<Eigen::Vector3d>& dirs) {
    int i = 0;
    for (auto& [angles, index] : m) {
      index = i++;
      dirs.push_back(direction_from_spherical({deg_to_rad(angles.first), deg_to_rad(angles.second)}));
    }
  };
  number(lights, set.light_dirs);
  number(views, set.view_dirs);
  std::sort(found.begin(), found.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  for (const auto& [path, b] : found) {
    BonnEntry e;
    e.file = path;
    e.light = lights[{b.theta_light, b.phi_light}];
    e.view = views[{b.theta_view, b.phi_view}];
    e.light_dir = set.light_dirs[size_t(e.light)];
    e.view_dir = set.view_dirs[size_t(e.view)];
    set.entries.push_back(e);
  }
  return set;
}

const char* kNoImages = "no Bonn BTF images (named like 'tl015 pl000 tv030 pv060.jpg')";

}  // namespace

BonnSet read_bonn_folder(const std::filesystem::path& dir) {
  if (!std::filesystem::is_directory(dir)) throw FileError(dir, "not a directory");
  std::vector<std::pair<std::filesystem::path, BonnName>> found;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.is_regular_file())
      if (auto b = parse_bonn_name(e.path().filename().string())) found.push_back({e.path(), *b});
  if (found.empty()) throw FileError(dir, kNoImages);
  return make_set(std::move(found));
}

BonnSet read_bonn_zip(const std::filesystem::path& zip_file, const std::vector<std::string>& entry_names) {
  std::vector<std::pair<std::filesystem::path, BonnName>> found;
  for (const auto& name : entry_names) {
    const std::filesystem::path entry(name);
    // macOS archivers add "__MACOSX/._name" resource forks with the same names: not images.
    if (name.starts_with("__MACOSX/")) continue;
    if (auto b = parse_bonn_name(entry.filename().string())) found.push_back({entry, *b});
  }
  if (found.empty()) throw FileError(zip_file, kNoImages);
  BonnSet set = make_set(std::move(found));
  set.archive = zip_file;
  return set;
}

}  // namespace btfkit::input
