// Colour-collar and goal-marker detection in omnidirectional images
// (paper Section 6: robots wear coloured collars, the goal is marked by a
// colour): hue/saturation segmentation, connected components, rejection by
// size, shape and elevation, and for each robot one bearing to its vertical
// axis at mid-band height with a range from the band's known height.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core/mat.hpp>

#include "corral/perception/camera_model.h"
#include "corral/perception/detection.h"

namespace corral {

// A reference colour, 8 bits per channel, RGB order (images are BGR).
struct RgbColour {
  int r = 0, g = 0, b = 0;  // [0, 255]
};

// An HSV box: hue in degrees [0, 360) (h_min > h_max wraps through 0),
// saturation and value in [0, 1] (value = max(R, G, B) / 255). Same fields
// and meaning as the team file's HsvRange.
struct HsvBounds {
  double h_min = 0, h_max = 360;
  double s_min = 0, s_max = 1;
  double v_min = 0, v_max = 1;

  bool Contains(double h, double s, double v) const;
  // Contains' hue test alone (a range through 360 when h_min > h_max).
  bool ContainsHue(double h) const;
  // Hue in [0, 360], h_min != h_max unless the box is all hues (0, 360),
  // 0 <= s_min <= s_max <= 1, same for v; else says why.
  bool IsValid(std::string* error) const;
  // The hue half-way through the range, going up from h_min [deg].
  double HueCentre() const;
};

// Hue [deg, 0..360), saturation and value [0, 1] of an RGB colour
// (the HSV hexcone, as cv::cvtColor with COLOR_BGR2HSV_FULL before quantizing).
Eigen::Vector3d RgbToHsv(const RgbColour& rgb);

// One robot's collar: a band of the body's side surface, seen from outside.
struct CollarSpec {
  int robot_id = 0;
  // The colour: a reference (its range then follows from the detector's
  // tolerances) and/or an explicit range (learned, LearnColour), which wins.
  std::optional<RgbColour> rgb;
  std::optional<HsvBounds> hsv;
  double z0 = 0.15;           // band bottom above the floor [m]
  double z1 = 0.22;           // band top above the floor [m]
  double body_radius = 0.09;  // of the body at the band [m]; the band lies on this surface
  double MidHeight() const { return (z0 + z1) / 2; }
};

// The goal marker: a disc of colour painted on the floor (z = 0).
struct GoalSpec {
  std::optional<RgbColour> rgb;
  std::optional<HsvBounds> hsv;
  double radius = 0.15;  // [m]
};

// Counts of one Detect call, for tuning and for reports.
struct CollarDetectorSummary {
  int candidate_pixels = 0;  // pixels inside some colour range and the elevation mask
  int blobs = 0;             // connected components of at least min_pixels
  int merged = 0;            // fragments merged into a larger blob of the same colour
  int rejected_elevation = 0;
  int rejected_size = 0;
  int rejected_shape = 0;
  int other_band = 0;  // blobs another band of the same colour explains as well or better
  int duplicates = 0;  // weaker blobs of an id already detected
  int collars = 0;
  int goals = 0;
  // With tracking: false when only the windows were searched; windows, how
  // many a tracked search tried (whether or not the frame was then searched
  // whole). The counts above are of the search that gave the detections.
  bool whole_search = true;
  int windows = 0;
  std::string BriefReport() const;
};

// Detects the collars of the given robots and (optionally) the goal in the
// images of one camera. Construction precomputes each pixel's bearing and
// solid angle and, per spec, the band's predicted appearance against range, so
// a detector is made once per camera and reused for every frame.
//
// Frames: bearings in the camera frame; robot_from_camera is T_BS, the robot
// frame has z up and its origin on the floor, so the camera centre is
// robot_from_camera.translation().z() above the floor. All robots stand on
// the same floor.
//
// Per blob of one colour: its solid-angle-weighted mean bearing m is compared
// with the mean bearing of the band's visible surface predicted for a
// cylinder of body_radius at axis range R (same weighting); solving for R
// gives the range, and the returned bearing points at the robot's axis at
// mid-band height at m's azimuth (what the renderer annotates and the
// estimator models). For the goal the disc replaces the band and the bearing
// points at the disc's centre on the floor. Two robots of one colour are told
// apart by their bands: a band's angular height over its depression grows
// with (z1 - z0) / (camera height - mid-band height), so bands whose ratios
// differ by more than the shape tolerances are distinguishable at any range.
// Robots whose colour and band both match are one robot to the detector (the
// team file warns of them).
class CollarDetector {
 public:
  struct Options {
    // Colour ranges derived from a reference RGB: hue within +-hue_tolerance
    // of the reference's [deg], saturation at least
    // max(min_saturation, saturation_fraction * the reference's), value at
    // least min_value (value is only loosely bounded: exposure changes it).
    double hue_tolerance = 12.0;
    double saturation_fraction = 0.75;
    double min_saturation = 0.3;
    double min_value = 0.06;
    // A pixel inside several ranges goes to the one whose centre hue is nearest.
    // Colours are classified after a (2 smoothing_px + 1)^2 box filter: sensor
    // noise would otherwise lift unsaturated surfaces (a beige object next to
    // a yellow collar) into the ranges as speckle [px]; 0 = none.
    int smoothing_px = 1;
    // Ranges of the horizontal distance camera centre -> robot axis (collars)
    // or disc centre (goal) [m] where detections are accepted.
    double min_range = 0.3;
    double max_range = 5.0;
    // Connected components smaller than this are ignored [px].
    int min_pixels = 8;
    // Accepted ratios of a blob's solid angle to the unoccluded band's (or
    // disc's) predicted at the blob's range: occlusion lowers it, a blob
    // merged with a look-alike raises it.
    double min_area_ratio = 0.2;
    double max_area_ratio = 1.7;
    // Accepted ratios of the blob's angular spread across the band (elevation
    // standard deviation) to the predicted one, after adding the spread of a
    // pixel and of a blur of blur_allowance_px (both widen thin far bands).
    // Clean renders give 1.00 +- 0.03; a box or wall of the colour, taller
    // than the band, gives more.
    double min_height_ratio = 0.5;
    double max_height_ratio = 1.5;
    double blur_allowance_px = 1.0;
    // The tangential spread may exceed the predicted one by at most this factor.
    double max_width_ratio = 2.0;
    // Same-colour fragments whose mean bearings lie within this multiple of the
    // predicted band's angular half-width are merged (an occluder splits a band).
    double merge_width_factor = 1.5;
    // Robots may share a colour and differ in band. A blob of a shared
    // colour goes to the band whose predicted angular height (widened by a
    // pixel's quantization, not by blur_allowance_px) it matches best, when
    // that one's |log| of the ratio is smaller than every other band's by
    // band_margin; else to none (an ambiguous blob names nobody).
    double band_margin = 0.2;
    // Standard deviation of the blob centre's image position [px]: the bearing
    // covariance and, propagated through the band's height, range_sigma.
    double centre_sigma_px = 0.5;

