#include "cli/btf_input.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <memory>

#include "core/bonn_btf.hpp"
#include "core/error.hpp"
#include "core/zip_archive.hpp"
#include "rectify/rectified_set.hpp"

namespace btfkit::cli {
namespace fs = std::filesystem;

model::BtfData load_btf_input(const fs::path& input, const BtfInputOptions& o, std::string& kind,
                              rectify::ModelViewDirections* view_directions) {
  std::vector<model::BtfImage> images;
  int lights = 0, views = 0;
  bool turntable = false;
  if (view_directions) *view_directions = {};
  if (fs::exists(input / "session.json"))
    throw FileError(input, "is a capture session, not a rectified set: rectify it first (btfkit rectify " +
                               input.string() + " --out DIR), then build from DIR");
  if (fs::exists(input / "manifest.json")) {
    kind = "rectified set";
    rectify::RectifiedSet set = rectify::read_rectified_set(input, true);
    auto missing = rectify::missing_images(set);
    if (missing && o.turntable_angle)  // one angle is built: the others' images do not matter
      std::erase_if(*missing, [&](const rectify::PlannedImage& p) {
        return std::abs(p.turntable_deg.value_or(0.0) - *o.turntable_angle) > 1e-6;
      });
    if (missing && !missing->empty() && !o.allow_incomplete)
      throw FileError(input, "incomplete: " + std::to_string(missing->size()) + " of the source's " +
                                 std::to_string(set.header.planned->size()) + " images were never rectified (" +
                                 rectify::describe_missing(*missing) +
                                 "). Run btfkit rectify again to finish it, or give --allow-incomplete");
    if (o.turntable_angle) {
      std::erase_if(set.records, [&](const rectify::RectifiedRecord& r) {
        return std::abs(r.context.turntable_deg.value_or(0.0) - *o.turntable_angle) > 1e-6;
      });
      if (set.records.empty())
        throw FileError(input, "no image was taken at turntable angle " + std::to_string(*o.turntable_angle) + " degrees");
    }
    const rectify::ModelViewDirections dirs = rectify::model_view_directions(set.records, o.directions);
    if (view_directions) *view_directions = dirs;
    // A light of the model is one direction in the sample frame: when the sample turns, each
    // LED's direction turns with it (records carry that direction), so an LED at two angles is two
    // lights, unless it is on the turntable's axis. Likewise a view is one nominal direction: a
    // camera on the axis sees along the same direction at every angle. Those shared directions
    // are what tie a turntable's angles together (docs/model.md).
    const double same = std::cos(0.05 * M_PI / 180);
    auto slot_of = [&](std::vector<Eigen::Vector3d>& known, const Eigen::Vector3d& d) {
      for (size_t k = 0; k < known.size(); ++k)
        if (known[k].dot(d.normalized()) > same) return int(k);
      known.push_back(d.normalized());
      return int(known.size() - 1);
    };
    std::vector<const rectify::RectifiedRecord*> lit;
    for (const auto& r : set.records)
      if (r.context.light && *r.context.light >= 0) lit.push_back(&r);
    std::stable_sort(lit.begin(), lit.end(), [](const auto* a, const auto* b) {
      return std::pair{a->context.turntable_deg.value_or(0.0), *a->context.light} <
             std::pair{b->context.turntable_deg.value_or(0.0), *b->context.light};
    });
    std::vector<Eigen::Vector3d> light_dirs, view_nominal, light_positions;
    std::map<std::pair<double, int>, int> light_slot;  // (angle, LED) -> light
    std::map<int, int> view_slot;                      // the set's view -> view
    std::set<double> angles;
    for (const auto* r : lit) {
      const auto& c = r->context;
      if (!c.view || !c.view_dir || !c.light_dir)
        throw FileError(input, "image " + r->source + " has no view and light directions (a set of plain photos "
                                "cannot be modelled; rectify a capture session)");
      angles.insert(c.turntable_deg.value_or(0.0));
      const auto key = std::pair{c.turntable_deg.value_or(0.0), *c.light};
      if (!light_slot.count(key)) {
        light_slot[key] = slot_of(light_dirs, *c.light_dir);
        if (c.light_pos_mm && size_t(light_slot[key]) == light_positions.size()) light_positions.push_back(*c.light_pos_mm);
      }
      if (!view_slot.count(*c.view)) view_slot[*c.view] = slot_of(view_nominal, *c.view_dir);
    }
    lights = int(light_dirs.size());
    views = int(view_nominal.size());
    // A view's direction: the mean of its members' (measured, or nominal: rectify/view_directions).
    std::vector<Eigen::Vector3d> view_dir(size_t(views), Eigen::Vector3d::Zero());
    for (const auto& [view, slot] : view_slot) view_dir[size_t(slot)] += dirs.views.at(size_t(view)).dir;
    for (auto& d : view_dir) d.normalize();
    std::set<std::pair<int, int>> cells;
    long repeated = 0;
    for (const auto* r : lit) {
      if (!r->accepted) continue;
      const auto& c = r->context;
      const int light = light_slot.at({c.turntable_deg.value_or(0.0), *c.light}), view = view_slot.at(*c.view);
      if (!cells.insert({light, view}).second) {
        ++repeated;  // the same directions at another angle (an LED and a camera both on the axis)
        continue;
      }
      images.push_back({light, view, *c.light_dir, view_dir[size_t(view)], input / r->texture, input / r->mask,
                        Transfer::Linear, {}});
    }
    turntable = angles.size() > 1;
    if (images.empty()) throw FileError(input, "no accepted images to model");
    // A view whose every image was rejected is filled by the model; it still needs a direction.
    model::BtfData data = model::assemble_btf(images, lights, views, o.threads);
    for (int v = 0; v < views; ++v)
      if (data.view_dirs[size_t(v)].isZero()) data.view_dirs[size_t(v)] = view_dir[size_t(v)];
    data.repeated_images = repeated;
    data.unrectified_images = missing ? long(missing->size()) : 0;
    if (light_positions.size() == size_t(lights)) data.light_positions_mm = light_positions;
    data.units = set.header.units;
    data.turntable = turntable;
    return data;
  } else if (fs::is_directory(input)) {
    kind = "Bonn folder";
    const BonnSet set = read_bonn_folder(input);
    for (const auto& e : set.entries) images.push_back({e.light, e.view, e.light_dir, e.view_dir, e.file, {}, o.transfer, {}});
    lights = int(set.light_dirs.size());
    views = int(set.view_dirs.size());
  } else if (fs::is_regular_file(input) && input.extension() == ".zip") {
    kind = "Bonn zip";
    const auto archive = std::make_shared<ZipArchive>(input);
    const BonnSet set = read_bonn_zip(input, archive->names());
    for (const auto& e : set.entries) {
      model::BtfImage im{e.light, e.view, e.light_dir, e.view_dir, input / e.file, {}, o.transfer, {}};
      im.decode = [archive, entry = e.file, transfer = o.transfer] {
        return decode_image(archive->read(entry.string()), archive->path() / entry, {transfer});
      };
      images.push_back(std::move(im));
    }
    lights = int(set.light_dirs.size());
    views = int(set.view_dirs.size());
  } else {
    throw FileError(input, "neither a rectified set (manifest.json), a folder of Bonn BTF images nor a Bonn .zip");
  }
  return model::assemble_btf(images, lights, views, o.threads);
}

}  // namespace btfkit::cli
