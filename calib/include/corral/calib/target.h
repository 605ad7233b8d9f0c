// Calibration targets: Kalibr's target YAML (checkerboard, aprilgrid) and
// the detection of their corners in an image.
#pragma once

#include <Eigen/Core>
#include <array>
#include <filesystem>
#include <functional>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

namespace corral {

struct CalibrationTarget {
  enum class Type { kCheckerboard, kAprilgrid };
  Type type = Type::kCheckerboard;
  // Checkerboard: inner corners along x (targetCols) and y (targetRows) and
  // their spacing [m]. Aprilgrid: tags along x (tagCols) and y (tagRows).
  int cols = 0;
  int rows = 0;
  double col_spacing = 0;  // [m]
  double row_spacing = 0;  // [m]
  double tag_size = 0;     // aprilgrid: tag edge [m]
  double tag_spacing = 0;  // aprilgrid: gap between tags / tag_size
  // Aprilgrid: Kalibr's tagFamily, one of t36h11, t25h9, t16h5.
  std::string tag_family = "t36h11";
  // Aprilgrid: the width of the tags' black border [bits] (Kalibr's
  // blackTagBorder): 2 as Kalibr prints its grids, whose gap squares the
  // detector then parts from the tags (AprilTagLibrary::Options::
  // part_squares); 1 for the AprilTag 3 library's layout
  // (AprilTagLibrary::Options::border_bits).
  int tag_border_bits = 2;

  // The target's corners in the target frame (z = 0) [m].
  // Checkerboard: the inner corners, x fastest: the order of
  // cv::findChessboardCorners with pattern size (cols, rows).
  // Aprilgrid: Kalibr's GridCalibrationTargetAprilgrid order, 2 cols corners
  // per corner row, x fastest. Tag k sits in row k / cols, column k % cols,
  // tag 0 at the origin, x to the right and y up the printed sheet; its
  // corners are Points()[(2 row + i) * 2 cols + 2 col + j] =
  // (col p + j s, row p + i s) with s = tag_size, p = s (1 + tag_spacing)
  // and i, j in {0, 1}.
  std::vector<Eigen::Vector3d> Points() const;

  bool operator==(const CalibrationTarget&) const = default;
};

// Reads a Kalibr target YAML (target_type checkerboard: targetCols,
// targetRows, rowSpacingMeters, colSpacingMeters; aprilgrid: tagCols,
// tagRows, tagSize, tagSpacing, optional tagFamily, default t36h11, and
// optional blackTagBorder 1 or 2, default 2: without it the grid is read as
// Kalibr prints and reads it). False with "FILE: FIELD: REASON".
bool LoadTarget(const std::filesystem::path& path, CalibrationTarget* target, std::string* error);

// The target as Kalibr target YAML, which LoadTarget reads back unchanged.
std::string TargetYaml(const CalibrationTarget& target);

// The target's corners found in a grayscale image [pixel], in Points()
// order: cv::findChessboardCorners (adaptive threshold, normalized image)
// refined by cv::cornerSubPix, per corner (half-window a third of the
// distance to its nearest neighbour, 2..11 px). Nothing when the whole board is not found.
// Checkerboards only.
std::optional<std::vector<Eigen::Vector2d>> DetectCheckerboard(const cv::Mat& gray,
                                                               const CalibrationTarget& target);

// The target corners seen in one image: corners_px[i] [pixel] is the image of
// points_in_target[i] = target.Points()[point_indices[i]] [m].
struct TargetCorners {
  std::vector<int> point_indices;
  std::vector<Eigen::Vector2d> corners_px;
  std::vector<Eigen::Vector3d> points_in_target;
};

// One tag as the AprilTag library reports it.
struct AprilTag {
  int id = 0;
  int hamming = 0;             // bits corrected
  double decision_margin = 0;  // decoding confidence [grey levels]
  // [pixel], the library's apriltag_detection_t::p order: counter-clockwise
  // from the bottom-left corner of the upright tag (bottom-left,
  // bottom-right, top-right, top-left).
  std::array<Eigen::Vector2d, 4> corners_px;
};

// Finds an aprilgrid's tag corners with the AprilTag 3 library detector.
// Move-only: it owns the library's detector and tag family.
class AprilgridDetector {
 public:
  struct Options {
    // Tags decoded with less confidence are dropped [grey levels]; the
    // synthetic grids of the tests decode with about 230.
    double min_decision_margin = 40;
    int min_tags = 4;          // a view needs this many tags of the grid
    float quad_decimate = 1;   // the library's quad_decimate (1: full resolution)
    bool refine_edges = true;  // the library's refine_edges
    int threads = 1;           // the library's nthreads
    // The library's qtp.deglitch (a 3x3 closing of the thresholded image):
    // keeps Kalibr's black squares in the gaps, which touch the tag corners
    // diagonally, from merging with the tag borders into one non-quad blob.
    // Without it a tilted grid loses most of its tags.
    bool deglitch = true;
    bool subpixel = true;  // refine the corners with cv::cornerSubPix
    // A refined corner that moved farther than this from the detector's is
    // dropped (Kalibr's maxSubpixDisplacement2 = 1.5 px^2) [pixel].
    double max_subpixel_displacement = 1.2247;

