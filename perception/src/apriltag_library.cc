// The AprilTag 3 library's detector and families behind a move-only owner.
#include "corral/perception/apriltag_library.h"

#include <apriltag/apriltag.h>
#include <apriltag/common/zarray.h>
#include <apriltag/tag16h5.h>
#include <apriltag/tag25h9.h>
#include <apriltag/tag36h11.h>

#include <Eigen/LU>
#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <string>
#include <vector>

#include "shared_tables.h"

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

struct FamilyDeleter {
  void (*destroy)(apriltag_family_t*);
  void operator()(apriltag_family_t* family) const { destroy(family); }
};

struct DetectorDeleter {
  void operator()(apriltag_detector_t* detector) const { apriltag_detector_destroy(detector); }
};

// Moves each edge of a tag found in the image dilated by a 3 x 3 cross back
// out by the dilation's reach across it, max(|n_x|, |n_y|) [pixel], and
// intersects the moved edges into its corners; the centre is the diagonals'
// intersection (the homography's image of the tag centre).
void Undilate(LibraryTag* tag) {
  const std::array<Eigen::Vector2d, 4> p = tag->corners_px;
  const Eigen::Vector2d inside = (p[0] + p[1] + p[2] + p[3]) / 4;
  // Edge e from corner e to corner e + 1 as n . x = k, n its outward normal.
  std::array<Eigen::Vector2d, 4> n;
  std::array<double, 4> k;
  for (int e = 0; e < 4; ++e) {
    const Eigen::Vector2d along = (p[(e + 1) % 4] - p[e]).normalized();
    n[e] = Eigen::Vector2d(along.y(), -along.x());
    if (n[e].dot(p[e] - inside) < 0) n[e] = -n[e];
    k[e] = n[e].dot(p[e]) + std::max(std::abs(n[e].x()), std::abs(n[e].y()));
  }
  for (int m = 0; m < 4; ++m) {
    const int a = (m + 3) % 4, b = m;  // the edges that meet at corner m
    Eigen::Matrix2d lines;
    lines << n[a].transpose(), n[b].transpose();
    if (std::abs(lines.determinant()) < 1e-9) return;  // degenerate: kept as found
    tag->corners_px[m] = lines.inverse() * Eigen::Vector2d(k[a], k[b]);
  }
  // Diagonals 0-2 and 1-3: p0 + s (p2 - p0) = p1 + t (p3 - p1).
  const std::array<Eigen::Vector2d, 4>& c = tag->corners_px;
  Eigen::Matrix2d diagonals;
  diagonals << c[2] - c[0], c[1] - c[3];
  if (std::abs(diagonals.determinant()) < 1e-9) return;
  const Eigen::Vector2d st = diagonals.inverse() * (c[1] - c[0]);
  tag->centre_px = c[0] + st.x() * (c[2] - c[0]);
}

}  // namespace

// Members in the order they are needed: the detector, destroyed first,
// reads the family it decodes (`widened` when the border is wider than the
// library's, whose codes are the library family's) until then.
struct AprilTagLibrary::Core {
  std::unique_ptr<apriltag_family_t, FamilyDeleter> family;
  std::vector<uint32_t> bit_x, bit_y;  // the widened layout's
  std::string name;                    // the widened family's name (its char*)
  std::optional<apriltag_family_t> widened;
  std::unique_ptr<apriltag_detector_t, DetectorDeleter> detector;

  apriltag_family_t* decoded() const {
    return widened ? const_cast<apriltag_family_t*>(&*widened) : family.get();
  }
};

// apriltag_detector_destroy frees the decode table of every family in the
// detector's list: a sharer empties its list first.
void AprilTagLibrary::SharedDetectorDeleter::operator()(apriltag_detector* detector) const {
  zarray_clear(detector->tag_families);
  apriltag_detector_destroy(detector);
}

