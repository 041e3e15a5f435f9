#include "calibration/radiometry_fit.hpp"

#include <algorithm>
#include <cmath>
#include <map>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "core/camera_model.hpp"
#include "core/error.hpp"
#include "core/parallel.hpp"
#include "core/statistics.hpp"
#include "rectify/reflectance.hpp"

namespace btfkit::calibration {

void RadiometryFitOptions::validate() const {
  if (!(white_albedo > 0 && white_albedo <= 1.5)) throw Error("radiometry: the white albedo must be in (0, 1.5]");
  if (degree < 0 || degree > 6) throw Error("radiometry: the field degree must be in 0..6");
  if (block_texels < 1 || block_texels > 256) throw Error("radiometry: the block size must be 1..256 texels");
  if (!(min_valid_fraction > 0 && min_valid_fraction <= 1)) throw Error("radiometry: min_valid_fraction must be in (0, 1]");
  if (!(outlier_sigmas > 0)) throw Error("radiometry: outlier_sigmas must be positive");
  if (!(edge_margin_mm >= 0)) throw Error("radiometry: edge_margin_mm must be >= 0");
}

double per_us_factor(const rectify::RectifiedSetHeader& header, const rectify::RectifiedRecord& r) {
  if (header.units != "value" && header.units != "value_per_us")
    throw Error("radiometry: the set's textures are " + header.units + " already, not radiance");
  if (header.units == "value" && !(r.context.exposure_us.value_or(0) > 0))
    throw Error("radiometry: " + r.source + " records no exposure time: its values cannot be made per microsecond");
  return rectify::per_us_factor(r.context);  // the rule rectify --radiometry applies
}

namespace {

struct Block {
  double qx, qy;         // rig frame / scale_mm
  double y[3];           // log(mean of T / (cos_i / r^2)) per channel, per microsecond, / albedo
};

struct ImageBlocks {
  int led = 0, camera = 0;  // indices into the fit's lists
  long index = 0;
  std::vector<Block> blocks;
};

}  // namespace

RadiometryFitResult fit_radiometry(const rectify::RectifiedSet& set, const RadiometryFitOptions& o) {
  o.validate();
  const rectify::RectifiedSetHeader& h = set.header;
  std::vector<const rectify::RectifiedRecord*> records;
  std::map<int, Eigen::Vector3d> led_positions;  // rig frame
  std::map<std::string, int> camera_ids;
  for (const auto& r : set.records) {
    if (!r.accepted) continue;
    if (!r.context.light || *r.context.light < 0 || !r.context.light_pos_mm || r.camera.empty())
      throw FileError(set.dir, "image " + r.source + " has no LED, LED position or camera: rectify the white tile's "
                               "capture session, not loose photos");
    per_us_factor(h, r);  // throws for reflectance, or a missing exposure
    const Eigen::Vector3d rig = turntable_rig_to_sample(r.context.turntable_deg.value_or(0)).transpose() * *r.context.light_pos_mm;
    auto [it, fresh] = led_positions.emplace(*r.context.light, rig);
    if (!fresh && (it->second - rig).norm() > 1.0)
      throw FileError(set.dir, "LED " + std::to_string(*r.context.light) + " is recorded at two positions more than 1 mm apart");
    camera_ids.emplace(r.camera, 0);
    records.push_back(&r);
  }
  if (records.empty()) throw FileError(set.dir, "no accepted images of the white tile");
  std::map<int, int> led_slot;
  for (const auto& [index, pos] : led_positions) led_slot[index] = int(led_slot.size());
  int next = 0;
  for (auto& [id, slot] : camera_ids) slot = next++;
  const int L = int(led_slot.size()), K = int(camera_ids.size()), J = RadiometryModel::terms(o.degree);
  const RectMm& rect = h.texture.rect;
  const double scale = std::max({std::abs(rect.x0), std::abs(rect.x1), std::abs(rect.y0), std::abs(rect.y1), 1e-9});

  // Blocks of every image (decoded in parallel).
  std::vector<ImageBlocks> images(records.size());
  const int B = o.block_texels;
  parallel_for(records.size(), resolve_thread_count(o.threads), [&](size_t i) {
    const rectify::RectifiedRecord& r = *records[i];
    const Image tex = load_image(set.dir / r.texture);
    const Image mask = load_image(set.dir / r.mask);
    if (tex.channels < 3 || mask.width != tex.width || mask.height != tex.height)
      throw FileError(set.dir / r.texture, "the white tile's textures must be RGB, with a mask of their size");
    const double per_us = per_us_factor(h, r);
    const Eigen::Matrix3d to_rig = turntable_rig_to_sample(r.context.turntable_deg.value_or(0)).transpose();
    ImageBlocks& out = images[i];
    out.led = led_slot.at(*r.context.light);
    out.camera = camera_ids.at(r.camera);
    out.index = r.index;
    for (int by = 0; by + B <= tex.height; by += B)
      for (int bx = 0; bx + B <= tex.width; bx += B) {
        double sum[3] = {0, 0, 0}, px = 0, py = 0;
        int n = 0;
        for (int y = by; y < by + B; ++y)
          for (int x = bx; x < bx + B; ++x) {
            if (mask.at(x, y) < 0.5f) continue;
            const Eigen::Vector2d p = h.texture.mm_from_texel(x, y);
            if (std::min({p.x() - rect.x0, rect.x1 - p.x(), p.y() - rect.y0, rect.y1 - p.y()}) < o.edge_margin_mm) continue;
            const double g = near_field_factor(*r.context.light_pos_mm, p);
            if (!(g > 0)) continue;
            for (int c = 0; c < 3; ++c) sum[c] += tex.at(x, y, c) / g;
            px += p.x(), py += p.y();
            ++n;
          }
        if (n < o.min_valid_fraction * B * B) continue;
        Block b;
        const Eigen::Vector3d q = to_rig * Eigen::Vector3d(px / n, py / n, 0) / scale;
        b.qx = q.x(), b.qy = q.y();
        bool ok = true;
        for (int c = 0; c < 3; ++c) {
          const double mean = sum[c] / n * per_us / o.white_albedo;
          ok = ok && mean > 0;
          b.y[c] = ok ? std::log(mean) : 0;
        }
        if (ok) out.blocks.push_back(b);
      }
  });

  // Unknowns: a (L x 3), b (K x 3), F (L x J), G (K x J).
  const int N = 3 * L + 3 * K + J * (L + K);
  const int a0 = 0, b0 = 3 * L, f0 = 3 * L + 3 * K, g0 = f0 + J * L;
  std::vector<std::vector<char>> keep(images.size());
  for (size_t i = 0; i < images.size(); ++i) keep[i].assign(images[i].blocks.size(), 1);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(N);
  std::vector<double> m(size_t(std::max(J, 1)));
  auto predict = [&](const ImageBlocks& im, const Block& b, int c) {
    RadiometryModel::monomials(b.qx, b.qy, o.degree, m.data());
    double v = x[a0 + 3 * im.led + c] + x[b0 + 3 * im.camera + c];
    for (int j = 0; j < J; ++j) v += m[size_t(j)] * (x[f0 + J * im.led + j] + x[g0 + J * im.camera + j]);
    return v;
  };
  long blocks = 0, outliers = 0;
  double rms = 0;
  for (int round = 0; round < 2; ++round) {
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(N, N);
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(N);
    std::vector<int> idx(size_t(2 + 2 * J));
    std::vector<double> coef(idx.size());
    blocks = 0;
    for (size_t i = 0; i < images.size(); ++i) {
      const ImageBlocks& im = images[i];
      for (size_t k = 0; k < im.blocks.size(); ++k) {
        if (!keep[i][k]) continue;
        const Block& b = im.blocks[k];
        ++blocks;
        RadiometryModel::monomials(b.qx, b.qy, o.degree, m.data());
        for (int c = 0; c < 3; ++c) {
          idx[0] = a0 + 3 * im.led + c, coef[0] = 1;
          idx[1] = b0 + 3 * im.camera + c, coef[1] = 1;
          for (int j = 0; j < J; ++j) {
            idx[size_t(2 + j)] = f0 + J * im.led + j, coef[size_t(2 + j)] = m[size_t(j)];
            idx[size_t(2 + J + j)] = g0 + J * im.camera + j, coef[size_t(2 + J + j)] = m[size_t(j)];
          }
          for (size_t p = 0; p < idx.size(); ++p) {
            rhs[idx[p]] += coef[p] * b.y[c];
            for (size_t q = 0; q < idx.size(); ++q) A(idx[p], idx[q]) += coef[p] * coef[q];
          }
        }
      }
    }
    if (blocks < 3 * L)
      throw FileError(set.dir, "only " + std::to_string(blocks) + " blocks of " + std::to_string(B) + "x" + std::to_string(B) +
                                   " texels are valid: too few for " + std::to_string(L) + " LEDs (a smaller --block?)");
    // The model's split between LED and camera is not determined (a constant or field moved from
    // every LED to every camera changes nothing): a tiny ridge picks the smallest-norm split.
    const double ridge = 1e-9 * A.diagonal().maxCoeff();
    A.diagonal().array() += ridge;
    x = A.ldlt().solve(rhs);
    if (!x.allFinite()) throw Error("radiometry: the fit failed (degenerate data?)");
    std::vector<double> residuals;
    for (size_t i = 0; i < images.size(); ++i)
      for (size_t k = 0; k < images[i].blocks.size(); ++k) {
        if (!keep[i][k]) continue;
        for (int c = 0; c < 3; ++c) residuals.push_back(images[i].blocks[k].y[c] - predict(images[i], images[i].blocks[k], c));
      }
    double sq = 0;
    for (double r : residuals) sq += r * r;
    rms = std::sqrt(sq / double(residuals.size()));
    if (round == 1) break;
    std::vector<double> abs_r(residuals.size());
    for (size_t k = 0; k < residuals.size(); ++k) abs_r[k] = std::abs(residuals[k]);
    const double limit = o.outlier_sigmas * 1.4826 * std::max(upper_median(std::move(abs_r)), 1e-6);
    for (size_t i = 0; i < images.size(); ++i)
      for (size_t k = 0; k < images[i].blocks.size(); ++k)
        for (int c = 0; c < 3; ++c)
          if (std::abs(images[i].blocks[k].y[c] - predict(images[i], images[i].blocks[k], c)) > limit) {
            keep[i][k] = 0;
            ++outliers;
            break;
          }
  }

  RadiometryFitResult out;
  RadiometryModel& model = out.model;
  model.degree = o.degree;
  model.scale_mm = scale;
  model.white_albedo = o.white_albedo;
  // Presentation: the cameras' responses have a geometric mean of 1 per channel; the LEDs carry the rest.
  Eigen::Vector3d mean_b = Eigen::Vector3d::Zero();
  for (int k = 0; k < K; ++k)
    for (int c = 0; c < 3; ++c) mean_b[c] += x[b0 + 3 * k + c] / K;
  for (const auto& [index, slot] : led_slot) {
    RadiometryModel::Led l;
    l.index = index;
    l.position_mm = led_positions.at(index);
    for (int c = 0; c < 3; ++c) l.rgb[c] = std::exp(x[a0 + 3 * slot + c] + mean_b[c]);
    for (int j = 0; j < J; ++j) l.field.push_back(x[f0 + J * slot + j]);
    model.leds.push_back(l);
  }
  for (const auto& [id, slot] : camera_ids) {
    RadiometryModel::Camera cam;
    cam.id = id;
    for (int c = 0; c < 3; ++c) cam.rgb[c] = std::exp(x[b0 + 3 * slot + c] - mean_b[c]);
    for (int j = 0; j < J; ++j) cam.field.push_back(x[g0 + J * slot + j]);
    model.cameras.push_back(cam);
  }
  model.validate();

  RadiometryFitReport& rep = out.report;
  rep.images = long(images.size());
  rep.blocks = blocks;
  rep.outliers = outliers;
  rep.rms_percent = 100 * rms;
  for (size_t i = 0; i < images.size(); ++i) {
    double worst = 0;
    for (size_t k = 0; k < images[i].blocks.size(); ++k) {
      if (!keep[i][k]) continue;
      for (int c = 0; c < 3; ++c)
        worst = std::max(worst, std::abs(std::expm1(images[i].blocks[k].y[c] - predict(images[i], images[i].blocks[k], c))));
    }
    rep.flatness.push_back({images[i].index, *records[i]->context.light, records[i]->camera, 100 * worst});
    rep.max_deviation_percent = std::max(rep.max_deviation_percent, 100 * worst);
  }
  return out;
}

}  // namespace btfkit::calibration

namespace btfkit::calibration {

void check_radiometry_covers(const RadiometryModel& model, const SessionHeader& session, double max_led_shift_mm) {
  for (const SessionLight& l : session.lights) {
    const RadiometryModel::Led* m = model.led(l.index);
    if (!m)
      throw Error("radiometry: the session's LED " + std::to_string(l.index) + " (" + l.label +
                  ") is not in the radiometric calibration: was the white tile captured under every LED?");
    const double shift = (m->position_mm - l.position_mm).norm();
    if (shift > max_led_shift_mm)
      throw Error("radiometry: the session's LED " + std::to_string(l.index) + " is " + std::to_string(shift) +
                  " mm from where the white capture had it: another rig, or a moved LED?");
  }
  for (const SessionCamera& c : session.cameras)
    if (!model.camera(c.id))
      throw Error("radiometry: the session's camera '" + c.id + "' is not in the radiometric calibration");
}

}  // namespace btfkit::calibration
