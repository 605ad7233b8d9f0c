// The AprilTag 3 library's detector and families behind a move-only owner.
#include "corral/perception/apriltag_library.h"

#include <apriltag/apriltag.h>
#include <apriltag/common/zarray.h>
#include <apriltag/tag16h5.h>
#include <apriltag/tag25h9.h>
#include <apriltag/tag36h11.h>

#include <algorithm>
#include <cmath>
#include <opencv2/core.hpp>

namespace corral {
namespace {

// A family's create/destroy pair by its library and Kalibr names.
struct FamilyFunctions {
  const char* name;
  const char* kalibr_name;
  apriltag_family_t* (*create)();
  void (*destroy)(apriltag_family_t*);
};
constexpr FamilyFunctions kFamilies[] = {
    {"tag36h11", "t36h11", tag36h11_create, tag36h11_destroy},
    {"tag25h9", "t25h9", tag25h9_create, tag25h9_destroy},
    {"tag16h5", "t16h5", tag16h5_create, tag16h5_destroy},
};

const FamilyFunctions* FindFamily(std::string_view name) {
  for (const FamilyFunctions& f : kFamilies) {
    if (name == f.name || name == f.kalibr_name) return &f;
  }
  return nullptr;
}

// The options' settings of a detector.
void Configure(const AprilTagLibrary::Options& options, apriltag_detector_t* d) {
  d->quad_decimate = options.quad_decimate;
  d->quad_sigma = options.quad_sigma;
  d->refine_edges = options.refine_edges;
  d->nthreads = options.threads;
  d->decode_sharpening = options.decode_sharpening;
  d->qtp.deglitch = options.deglitch;
  d->qtp.min_white_black_diff = options.min_white_black_diff;
}

struct DetectionsDeleter {
  void operator()(zarray_t* detections) const { apriltag_detections_destroy(detections); }
};

}  // namespace

void AprilTagLibrary::FamilyDeleter::operator()(apriltag_family* family) const { destroy(family); }

void AprilTagLibrary::DetectorDeleter::operator()(apriltag_detector* detector) const {
  apriltag_detector_destroy(detector);
}

// apriltag_detector_destroy frees the decode table of every family in the
// detector's list: a sharer empties its list first.
void AprilTagLibrary::SharedDetectorDeleter::operator()(apriltag_detector* detector) const {
  zarray_clear(detector->tag_families);
  apriltag_detector_destroy(detector);
}

bool AprilTagLibrary::Options::IsValid(std::string* error) const {
  if (!(quad_decimate >= 1) || !(quad_sigma >= 0) || threads < 1 || !(decode_sharpening >= 0) ||
      max_hamming < 0 || max_hamming > 3 || min_white_black_diff < 0 ||
      min_white_black_diff > 255) {
    *error =
        "need quad_decimate >= 1, quad_sigma >= 0, threads >= 1, decode_sharpening >= 0, "
        "max_hamming in 0..3 and min_white_black_diff in 0..255";
    return false;
  }
  return true;
}

bool AprilTagLibrary::FamilySupported(std::string_view family) {
  return FindFamily(family) != nullptr;
}

std::optional<AprilTagLibrary> AprilTagLibrary::Create(std::string_view family,
                                                       const Options& options, std::string* error) {
  const FamilyFunctions* functions = FindFamily(family);
  if (!functions) {
    *error = "unsupported tag family '" + std::string(family) + "' (tag36h11, tag25h9 or tag16h5)";
    return std::nullopt;
  }
  if (!options.IsValid(error)) return std::nullopt;
  AprilTagLibrary library;
  library.family_name_ = functions->name;
  library.options_ = options;
  auto core = std::make_shared<Core>();
  core->family = {functions->create(), FamilyDeleter{functions->destroy}};
  core->detector.reset(apriltag_detector_create());
  // Builds the family's decode table.
  apriltag_detector_add_family_bits(core->detector.get(), core->family.get(), options.max_hamming);
  Configure(options, core->detector.get());
  library.core_ = std::move(core);
  return library;
}

AprilTagLibrary AprilTagLibrary::Share() const {
  AprilTagLibrary library;
  library.family_name_ = family_name_;
  library.options_ = options_;
  library.core_ = core_;
  library.shared_.reset(apriltag_detector_create());
  // The family has its table already: only added to the detector's list.
  apriltag_detector_add_family_bits(library.shared_.get(), core_->family.get(),
                                    options_.max_hamming);
  Configure(options_, library.shared_.get());
  return library;
}

AprilTagLibrary::AprilTagLibrary(AprilTagLibrary&&) noexcept = default;
// Not defaulted: the old shared detector goes before the old core.
AprilTagLibrary& AprilTagLibrary::operator=(AprilTagLibrary&& other) noexcept {
  if (this == &other) return *this;
  shared_.reset();
  core_ = std::move(other.core_);
  shared_ = std::move(other.shared_);
  family_name_ = std::move(other.family_name_);
  options_ = other.options_;
  return *this;
}
AprilTagLibrary::~AprilTagLibrary() = default;

int AprilTagLibrary::family_codes() const { return static_cast<int>(core_->family->ncodes); }

int AprilTagLibrary::family_border_bits() const { return core_->family->width_at_border; }

std::vector<LibraryTag> AprilTagLibrary::Detect(const cv::Mat& gray) const {
  return Detect(gray, options_.quad_decimate, options_.refine_edges, options_.min_white_black_diff);
}

std::vector<LibraryTag> AprilTagLibrary::Detect(const cv::Mat& gray, float quad_decimate,
                                                bool refine_edges, int min_white_black_diff) const {
  std::vector<LibraryTag> tags;
  if (gray.empty() || gray.type() != CV_8UC1) return tags;
  apriltag_detector_t* detector = this->detector();
  detector->quad_decimate = quad_decimate;
  detector->refine_edges = refine_edges;
  detector->qtp.min_white_black_diff = min_white_black_diff;
  // The library's cluster pools (do_gradient_clusters: 2048 entries per
  // 5120 quad pixels, rounded down) have no room in an image of fewer quad
  // pixels, and it writes past them: such images are searched with their
  // last row and column repeated to 80 x 80 quad pixels (coordinates kept).
  const double d = std::max(1.0f, quad_decimate);
  const int least = static_cast<int>(std::ceil(80 * d));
  cv::Mat padded;
  const cv::Mat* in = &gray;
  if (gray.cols * gray.rows < 6000 * d * d) {
    cv::copyMakeBorder(gray, padded, 0, std::max(0, least - gray.rows), 0,
                       std::max(0, least - gray.cols), cv::BORDER_REPLICATE);
    in = &padded;
  }
  // The library only reads the pixels; rows may be padded (step).
  image_u8_t image{in->cols, in->rows, static_cast<int32_t>(in->step[0]),
                   const_cast<uint8_t*>(in->ptr<uint8_t>())};
  const std::unique_ptr<zarray_t, DetectionsDeleter> detections(
      apriltag_detector_detect(detector, &image));
  tags.reserve(zarray_size(detections.get()));
  for (int i = 0; i < zarray_size(detections.get()); ++i) {
    apriltag_detection_t* d = nullptr;
    zarray_get(detections.get(), i, &d);
    LibraryTag& tag = tags.emplace_back();
    tag.id = d->id;
    tag.hamming = d->hamming;
    tag.decision_margin = d->decision_margin;
    for (int m = 0; m < 4; ++m) tag.corners_px[m] = Eigen::Vector2d(d->p[m][0], d->p[m][1]);
    tag.centre_px = Eigen::Vector2d(d->c[0], d->c[1]);
  }
  return tags;
}

}  // namespace corral
