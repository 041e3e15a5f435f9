#pragma once
// The Bonn BTF database layout (UBO2003, ATRIUM): one rectified texture per (light, view) pair,
// named "tl{theta_l:03} pl{phi_l:03} tv{theta_v:03} pv{phi_v:03}.jpg", angles in whole degrees,
// space-separated as the Bonn zips ship them ('_' is accepted too, and .png / .exr).
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace btfkit::input {

struct BonnName {
  int theta_light = 0, phi_light = 0, theta_view = 0, phi_view = 0;  // degrees
};
// Parses a file name (without directory); nothing if it is not in the Bonn form.
std::optional<BonnName> parse_bonn_name(const std::string& file_name);

struct BonnEntry {
  std::filesystem::path file;        // in the folder, or the entry's name in the archive
  int light = 0, view = 0;           // grid indices, in order of first appearance sorted by angle
  Eigen::Vector3d light_dir, view_dir;
};
struct BonnSet {
  std::filesystem::path archive;     // the .zip the entries are in; empty for a folder
  std::vector<BonnEntry> entries;
  std::vector<Eigen::Vector3d> light_dirs, view_dirs;
};
// Every Bonn-named image in a folder. Throws btfkit::Error if there are none.
BonnSet read_bonn_folder(const std::filesystem::path& dir);
// The same for a downloaded Bonn .zip, read in place: every Bonn-named entry, in any folder of
// the archive (the zips hold one material, often inside a folder named for it).
BonnSet read_bonn_zip(const std::filesystem::path& zip_file, const std::vector<std::string>& entry_names);

}  // namespace btfkit::input
