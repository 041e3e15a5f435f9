// The evaluation (model/evaluate) against truths computed here: a model at its data's
// multilinear rank reproduces it exactly, RMSEs brute-forced over the sampled cells only, PSNR's
// closed form, the left-out indices' spread, predictions at sampled directions equal to the
// nearest sampled pair's.
#include <algorithm>
#include <cmath>
#include <set>

#include <catch2/catch.hpp>

#include "core/error.hpp"
#include "model/evaluate.hpp"
#include "model/pca.hpp"
#include "model/synthesis.hpp"
#include "model/tensortextures.hpp"
#include "sim/hemisphere.hpp"
#include "support/random_tensor.hpp"

using namespace btfkit;
using namespace btfkit::model;
using Catch::Matchers::Contains;
using test::random_matrix;
using test::random_tensor;

namespace {

constexpr int kWidth = 4, kHeight = 3, kChannels = 2;  // 24 texels
constexpr Index kTexels = kWidth * kHeight * kChannels, kLights = 8, kViews = 6;

// Multilinear rank (., 3, 2): texels x 8 lights x 6 views, every cell present.
BtfData low_rank_data(std::uint64_t seed) {
  BtfData b;
  b.D = mode_product(mode_product(random_tensor({kTexels, 3, 2}, seed), random_matrix(kLights, 3, seed + 1), 1),
                     random_matrix(kViews, 2, seed + 2), 2);
  b.width = kWidth, b.height = kHeight, b.channels = kChannels;
  b.light_dirs = sim::ring_directions(sim::auto_rings(int(kLights), 60));
  b.view_dirs = sim::ring_directions(sim::auto_rings(int(kViews), 50));
  b.present.assign(size_t(kLights * kViews), 1);
  return b;
}

Model model_of(const BtfData& b, Index illum_rank, Index view_rank) {
  Model m;
  m.tt = decompose(b.D, {.illum_rank = illum_rank, .view_rank = view_rank});
  m.width = b.width, m.height = b.height, m.channels = b.channels;
  m.light_dirs = b.light_dirs;
  m.view_dirs = b.view_dirs;
  return m;
}

// Sum of squared differences of two images (cells) of two tensors of texels x lights x views.
double squared_difference(const Tensor& a, Index la, Index va, const Tensor& b, Index lb, Index vb) {
  double sq = 0;
  for (Index t = 0; t < a.dim(0); ++t) sq += std::pow(double(a.at({t, la, va})) - double(b.at({t, lb, vb})), 2);
  return sq;
}

}  // namespace

TEST_CASE("evaluate: a model at its data's multilinear rank reconstructs it exactly", "[model][evaluate]") {
  const BtfData data = low_rank_data(11);
  const Evaluation e = evaluate(model_of(data, 3, 2), data, {.holdout = 0});
  CHECK(e.images == kLights * kViews);
  CHECK(e.units == "value");
  CHECK(e.peak == 1);
  CHECK(e.per_image.size() == size_t(kLights * kViews));
  double rms = 0;
  for (float v : data.D.values()) rms += double(v) * v;
  rms = std::sqrt(rms / double(data.D.size()));
  REQUIRE(rms > 1);
  CHECK(e.tensortextures.rmse < 1e-5 * rms);  // float precision
  CHECK(e.tensortextures.psnr_db == Approx(20 * std::log10(1 / e.tensortextures.rmse)));
  CHECK(e.tensortextures.psnr_db > 80);
  for (const ImageScore& s : e.per_image) CHECK(s.tensortextures_rmse < 1e-5 * rms);
  // The model's floats: T (texels x 3 x 2) and the two mode matrices.
  CHECK(e.tensortextures.storage_floats == kTexels * 3 * 2 + kLights * 3 + kViews * 2);
  // PCA: the most components k with k (texels + images) <= those floats.
  const Index k = (kTexels * 3 * 2 + kLights * 3 + kViews * 2) / (kTexels + kLights * kViews);
  CHECK(e.pca.components == k);
  CHECK(e.pca.storage_floats == k * (kTexels + kLights * kViews));
  CHECK(e.held_out_lights.slices.empty());
  CHECK(e.held_out_views.slices.empty());
  CHECK(std::isnan(e.held_out_lights.rmse));
  CHECK_FALSE(e.novel);
}