    bool IsValid(std::string* error) const;
  };

  // Nothing, with the reason in *error, when the target is not an aprilgrid
  // of a supported family or the options are invalid.
  static std::optional<AprilgridDetector> Create(const CalibrationTarget& target,
                                                 const Options& options, std::string* error);
  AprilgridDetector(AprilgridDetector&&) noexcept;
  AprilgridDetector& operator=(AprilgridDetector&&) noexcept;
  ~AprilgridDetector();

  // Every tag of the family the library finds in the 8-bit grayscale image,
  // unfiltered and unrefined, in the library's order. Detecting changes the
  // library's detector (AprilTagLibrary::Detect): one detector serves one
  // thread at a time.
  std::vector<AprilTag> DetectTags(const cv::Mat& gray);

  // The grid's corners in the 8-bit grayscale image, sorted by point index:
  // tags with hamming 0, decision margin at least min_decision_margin and an
  // id below cols * rows, mapped to Points() as documented there (the
  // library's corner m of tag k is Points()[index of (i, j)] with
  // (i, j) = (0, 0), (0, 1), (1, 1), (1, 0) for m = 0..3, as in Kalibr), and
  // refined by cv::cornerSubPix (half-window 2..5 px, below one tag bit);
  // a corner the refinement moves farther than max_subpixel_displacement is
  // dropped. An id seen twice drops both tags. Nothing when fewer than
  // min_tags tags remain.
  std::optional<TargetCorners> Detect(const cv::Mat& gray);

 private:
  struct Impl;
  AprilgridDetector(const CalibrationTarget& target, const Options& options,
                    std::unique_ptr<Impl> impl);
  CalibrationTarget target_;
  Options options_;
  std::unique_ptr<Impl> impl_;
};

// Finds either kind of target in an 8-bit grayscale image: every corner of a
// checkerboard (DetectCheckerboard, point_indices 0..n-1) or the AprilGrid
// corners its tags give (AprilgridDetector with default options).
class TargetDetector {
 public:
  // Nothing, with the reason in *error, when an AprilGrid's detector cannot
  // be made (an unsupported family).
  static std::optional<TargetDetector> Create(const CalibrationTarget& target, std::string* error);

  const CalibrationTarget& target() const { return target_; }
  // Nothing when the target is not found. Changes an AprilGrid's detector
  // (AprilgridDetector::Detect).
  std::optional<TargetCorners> Detect(const cv::Mat& gray);

 private:
  TargetDetector(CalibrationTarget target, std::optional<AprilgridDetector> aprilgrid)
      : target_(std::move(target)), aprilgrid_(std::move(aprilgrid)) {}
  CalibrationTarget target_;
  std::optional<AprilgridDetector> aprilgrid_;
};

// One image file of DetectInImages: whether it could be read, its size and
// the target's corners in it.
struct ImageTarget {
  bool read = false;                     // false: missing, unreadable or not an image
  int width = 0;                         // [pixel]
  int height = 0;                        // [pixel]
  std::optional<TargetCorners> corners;  // nothing when the target is not found
};

// Reads every image as 8-bit grayscale (cv::imread) and finds the target in
// it (TargetDetector::Detect) on `threads` threads (1 when below 1), each
// with a detector of its own: the results, in the files' order, are the same
// for any number of threads. done(k, image) is called for k = 0, 1, ... in
// that order, one call at a time, each as soon as image k and those before
// it are done (from whichever thread finished last); when it returns false no
// further image is started or reported, and the results after k are left
// empty (read false).
// Nothing, with the reason in *error, when the target's detector cannot be
// made (TargetDetector::Create).
std::optional<std::vector<ImageTarget>> DetectInImages(
    const CalibrationTarget& target, const std::vector<std::filesystem::path>& images, int threads,
    const std::function<bool(size_t, const ImageTarget&)>& done, std::string* error);

}  // namespace corral