    // Tracking (off: every frame is searched whole). After a frame with
    // detections, the next searches only a window around each target
    // detected: the image rectangle of its blob and the fragments merged into
    // it, grown by margin_deg of motion in pixels of the blob's angular size,
    // in that target's colour alone. A window's blob is then the one a whole search
    // finds, pixel for pixel, unless it runs out of the window: when a blob of
    // the colour meets a window's edge (inside the mask), or a tracked target
    // is not found in its window, the frame is searched whole at once. A
    // frame after which nothing is tracked, and every full_scan_interval-th
    // frame, are searched whole, so a target appearing away from the tracked
    // ones is found within full_scan_interval frames; a look-alike outside
    // every window is not compared with a tracked target until then. Detect
    // then depends on the frames before: give each detector the frames of
    // one camera in order, or call ResetTracking between unrelated images.
    struct Tracking {
      bool enabled = false;
      int full_scan_interval = 10;  // [frames], 1: every frame whole
      double margin_deg = 4;        // [deg]
    };
    Tracking tracking;

    bool IsValid(std::string* error) const;
  };

  // nullopt with the reason when the camera (size, parameters), the mount
  // (camera above every band top, rigid), the specs (finite, z0 < z1, radius
  // > 0, a colour that is saturated enough, unique robot ids) or the options
  // are invalid.
  static std::optional<CollarDetector> Create(const Camera& camera,
                                              const Eigen::Isometry3d& robot_from_camera,
                                              std::vector<CollarSpec> collars,
                                              std::optional<GoalSpec> goal, const Options& options,
                                              std::string* error);

  ~CollarDetector();
  CollarDetector(CollarDetector&&) noexcept;
  CollarDetector& operator=(CollarDetector&&) noexcept;

  // Detections in a BGR image (CV_8UC3, the camera's size): at most one
  // kCollar per robot id (target = robot id) and one kGoal (target 0), each
  // with one pixel (the projection of its bearing), its unit bearing in the
  // camera frame, a rank-2 bearing covariance [rad^2], range and
  // range_sigma [m], quality = the blob's pixel count. false with the reason
  // on an empty, grey (one channel, or B = G = R at every pixel), wrongly
  // typed or wrongly sized image, or a null `detections`. Detect changes the
  // detector (scratch buffers and, with tracking, the tracked targets): one
  // detector serves one thread's frames in order.
  bool Detect(const cv::Mat& bgr, std::vector<Detection>* detections, std::string* error,
              CollarDetectorSummary* summary = nullptr);
  // Forgets the tracked targets: the next frame is searched whole.
  void ResetTracking();

  // The HSV box used for each collar (spec order) and for the goal (last,
  // when there is one).
  std::vector<HsvBounds> Ranges() const;
  // Whether the two share the rays of the pixels they search: detectors
  // alive with the same camera, levelling and union of the elevations their
  // targets can appear at (a rendered team's robots) build them once.
  bool SharesPixelsWith(const CollarDetector& other) const;

 private:
  struct Impl;
  explicit CollarDetector(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// `--learn-colour`: an HSV box for the dominant saturated colour of the
// labelled pixels of a BGR image.
struct LearnColourOptions {
  double min_saturation = 0.25;  // pixels below are ignored (body, floor, grey)
  double min_value = 0.06;
  // The box spans these percentiles of the kept pixels' hue (about their
  // circular mean) and saturation, widened by the margins.
  double low_percentile = 2.0;
  double high_percentile = 98.0;
  double hue_margin = 4.0;           // [deg]
  double saturation_margin = 0.08;   // subtracted from the low saturation percentile
  double saturation_fraction = 0.7;  // s_min at least this * the median saturation
  double value_low_fraction = 0.35;  // v_min = this * the low value percentile (exposure)
  // Pixels whose hue lies further than this from the dominant hue are
  // outliers (another colour in the region) [deg].
  double hue_window = 30.0;
  int min_pixels = 10;  // fewer kept pixels: an error
};

// From the pixels of `region` (clipped to the image) or of a CV_8UC1 mask of
// the image's size (non-zero = labelled). nullopt with the reason when the
// image is not CV_8UC3, the region is empty or too few saturated pixels remain.
std::optional<HsvBounds> LearnColour(const cv::Mat& bgr, const cv::Rect& region,
                                     const LearnColourOptions& options, std::string* error);
std::optional<HsvBounds> LearnColour(const cv::Mat& bgr, const cv::Mat& mask,
                                     const LearnColourOptions& options, std::string* error);

}  // namespace corral