TEST_CASE("evaluate: the scores count the sampled cells only, whatever the others hold", "[model][evaluate]") {
  BtfData data = low_rank_data(21);
  // Noise, so that a model of ranks 2 x 2 is not exact.
  const Tensor noise = random_tensor(data.D.shape(), 99);
  for (Index k = 0; k < data.D.size(); ++k) data.D.data()[k] += 0.3f * noise.data()[k];
  const Model m = model_of(data, 2, 2);
  // Three cells without an image, holding garbage (the model was built before).
  const std::set<std::pair<Index, Index>> absent = {{1, 0}, {3, 2}, {7, 5}};
  for (const auto& [l, v] : absent) {
    data.present[size_t(l + kLights * v)] = 0;
    for (Index t = 0; t < kTexels; ++t) data.D.at({t, l, v}) = 1000.0f + float(t);
  }
  const Evaluation e = evaluate(m, data, {.holdout = 0});
  // Brute force over the present cells: the model's and PCA's reconstructions (PCA fitted to the
  // tensor as it is, garbage included, with the components evaluate reports).
  const Tensor R = reconstruct(m.tt);
  const Tensor P = reconstruct(fit_pca(data.D, e.pca.components), data.D.shape());
  double sq_tt = 0, sq_pca = 0;
  size_t row = 0;
  REQUIRE(e.per_image.size() == size_t(kLights * kViews) - absent.size());
  for (Index v = 0; v < kViews; ++v)
    for (Index l = 0; l < kLights; ++l) {
      if (absent.count({l, v})) continue;
      const double a = squared_difference(R, l, v, data.D, l, v), b = squared_difference(P, l, v, data.D, l, v);
      sq_tt += a, sq_pca += b;
      const ImageScore& s = e.per_image[row++];  // view-major, as the cells are stored
      CHECK(s.light == l);
      CHECK(s.view == v);
      // (evaluate subtracts in float, this in double)
      CHECK(s.tensortextures_rmse == Approx(std::sqrt(a / double(kTexels))).epsilon(1e-6));
      CHECK(s.pca_rmse == Approx(std::sqrt(b / double(kTexels))).epsilon(1e-6));
    }
  const double cells = double(e.per_image.size()) * double(kTexels);
  CHECK(e.tensortextures.rmse == Approx(std::sqrt(sq_tt / cells)).epsilon(1e-6));
  CHECK(e.pca.rmse == Approx(std::sqrt(sq_pca / cells)).epsilon(1e-6));
  CHECK(e.tensortextures.rmse > 0.05);  // not trivially zero
  CHECK(e.tensortextures.rmse < 10);    // the garbage (1000 and more) counts nowhere
  CHECK(e.pca.psnr_db == Approx(20 * std::log10(1 / e.pca.rmse)));
}

