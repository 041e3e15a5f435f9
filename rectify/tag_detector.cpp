#include "rectify/tag_detector.hpp"

#include <algorithm>

#include <apriltag.h>
#include <tag16h5.h>
#include <tag25h9.h>
#include <tag36h10.h>
#include <tag36h11.h>
#include <tagCircle21h7.h>
#include <tagCircle49h12.h>
#include <tagCustom48h12.h>
#include <tagStandard41h12.h>
#include <tagStandard52h13.h>

#include "core/error.hpp"

namespace btfkit::rectify {
namespace {

struct FamilyEntry {
  const char* name;
  apriltag_family_t* (*create)();
  void (*destroy)(apriltag_family_t*);
};

// The same families sim/tag_family.cpp renders. The table is repeated there because sim/ may not
// include rectify/ (docs/architecture.md); both are a list of the library's own constructors.
constexpr FamilyEntry kFamilies[] = {
    {"tag36h11", tag36h11_create, tag36h11_destroy},
    {"tag36h10", tag36h10_create, tag36h10_destroy},
    {"tag25h9", tag25h9_create, tag25h9_destroy},
    {"tag16h5", tag16h5_create, tag16h5_destroy},
    {"tagCircle21h7", tagCircle21h7_create, tagCircle21h7_destroy},
    {"tagCircle49h12", tagCircle49h12_create, tagCircle49h12_destroy},
    {"tagCustom48h12", tagCustom48h12_create, tagCustom48h12_destroy},
    {"tagStandard41h12", tagStandard41h12_create, tagStandard41h12_destroy},
    {"tagStandard52h13", tagStandard52h13_create, tagStandard52h13_destroy},
};

}  // namespace

struct TagDetector::Impl {
  const FamilyEntry* entry = nullptr;
  apriltag_family_t* family = nullptr;
  apriltag_detector_t* detector = nullptr;
  ~Impl() {
    if (detector) apriltag_detector_destroy(detector);
    if (family) entry->destroy(family);
  }
};

TagDetector::TagDetector(const std::string& family, const DetectorOptions& options)
    : impl_(std::make_unique<Impl>()), options_(options) {
  for (const auto& f : kFamilies)
    if (family == f.name) impl_->entry = &f;
  if (!impl_->entry) {
    std::string known;
    for (const auto& f : kFamilies) known += std::string(known.empty() ? "" : ", ") + f.name;
    throw Error("unknown tag family '" + family + "' (known: " + known + ")");
  }
  if (!(options.decimate >= 1) || options.threads < 1 || options.max_hamming < 0)
    throw Error("detector: decimate must be >= 1, threads >= 1, max_hamming >= 0");
  impl_->family = impl_->entry->create();
  impl_->detector = apriltag_detector_create();
  // Correcting more bits than we accept only costs time and memory (the decode table).
  apriltag_detector_add_family_bits(impl_->detector, impl_->family, std::min(options.max_hamming, 2));
  impl_->detector->quad_decimate = options.decimate;
  impl_->detector->quad_sigma = options.blur_sigma;
  impl_->detector->decode_sharpening = options.sharpening;
  impl_->detector->nthreads = options.threads;
  impl_->detector->refine_edges = true;
}

TagDetector::~TagDetector() = default;

int TagDetector::width_at_border() const { return impl_->family->width_at_border; }
int TagDetector::total_width() const { return impl_->family->total_width; }

std::vector<TagDetection> TagDetector::detect(const GreyU8& image) {
  return detect(image, options_.decimate);
}

std::vector<TagDetection> TagDetector::detect(const GreyU8& image, float decimate) {
  const int side = std::min(image.width, image.height);
  if (side < kMinDetectorSide) return {};
  impl_->detector->quad_decimate = std::clamp(decimate, 1.0f, float(side / kMinDetectorSide));
  impl_->detector->refine_edges = options_.refine_edges;
  image_u8_t im{image.width, image.height, image.width,
                const_cast<uint8_t*>(image.pixels.data())};
  zarray_t* found = apriltag_detector_detect(impl_->detector, &im);
  std::vector<TagDetection> out;
  for (int i = 0; i < zarray_size(found); ++i) {
    apriltag_detection_t* d;
    zarray_get(found, i, &d);
    TagDetection t;
    t.id = d->id;
    t.hamming = d->hamming;
    t.decision_margin = d->decision_margin;
    for (int k = 0; k < 4; ++k) t.corners[size_t(k)] = {d->p[k][0] - 0.5, d->p[k][1] - 0.5};
    out.push_back(t);
  }
  apriltag_detections_destroy(found);
  return out;
}

}  // namespace btfkit::rectify
