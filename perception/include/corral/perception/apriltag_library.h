// A move-only owner of the AprilTag 3 library's detector and tag family
// (apriltag_detector_create/destroy, tagXXX_create/destroy), shared by the
// omnidirectional tag detector and calib's aprilgrid detector.
#pragma once

#include <Eigen/Core>
#include <array>
#include <memory>
#include <opencv2/core/mat.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

// The library's types, declared here so that its headers stay private.
struct apriltag_detector;
struct apriltag_family;

namespace corral {

// One tag as apriltag_detector_detect reports it.
struct LibraryTag {
  int id = 0;
  int hamming = 0;             // bits corrected
  double decision_margin = 0;  // decoding confidence [grey levels]
  // apriltag_detection_t::p [pixel], in the library's convention: the
  // centre of pixel (u, v) at (u + 0.5, v + 0.5). Counter-clockwise from the
  // bottom-left corner of the upright tag.
  std::array<Eigen::Vector2d, 4> corners_px;
  Eigen::Vector2d centre_px = Eigen::Vector2d::Zero();  // apriltag_detection_t::c, same convention
};

class AprilTagLibrary {
 public:
  // The library's apriltag_detector_t fields of the same names.
  struct Options {
    float quad_decimate = 1;  // 1: quads found at full resolution
    float quad_sigma = 0;     // Gaussian blur before quad detection [pixel]
    bool refine_edges = true;
    int threads = 1;  // nthreads
    double decode_sharpening = 0.25;
    // qtp.deglitch: a 3x3 closing of the thresholded image, for targets
    // whose squares touch the tag corners (Kalibr's aprilgrid).
    bool deglitch = false;
    // qtp.min_white_black_diff: pixels whose 12 x 12 quad-pixel neighbourhood
    // (3 x 3 of the threshold's 4 x 4 tiles) spans fewer grey levels than
    // this are left out of quad finding [grey levels]; 0..255.
    int min_white_black_diff = 5;
    // bits_corrected of apriltag_detector_add_family_bits: codes up to this
    // far from a family code decode; 0..3 (more costs much memory).
    int max_hamming = 2;
    // Width of the tags' black border [bits]: 1, the layout of the
    // library's family (apriltag_to_image); 2, Kalibr's, whose aprilgrid
    // prints the same codes inside a border one bit wider on each side
    // (Kalibr's blackTagBorder). The library decodes the wider layout
    // through a family that shares its codes with width_at_border and
    // total_width 2 bits larger and every bit_x, bit_y 1 larger (bit
    // coordinates start at the black square's outer corner).
    int border_bits = 1;
    // Kalibr's aprilgrid: its black squares in the gaps touch the tags'
    // corners, and in a real (blurred) image they merge with the tag's black
    // border into one region that is no quad. With this on, quads are found
    // and decoded in the image grey-dilated by a 3 x 3 cross (white grows
    // and black shrinks by max(|n_x|, |n_y|) px across an edge of unit
    // normal n, which parts them), and each edge of a quad is moved back
    // out by that much before the corners are intersected, so the corners
    // are the undilated image's. Costs the tags whose data bits are under
    // about 3 px.
    bool part_squares = false;

    bool IsValid(std::string* error) const;
  };

  // Whether the family is supported: tag36h11, tag25h9 or tag16h5, also
  // spelled as Kalibr does (t36h11, t25h9, t16h5).
  static bool FamilySupported(std::string_view family);

  // Nothing, with the reason in *error, for an unsupported family or
  // invalid options. The family's decode table is shared with every
  // library alive in the process that has the same family, max_hamming and
  // border_bits (as Share() shares it).
  static std::optional<AprilTagLibrary> Create(std::string_view family, const Options& options,
                                               std::string* error);
  AprilTagLibrary(AprilTagLibrary&&) noexcept;
  AprilTagLibrary& operator=(AprilTagLibrary&&) noexcept;
  ~AprilTagLibrary();

  // The library's name of the family, e.g. "tag36h11".
  const std::string& family_name() const { return family_name_; }
  int family_codes() const;        // ids 0..family_codes() - 1
  int family_border_bits() const;  // width_at_border: the black square's edge [bits]
  int border_bits() const { return options_.border_bits; }  // Options::border_bits

  // Every tag of the family the library finds in an 8-bit grayscale image
  // (CV_8UC1, any row step), unfiltered, in the library's order; nothing for
  // an empty image or another type. The library's detector is not
  // reentrant (its settings are written per call, its worker pool and
  // scratch are its own), so Detect changes this object: one object serves
  // one thread at a time; Share() makes another for another thread.
  std::vector<LibraryTag> Detect(const cv::Mat& gray);
  // The same with this image's quad_decimate (1, 1.5 or an integer, the
  // factors the library supports), refine_edges and min_white_black_diff
  // instead of the options'.
  std::vector<LibraryTag> Detect(const cv::Mat& gray, float quad_decimate, bool refine_edges,
                                 int min_white_black_diff);

  // A detector of its own, for another thread, with these options and
  // this one's family, whose decode table (tens of MB and a tenth of a
  // second to build for tag36h11 with 2 bits corrected) it shares: the
  // table is only read while detecting, and lives until the last of them
  // is destroyed.
  AprilTagLibrary Share() const;

  // The library's detector, for callers that run apriltag_detector_detect
  // themselves (benchmarks). Owned by this object; using it changes it.
  apriltag_detector* detector();

 private:
  // Destroys a Share()d detector without the family's decode table.
  struct SharedDetectorDeleter {
    void operator()(apriltag_detector* detector) const;
  };
  // The family (the library's, or its widened layout) and the detector that
  // built its decode table.
  struct Core;
  AprilTagLibrary() = default;
  // shared_: a detector of this object's options on core_'s family.
  void AddSharedDetector();
  std::string family_name_;
  Options options_;
  // Declared before shared_, so destroyed after it.
  std::shared_ptr<const Core> core_;
  std::unique_ptr<apriltag_detector, SharedDetectorDeleter> shared_;  // Share()'s; else null
};

}  // namespace corral