TEST_CASE("evaluate: masked texels and missing cells are not scored, in the data or in the held-out truth, and the filled fraction is reported", "[model][evaluate]") {
  BtfData data = low_rank_data(23);
  const Tensor noise = random_tensor(data.D.shape(), 98);
  for (Index k = 0; k < data.D.size(); ++k) data.D.data()[k] += 0.3f * noise.data()[k];
  const Model m = model_of(data, 2, 2);
  // Filled values, as assemble_btf leaves them, but far from anything the model predicts: a
  // missing cell (light 2, view 1) and masked texels in two cells (light 1, view 3; light 6, view 0).
  const size_t missing = 2 + size_t(kLights) * 1;
  data.present[missing] = 0;
  for (Index t = 0; t < kTexels; ++t) data.D.at({t, 2, 1}) = 500.0f;
  for (Index t : {Index(0), Index(5), Index(17)}) {
    data.masked.push_back({size_t(1 + kLights * 3), t});  // light 1, view 3
    data.D.at({t, 1, 3}) = 700.0f;
  }
  data.masked.push_back({size_t(6 + kLights * 0), Index(9)});  // light 6, view 0
  data.D.at({9, 6, 0}) = -900.0f;
  data.masked.push_back({missing, Index(4)});  // a missing cell's texel listed too: counted once
  const Evaluation e = evaluate(m, data, {.holdout = 2});
  // Brute force over the measured values only.
  auto measured = [&](Index t, Index l, Index v) {
    if (!data.present[size_t(l + kLights * v)]) return false;
    for (const auto& [cell, texel] : data.masked)
      if (cell == size_t(l + kLights * v) && texel == t) return false;
    return true;
  };
  const Tensor R = reconstruct(m.tt);
  double sq = 0;
  Index n = 0;
  for (Index v = 0; v < kViews; ++v)
    for (Index l = 0; l < kLights; ++l)
      for (Index t = 0; t < kTexels; ++t)
        if (measured(t, l, v)) sq += std::pow(double(R.at({t, l, v})) - data.D.at({t, l, v}), 2), ++n;
  const Index values = kTexels * kLights * kViews;
  REQUIRE(n == values - kTexels - 4);
  CHECK(e.tensortextures.coverage.measured_values == n);
  CHECK(e.tensortextures.coverage.filled_fraction == Approx(double(kTexels + 4) / double(values)));
  CHECK(e.tensortextures.rmse == Approx(std::sqrt(sq / double(n))).epsilon(1e-6));
  CHECK(e.tensortextures.rmse < 2);  // the filled 500, 700 and -900 count nowhere
  // Held out: the middles of 2 runs of 4 lights.
  const std::vector<Index> lights = held_out_indices(kLights, 2);
  REQUIRE(lights == std::vector<Index>{2, 6});
  // Light 2 lost its view-1 image, light 6 a texel of view 0: scored on the rest, against a
  // prediction from the model rebuilt without that light (brute force here).
  for (size_t h = 0; h < 2; ++h) {
    const Index l = lights[h];
    const Model part = held_out_model(m, data.D, 1, l);
    const Synthesizer s(part);
    double sq_h = 0;
    Index n_h = 0;
    for (Index v = 0; v < kViews; ++v) {
      const Image img = s.render(m.view_dirs[size_t(v)], m.light_dirs[size_t(l)]);
      for (Index t = 0; t < kTexels; ++t)
        if (measured(t, l, v)) sq_h += std::pow(double(img.pixels[size_t(t)]) - data.D.at({t, l, v}), 2), ++n_h;
    }
    INFO("held-out light " << l);
    CHECK(e.held_out_lights.slices[h].coverage.measured_values == n_h);
    CHECK(e.held_out_lights.slices[h].rmse == Approx(std::sqrt(sq_h / double(n_h))).epsilon(1e-6));
    CHECK(e.held_out_lights.slices[h].rmse < 2);
  }
  CHECK(e.held_out_lights.coverage.measured_values == 2 * kTexels * kViews - kTexels - 1);
  CHECK(e.held_out_lights.coverage.filled_fraction == Approx(double(kTexels + 1) / double(2 * kTexels * kViews)));
  const nlohmann::json j = to_json(e, {});
  CHECK(j["tensortextures"]["filled_fraction"].get<double>() == Approx(e.tensortextures.coverage.filled_fraction));
  CHECK(j["held_out_lights"]["measured_values"].get<Index>() == e.held_out_lights.coverage.measured_values);
}

TEST_CASE("PSNR: 20 log10(peak / rmse), the peak 1 but for radiance per microsecond", "[model][evaluate]") {
  CHECK(psnr(0.1, 1) == Approx(20));
  CHECK(psnr(0.01, 2) == Approx(20 * std::log10(200.0)));
  CHECK(psnr(3, 3) == Approx(0).margin(1e-12));
  CHECK(std::isinf(psnr(0, 1)));
  BtfData b = low_rank_data(5);
  for (const char* units : {"value", "reflectance"}) {
    b.units = units;
    CHECK(peak_of(b) == 1);
  }
  b.units = "value_per_us";
  for (Index k = 0; k < b.D.size(); ++k) b.D.data()[k] = std::min(b.D.data()[k], 5.0f);
  b.D.at({7, 2, 3}) = 7.5f;
  CHECK(peak_of(b) == 7.5);
  for (Index k = 0; k < b.D.size(); ++k) b.D.data()[k] = -std::abs(b.D.data()[k]);
  CHECK(peak_of(b) == 1);  // nothing positive
  // An evaluation's PSNRs are against its data's peak.
  BtfData radiance = low_rank_data(6);
  radiance.units = "value_per_us";
  double peak = 0;
  for (float v : radiance.D.values()) peak = std::max(peak, double(v));
  const Evaluation e = evaluate(model_of(radiance, 2, 2), radiance, {.holdout = 1});
  CHECK(e.peak == peak);
  CHECK(e.tensortextures.psnr_db == Approx(20 * std::log10(peak / e.tensortextures.rmse)));
  CHECK(e.held_out_views.psnr_db == Approx(20 * std::log10(peak / e.held_out_views.rmse)));
}

