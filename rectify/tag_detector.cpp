#include "rectify/tag_detector.hpp"

#include <algorithm>

#include <apriltag.h>

#include "core/error.hpp"
#include "core/tag_families.hpp"

namespace btfkit::rectify {

struct TagDetector::Impl {
  TagFamilyPtr family{nullptr, nullptr};  // core/tag_families: the table sim/ draws from too
  apriltag_detector_t* detector = nullptr;
  ~Impl() {
    if (detector) apriltag_detector_destroy(detector);  // before the family it refers to
  }
};

TagDetector::TagDetector(const std::string& family, const DetectorOptions& options)
    : impl_(std::make_unique<Impl>()), options_(options) {
  impl_->family = create_tag_family(family);  // throws for an unknown family, before the options
  if (!(options.decimate >= 1) || options.threads < 1 || options.max_hamming < 0)
    throw Error("detector: decimate must be >= 1, threads >= 1, max_hamming >= 0");
  impl_->detector = apriltag_detector_create();
  // Correcting more bits than we accept only costs time and memory (the decode table).
  apriltag_detector_add_family_bits(impl_->detector, impl_->family.get(), std::min(options.max_hamming, 2));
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
