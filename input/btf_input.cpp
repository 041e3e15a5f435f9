#include "input/btf_input.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <memory>

#include "core/error.hpp"
#include "input/bonn_btf.hpp"
#include "input/ubo_btf.hpp"
#include "input/ubo_btf_data.hpp"
#include "input/zip_archive.hpp"
#include "model/btf_scratch.hpp"
#include "rectify/rectified_set.hpp"

namespace btfkit::input {
namespace fs = std::filesystem;

bool is_ubo_btf_file(const fs::path& input) {
  std::string e = input.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return e == ".btf" && fs::is_regular_file(input);
}

void BtfInputPlan::complete(model::BtfData& data) const {
  // A view whose every image was rejected is filled by the model; it still needs a direction.
  for (size_t v = 0; v < view_dir.size() && v < data.view_dirs.size(); ++v)
    if (data.view_dirs[v].isZero()) data.view_dirs[v] = view_dir[v];
  data.repeated_images = repeated_images;
  data.unrectified_images = unrectified_images;
  if (light_positions_mm.size() == size_t(lights) && lights > 0) data.light_positions_mm = light_positions_mm;
  data.units = units;
  data.turntable = turntable;
}

BtfInputPlan plan_btf_input(const fs::path& input, const BtfInputOptions& o) {
  BtfInputPlan plan;
  std::string& kind = plan.kind;
  std::vector<model::BtfImage>& images = plan.images;
  int& lights = plan.lights;
  int& views = plan.views;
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
    plan.view_directions = rectify::model_view_directions(set.records, o.directions);
    const rectify::ModelViewDirections& dirs = plan.view_directions;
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
    plan.turntable = angles.size() > 1;
    if (images.empty()) throw FileError(input, "no accepted images to model");
    plan.view_dir = view_dir;
    plan.repeated_images = repeated;
    plan.unrectified_images = missing ? long(missing->size()) : 0;
    plan.light_positions_mm = light_positions;
    plan.units = set.header.units;
  } else if (fs::is_directory(input)) {
    kind = "Bonn folder";
    const BonnSet set = read_bonn_folder(input);
    for (const auto& e : set.entries) images.push_back({e.light, e.view, e.light_dir, e.view_dir, e.file, {}, o.transfer, {}});
    lights = int(set.light_dirs.size());
    views = int(set.view_dirs.size());
  } else if (is_ubo_btf_file(input)) {
    kind = "Bonn .btf";
    if (o.transfer.kind != Transfer::Auto)
      throw FileError(input, "is a .btf file, whose values are linear as stored: --transfer does not apply to it");
    plan.btf = read_ubo_btf(input);
    lights = plan.btf->lights();
    views = plan.btf->views();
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
    throw FileError(input, "neither a rectified set (manifest.json), a folder of Bonn BTF images, a Bonn .zip nor a "
                           "Bonn UBO2014 .btf file");
  }
  return plan;
}

model::BtfData assemble_btf_input(const BtfInputPlan& plan, int threads) {
  model::BtfData data = plan.btf ? assemble_ubo_btf(*plan.btf, threads)
                                 : model::assemble_btf(plan.images, plan.lights, plan.views, threads);
  plan.complete(data);
  return data;
}

TensorRows tensor_rows(const BtfInputPlan& plan) {
  if (plan.btf) return {model::Index(plan.btf->texels()) * model::Index(plan.btf->channels.size()), int(plan.btf->channels.size())};
  const Image first = model::load_btf_image(plan.images.at(0));
  return {model::Index(first.width) * first.height * first.channels, first.channels};
}

StreamedInput stream_btf_input(const BtfInputPlan& plan, const fs::path& scratch_dir, model::Index block_rows,
                               int threads, const std::function<void(long)>& progress, model::RowRange slab) {
  StreamedInput s;
  if (plan.btf) {
    s.whole = std::make_unique<UboBtfBlockSource>(*plan.btf, threads);
    const model::Index rows = slab.rows < 0 ? s.whole->texels() - slab.first : slab.rows;
    s.source = std::make_unique<model::SlabBlockSource>(*s.whole, slab.first, rows);
    s.data = describe_ubo_btf(*plan.btf);
  } else {
    auto scratch = std::make_unique<model::BtfScratch>(plan.images, plan.lights, plan.views, scratch_dir, block_rows,
                                                       threads, progress, slab);
    s.data = scratch->data();
    s.source = std::move(scratch);
  }
  plan.complete(s.data);
  return s;
}

model::BtfData load_btf_input(const fs::path& input, const BtfInputOptions& o, std::string& kind,
                              rectify::ModelViewDirections* view_directions) {
  const BtfInputPlan plan = plan_btf_input(input, o);
  kind = plan.kind;
  if (view_directions) *view_directions = plan.view_directions;
  return assemble_btf_input(plan, o.threads);
}

}  // namespace btfkit::input