TEST_CASE("held out: the left-out indices are the middles of equal runs, at most n - 3 of them", "[model][evaluate]") {
  CHECK(held_out_indices(12, 4) == std::vector<Index>{1, 4, 7, 10});
  CHECK(held_out_indices(8, 2) == std::vector<Index>{2, 6});
  CHECK(held_out_indices(6, 4) == std::vector<Index>{1, 3, 5});  // 6 - 3 = 3 of them at most
  CHECK(held_out_indices(5, 4) == std::vector<Index>{1, 3});
  CHECK(held_out_indices(6, 2) == std::vector<Index>{1, 4});
  CHECK(held_out_indices(24, 1) == std::vector<Index>{12});
  CHECK(held_out_indices(3, 4).empty());
  CHECK(held_out_indices(2, 4).empty());
  CHECK(held_out_indices(12, 0).empty());
  CHECK_THROWS_WITH(evaluate(Model{}, BtfData{}, {.holdout = -1}), Contains("eval: ") && Contains("at least 0, not -1"));
}

TEST_CASE("held out: the slice dropped, and images every light or view shares predicted exactly", "[model][evaluate]") {
  const Tensor D = random_tensor({5, 4, 3}, 3);
  const Tensor light = drop_slice(D, 1, 2), view = drop_slice(D, 2, 0);
  REQUIRE(light.shape() == std::vector<Index>{5, 3, 3});
  REQUIRE(view.shape() == std::vector<Index>{5, 4, 2});
  for (Index t = 0; t < 5; ++t)
    for (Index v = 0; v < 3; ++v)
      for (Index l = 0; l < 4; ++l) {
        if (l != 2) CHECK(light.at({t, l < 2 ? l : l - 1, v}) == D.at({t, l, v}));
        if (v != 0) CHECK(view.at({t, l, v - 1}) == D.at({t, l, v}));
      }
  // Every cell holds the same texture: any blend of the remaining directions (weights summing to
  // one) is that texture, so each left-out light and view is predicted exactly.
  BtfData data = low_rank_data(1);
  const Tensor texture = random_tensor({kTexels}, 8);
  for (Index v = 0; v < kViews; ++v)
    for (Index l = 0; l < kLights; ++l)
      for (Index t = 0; t < kTexels; ++t) data.D.at({t, l, v}) = 2 + texture.data()[t];
  const Evaluation e = evaluate(model_of(data, 1, 1), data, {.holdout = 2});
  REQUIRE(e.held_out_lights.slices.size() == 2);
  REQUIRE(e.held_out_views.slices.size() == 2);
  CHECK(e.held_out_lights.slices[0].index == 2);  // held_out_indices(8, 2)
  CHECK(e.held_out_lights.slices[1].index == 6);
  CHECK(e.held_out_views.slices[0].index == 1);   // held_out_indices(6, 2)
  CHECK(e.held_out_views.slices[1].index == 4);
  for (const HeldOut* h : {&e.held_out_lights, &e.held_out_views}) {
    for (const HeldOutSlice& s : h->slices) CHECK(s.rmse < 1e-5);
    CHECK(h->rmse < 1e-5);
  }
  // On data that is not so simple: the mode's RMSE is the RMS of its slices', each a prediction.
  const BtfData noisy = low_rank_data(2);
  const Evaluation f = evaluate(model_of(noisy, 3, 2), noisy, {.holdout = 3});
  for (const HeldOut* h : {&f.held_out_lights, &f.held_out_views}) {
    REQUIRE(h->slices.size() == 3);
    double sq = 0;
    for (const HeldOutSlice& s : h->slices) sq += s.rmse * s.rmse;
    CHECK(h->rmse == Approx(std::sqrt(sq / 3)));
    CHECK(h->rmse > 0);
    CHECK(h->psnr_db == Approx(20 * std::log10(1 / h->rmse)));
  }
  // The rebuilt model: the remaining directions, and at the data's multilinear rank the
  // remaining data exactly.
  const BtfData exact = low_rank_data(3);
  const Model part = held_out_model(model_of(exact, 3, 2), exact.D, 2, 4);
  REQUIRE(part.view_dirs.size() == size_t(kViews - 1));
  CHECK(part.view_dirs[3] == exact.view_dirs[3]);
  CHECK(part.view_dirs[4] == exact.view_dirs[5]);
  CHECK(part.light_dirs == exact.light_dirs);
  CHECK(part.tt.U_illum.cols() == 3);
  CHECK(part.tt.U_view.cols() == 2);
  const Tensor rest = drop_slice(exact.D, 2, 4), rebuilt = reconstruct(part.tt);
  REQUIRE(rebuilt.shape() == rest.shape());
  double worst = 0;
  for (Index k = 0; k < rest.size(); ++k) worst = std::max(worst, std::abs(double(rebuilt.data()[k]) - rest.data()[k]));
  CHECK(worst < 1e-4);
  const HeldOutSlice one =
      held_out_error(model_of(noisy, 3, 2), noisy.D, MeasuredValues(noisy), 1, f.held_out_lights.slices[1].index);
  CHECK(one.index == f.held_out_lights.slices[1].index);
  CHECK(one.rmse == Approx(f.held_out_lights.slices[1].rmse).epsilon(1e-6));
}