bool AprilTagLibrary::Options::IsValid(std::string* error) const {
  if (!(quad_decimate >= 1) || !(quad_sigma >= 0) || threads < 1 || !(decode_sharpening >= 0) ||
      max_hamming < 0 || max_hamming > 3 || min_white_black_diff < 0 ||
      min_white_black_diff > 255 || border_bits < 1 || border_bits > 2) {
    *error =
        "need quad_decimate >= 1, quad_sigma >= 0, threads >= 1, decode_sharpening >= 0, "
        "max_hamming in 0..3, min_white_black_diff in 0..255 and border_bits 1 (the AprilTag "
        "layout) or 2 (Kalibr's)";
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
  // A family's decode table is built once per process and shared by every
  // library alive that decodes it the same way (border, bits corrected).
  static internal::SharedTables<Core> shared;
  internal::TableKey key;
  key.Add(static_cast<int>(functions - kFamilies))
      .Add(options.max_hamming)
      .Add(options.border_bits);
  bool built = false;
  AprilTagLibrary library;
  library.family_name_ = functions->name;
  library.options_ = options;
  library.core_ = shared.Get(key, [&] {
    built = true;
    auto core = std::make_shared<Core>();
    core->family = {functions->create(), FamilyDeleter{functions->destroy}};
    if (options.border_bits > 1) {
      // The same codes one black bit wider each side per extra border bit.
      const apriltag_family_t& f = *core->family;
      const uint32_t extra = static_cast<uint32_t>(options.border_bits - 1);
      for (uint32_t i = 0; i < f.nbits; ++i) {
        core->bit_x.push_back(f.bit_x[i] + extra);
        core->bit_y.push_back(f.bit_y[i] + extra);
      }
      core->name = std::string(f.name) + "_border" + std::to_string(options.border_bits);
      apriltag_family_t widened = f;
      widened.width_at_border = f.width_at_border + 2 * static_cast<int>(extra);
      widened.total_width = f.total_width + 2 * static_cast<int>(extra);
      widened.bit_x = core->bit_x.data();
      widened.bit_y = core->bit_y.data();
      widened.name = core->name.data();
      widened.impl = nullptr;
      core->widened = widened;
    }
    core->detector.reset(apriltag_detector_create());
    // Builds the family's decode table.
    apriltag_detector_add_family_bits(core->detector.get(), core->decoded(), options.max_hamming);
    Configure(options, core->detector.get());
    return std::shared_ptr<const Core>(std::move(core));
  });
  // The core's own detector is its builder's; the others get their own.
  if (!built) library.AddSharedDetector();
  return library;
}

void AprilTagLibrary::AddSharedDetector() {
  shared_.reset(apriltag_detector_create());
  // The family has its table already: only added to the detector's list.
  apriltag_detector_add_family_bits(shared_.get(), core_->decoded(), options_.max_hamming);
  Configure(options_, shared_.get());
}

AprilTagLibrary AprilTagLibrary::Share() const {
  AprilTagLibrary library;
  library.family_name_ = family_name_;
  library.options_ = options_;
  library.core_ = core_;
  library.AddSharedDetector();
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

int AprilTagLibrary::family_border_bits() const { return core_->decoded()->width_at_border; }

apriltag_detector* AprilTagLibrary::detector() {
  return shared_ ? shared_.get() : core_->detector.get();
}

std::vector<LibraryTag> AprilTagLibrary::Detect(const cv::Mat& gray) {
  return Detect(gray, options_.quad_decimate, options_.refine_edges, options_.min_white_black_diff);
}

std::vector<LibraryTag> AprilTagLibrary::Detect(const cv::Mat& gray, float quad_decimate,
                                                bool refine_edges, int min_white_black_diff) {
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
  cv::Mat parted, padded;
  const cv::Mat* in = &gray;
  if (options_.part_squares) {
    cv::dilate(gray, parted, cv::getStructuringElement(cv::MORPH_CROSS, cv::Size(3, 3)));
    in = &parted;
  }
  if (gray.cols * gray.rows < 6000 * d * d) {
    cv::copyMakeBorder(*in, padded, 0, std::max(0, least - gray.rows), 0,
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
    if (options_.part_squares) Undilate(&tag);
  }
  return tags;
}

}  // namespace corral
