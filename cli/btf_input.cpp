#include "cli/btf_input.hpp"

#include <algorithm>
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
  if (view_directions) *view_directions = {};
  if (fs::exists(input / "manifest.json")) {
    kind = "rectified set";
    const rectify::RectifiedSet set = rectify::read_rectified_set(input, true);
    const rectify::ModelViewDirections dirs = rectify::model_view_directions(set.records, o.directions);
    if (view_directions) *view_directions = dirs;
    for (const auto& r : set.records) {
      if (!r.accepted) continue;
      const auto& c = r.context;
      if (!c.view || !c.light || !c.view_dir || !c.light_dir)
        throw FileError(input, "image " + r.source + " has no view and light directions (a set of plain photos "
                                "cannot be modelled; rectify a capture session)");
      if (*c.light < 0) continue;  // dark frames
      const Eigen::Vector3d& view_dir = dirs.views.at(size_t(*c.view)).dir;  // one per view
      images.push_back({*c.light, *c.view, *c.light_dir, view_dir, input / r.texture, input / r.mask, Transfer::Linear, {}});
      lights = std::max(lights, *c.light + 1);
      views = std::max(views, *c.view + 1);
    }
    if (images.empty()) throw FileError(input, "no accepted images to model");
    // A view whose every image was rejected is filled by the model; it still needs a direction.
    model::BtfData data = model::assemble_btf(images, lights, views, o.threads);
    for (int v = 0; v < views; ++v)
      if (data.view_dirs[size_t(v)].isZero()) data.view_dirs[size_t(v)] = dirs.views.at(size_t(v)).dir;
    data.units = set.header.units;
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