TEST_CASE("new directions: at sampled directions the prediction is the nearest sampled pair's", "[model][evaluate]") {
  const BtfData data = low_rank_data(31);
  const Model m = model_of(data, 2, 2);  // not exact, so the errors are not zero
  const Tensor R = reconstruct(m.tt);
  // A second capture at three of the sampled lights and two of the views, with its own noise, one
  // cell without an image (garbage).
  const std::vector<Index> lights = {0, 3, 5}, views = {1, 4};
  BtfData n;
  n.D = Tensor({kTexels, 3, 2});
  n.width = kWidth, n.height = kHeight, n.channels = kChannels;
  for (Index l : lights) n.light_dirs.push_back(data.light_dirs[size_t(l)]);
  for (Index v : views) n.view_dirs.push_back(data.view_dirs[size_t(v)]);
  n.present.assign(6, 1);
  const Tensor noise = random_tensor(n.D.shape(), 77);
  for (Index v = 0; v < 2; ++v)
    for (Index l = 0; l < 3; ++l)
      for (Index t = 0; t < kTexels; ++t)
        n.D.at({t, l, v}) = data.D.at({t, lights[size_t(l)], views[size_t(v)]}) + 0.1f * noise.at({t, l, v});
  n.present[1 + 3 * 1] = 0;
  for (Index t = 0; t < kTexels; ++t) n.D.at({t, 1, 1}) = -500;
  const NovelEvaluation e = evaluate_novel(m, n, "second", 1);
  CHECK(e.input == "second");
  CHECK(e.images == 5);
  CHECK(e.clamped == 0);
  REQUIRE(e.per_image.size() == 5);
  double sq = 0;
  size_t row = 0;
  for (Index v = 0; v < 2; ++v)
    for (Index l = 0; l < 3; ++l) {
      if (l == 1 && v == 1) continue;
      const NovelImage& r = e.per_image[row++];
      CHECK(r.light == l);
      CHECK(r.view == v);
      CHECK(r.light_dir == n.light_dirs[size_t(l)]);
      CHECK(r.view_dir == n.view_dirs[size_t(v)]);
      CHECK_FALSE(r.clamped);
      // The model's reconstruction of the sampled cell against this capture's image.
      const double truth = std::sqrt(squared_difference(R, lights[size_t(l)], views[size_t(v)], n.D, l, v) / double(kTexels));
      CHECK(r.rmse == Approx(truth).epsilon(1e-4));
      CHECK(r.nearest_rmse == Approx(r.rmse).epsilon(1e-5));
      sq += truth * truth;
    }
  CHECK(e.rmse == Approx(std::sqrt(sq / 5)).epsilon(1e-4));
  CHECK(e.nearest_rmse == Approx(e.rmse).epsilon(1e-5));
  CHECK(e.psnr_db == Approx(20 * std::log10(1 / e.rmse)));
  CHECK(e.nearest_psnr_db == Approx(20 * std::log10(1 / e.nearest_rmse)));
}

TEST_CASE("nearest direction: the sampled direction at the smallest angle", "[model][evaluate]") {
  const std::vector<Eigen::Vector3d> dirs = sim::ring_directions(sim::auto_rings(13, 70));
  for (int k = 0; k < 50; ++k) {
    const Eigen::Vector3d d = Eigen::Vector3d(std::sin(0.1 * k) * 0.9, std::cos(0.37 * k) * 0.9, 0.5 + 0.01 * k).normalized();
    size_t best = 0;
    for (size_t i = 0; i < dirs.size(); ++i)
      if (std::acos(std::min(1.0, dirs[i].dot(d))) < std::acos(std::min(1.0, dirs[best].dot(d)))) best = i;
    CHECK(nearest_direction(dirs, d) == Index(best));
  }
  for (size_t i = 0; i < dirs.size(); ++i) CHECK(nearest_direction(dirs, dirs[i]) == Index(i));
  CHECK_THROWS_AS(nearest_direction({}, Eigen::Vector3d::UnitZ()), Error);
}

TEST_CASE("evaluate: data of another shape, textures of another size, no images are refused", "[model][evaluate]") {
  const BtfData data = low_rank_data(41);
  const Model m = model_of(data, 2, 2);
  BtfData fewer = data;
  fewer.D = drop_slice(data.D, 1, 0);
  fewer.light_dirs.erase(fewer.light_dirs.begin());
  fewer.present.assign(size_t((kLights - 1) * kViews), 1);
  CHECK_THROWS_WITH(evaluate(m, fewer), "eval: the model's shape does not match the data (was it built from it?)");
  CHECK_THROWS_WITH(evaluate(m, fewer, {.data_name = "set/r"}), "eval: the model's shape does not match set/r (was it built from it?)");
  BtfData wider = data;
  wider.width = 6, wider.height = 2;  // as many texels, another texture size
  CHECK_THROWS_WITH(evaluate_novel(m, wider, "n", 1),
                    "eval: n has 6x2x2 textures, the model 4x3x2 (rectify both at the same texel density)");
  BtfData none = data;
  none.present.assign(none.present.size(), 0);
  CHECK_THROWS_WITH(evaluate_novel(m, none, "n", 1), "eval: n has no images");
}

TEST_CASE("evaluate: the JSON of btfkit eval", "[model][evaluate]") {
  const BtfData data = low_rank_data(51);
  const Model m = model_of(data, 3, 2);
  Evaluation e = evaluate(m, data, {.holdout = 1});
  nlohmann::json j = to_json(e, {"m.btfm", "r", "measured"});
  CHECK(j["model"] == "m.btfm");
  CHECK(j["input"] == "r");
  CHECK(j["directions"] == "measured");
  CHECK(j["images"] == kLights * kViews);
  CHECK(j["units"] == "value");
  CHECK(j["psnr_peak"] == 1.0);
  CHECK(j["tensortextures"]["rmse"] == e.tensortextures.rmse);
  CHECK(j["tensortextures"]["storage_floats"] == e.tensortextures.storage_floats);
  CHECK(j["pca"]["components"] == e.pca.components);
  CHECK(j["pca"]["storage_floats"] == e.pca.storage_floats);
  CHECK(j["held_out_lights"]["lights"].size() == 1);
  CHECK(j["held_out_lights"]["lights"][0]["light"] == 4);  // held_out_indices(8, 1)
  CHECK(j["held_out_views"]["views"][0]["view"] == 3);
  CHECK(j["held_out_views"]["views"][0]["clamped"].is_boolean());
  CHECK(j["per_image"].size() == size_t(kLights * kViews));
  CHECK(j["per_image"][9]["light"] == 1);
  CHECK(j["per_image"][9]["view"] == 1);
  CHECK(j["per_image"][9]["pca_rmse"] == e.per_image[9].pca_rmse);
  CHECK_FALSE(j.contains("novel_directions"));
  e.novel = evaluate_novel(m, data, "r", e.peak);
  j = to_json(e, {"m.btfm", "r", "measured"});
  CHECK(j["novel_directions"]["input"] == "r");
  CHECK(j["novel_directions"]["images"] == kLights * kViews);
  CHECK(j["novel_directions"]["per_image"][0]["light_dir"].size() == 3);
  CHECK(j["novel_directions"]["per_image"][0]["light_dir"][2] == data.light_dirs[0].z());
  // An exact reconstruction's PSNR is infinite: JSON has no infinity, so it prints null.
  e.tensortextures.psnr_db = psnr(0, 1);
  CHECK(to_json(e, {})["tensortextures"]["psnr_db"].dump() == "null");
}
