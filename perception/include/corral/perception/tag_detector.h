// AprilTag detection in omnidirectional (and pinhole) images: the image is
// resampled into virtual perspective views (around the horizon for a
// down-looking camera, over the whole field of view for any other), where
// tags look as the library expects (straight edges), and the tags found there are
// mapped back to original-image pixels and to unit bearings in the camera
// frame with covariance.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <chrono>
#include <cstdint>
#include <memory>
#include <opencv2/core/mat.hpp>
#include <optional>
#include <string>
#include <vector>

#include "corral/perception/apriltag_library.h"
#include "corral/perception/camera_model.h"
#include "corral/perception/detection.h"

namespace corral {

// A view pixel whose bilinear neighbourhood leaves the image: its index in
// the view (row-major), its neighbours' indices in the grey image (-1:
// outside, black) and weights [1/1024].
struct EdgePixel {
  int index = 0;
  std::array<int32_t, 4> neighbour{};
  std::array<int16_t, 4> weight{};
};

// A virtual pinhole view of the camera: view pixel (u, v) (its centre at
// (u, v)) looks along cam_from_view * ((u - cu) / fu, (v - cv) / fv, 1).
struct TagView {
  Eigen::Matrix3d cam_from_view = Eigen::Matrix3d::Identity();  // rotation
  double fu = 0, fv = 0, cu = 0, cv = 0;                        // [pixel]
  int width = 0, height = 0;                                    // [pixel]
  // The library's quad_decimate and refine_edges in this view.
  float quad_decimate = 1;
  bool refine_edges = false;
};

// Finds AprilTags in the images of one camera. Construction precomputes the
// resampling tables of the views, so a detector is made once per camera and
// reused for every frame. Detect changes the detector: it and the library's
// detector keep scratch buffers and, with tracking, the last frame's tags, so
// one detector serves one thread's frames in order.
// The library's settings the detector starts from: full-resolution quads
// without edge refinement and 2 bits corrected (the library's own test
// settings) find every tag of the real photos, the 15 px ones too;
// quad_decimate 2 with refine_edges halves the time but loses small and
// noisy tags.
inline AprilTagLibrary::Options TagLibraryDefaults() {
  AprilTagLibrary::Options o;
  o.refine_edges = false;
  return o;
}

class TagDetector {
 public:
  struct Options {
    // AprilTag family of the tags: tag36h11, tag25h9 or tag16h5 (its black
    // border's width: library.border_bits).
    std::string family = "tag36h11";
    // Tags decoded with less confidence are dropped: the library's decision
    // margin [grey levels], and that margin over the tag's contrast (its
    // white ring minus its black border, measured in the image it was found
    // in) [1], which unlike the margin does not fall with exposure. Rendered
    // tags give 0.45..0.9 (0.3 under a 1.5 px blur), the real photos of
    // apriltag-testdata 0.46..0.9; the margin falls to 5 at an exposure gain
    // of 0.05. A tag whose contrast cannot be measured (its ring leaves the
    // image) is judged by the margin alone.
    double min_decision_margin = 3;
    double min_relative_margin = 0.2;
    // Quad finding leaves out what cannot be a tag's border: pixels whose
    // neighbourhood spans fewer grey levels than this fraction of the
    // frame's spread, its 1st to 99th percentile over what the views see
    // (sampled every 8 view pixels each way), and never fewer than
    // library.min_white_black_diff [1]. That per-frame level is the
    // library's min_white_black_diff for the frame. A tag's contrast is
    // 0.30..0.71 of the spread in every rendered and real test image (the
    // least under heavy noise, which widens the spread, and in the real
    // photos' shadows); the rendered floor's tile texture spans less, and
    // at 0.15 the library does 0.67 of its work on the benchmark's frame.
    // Unlike a fixed level it follows the exposure: at a gain of 0.1 the
    // level falls to the library's own. 0: library.min_white_black_diff
    // alone.
    double relative_white_black_diff = 0.15;

    // Views. rectify = false, or a pinhole camera without distortion, runs
    // the library on the image itself. A pinhole camera with distortion gets
    // one undistorted view with its own intrinsics. Other cameras get the
    // views of `rings`.
    bool rectify = true;
    // A ring of `count` perspective views whose axes point tilt_deg below
    // the plane orthogonal to the optical axis (the horizon of a
    // down-looking camera; below = toward the optical axis) at azimuths 360
    // / count apart, turned by `phase` of that step. Neighbours overlap by
    // horizontal_fov_deg - 360 / count, and a ring overlaps the next one
    // down by the one's lower edge below the other's upper edge (both edges
    // bow toward the horizon between the axes); each overlap should exceed
    // the angular size of the largest tag there. tilt_deg = 90: one view
    // along the optical axis (count 1), for tags straight ahead of a
    // forward-looking fisheye.
    // resolution: the views' focal length relative to the camera's finest
    // angular resolution over each view [1]; 1 keeps every original pixel's
    // detail. max_density caps that focal length [pixel / rad], so a ring
    // whose tags need a fixed density keeps the whole camera's detail on a
    // small image and no more than it needs on a large one.
    // quad_resolution: the views find quads at about this [pixel / rad]: a
    // view's quad_decimate is its focal length over it, rounded down to 1,
    // 1.5, 2, 3 or 4 (the library's factors), and at least
    // library.quad_decimate; 0 keeps library.quad_decimate. A decimated view
    // snaps its quads' edges to the view's gradients (refine_edges), which
    // also halves the corner error of rendered tags; at full resolution
    // that loses thin, steeply seen tags, so those views keep
    // library.refine_edges.
    struct Ring {
      int count = 8;
      double horizontal_fov_deg = 60;  // [deg]
      double vertical_fov_deg = 42;    // [deg]
      double tilt_deg = 15;            // [deg]
      double resolution = 1;           // [1]
      double quad_resolution = 220;    // [pixel / rad]
      double phase = 0;                // [1], of 360 / count
      double max_density = 0;          // [pixel / rad]; 0: none
    };
    // RingsForMount chooses them from the camera's mount: DownLookingRings
    // for a camera looking down at a known height, FieldOfViewRings for any
    // other.
    std::vector<Ring> rings = DefaultRings();
    // The defaults, for a down-looking camera 0.45 m above the floor and
    // 0.15 m tags centred 0.125 m up (the nominal robots and object, docs/design.md, Formats). The
    // library's time goes with the quad image's pixels, so each ring holds
    // only the tags it must, at the resolution they need: a tag d [m] away
    // spans about 0.15 / d rad, its black square from atan(0.25 / d) to
    // atan(0.40 / d) below the horizon. The far ring, 8 views 58 x 28 deg at
    // 12 deg: from the image's edge (2 deg above the horizon) to 24 deg
    // below at its worst azimuth (neighbours overlap by 13 deg), so it holds
    // every tag from 0.95 m on whole, with 1 cm of white around its black
    // square, at 1.05 of the camera's resolution (at 1024 x 768 quads
    // decimated by 1.5, 260 pixel / rad: a tag 3 m away keeps 13 px). The
    // near ring, 7 views 80 x 70 deg at 46 deg, turned half a step: 11..80
    // deg below, so it holds every tag up to 1.1 m, down to one facing the
    // camera from 0.15 m, beside the robot (caging robots see their tags
    // 75 deg below the horizon and 50 deg wide), at 143 pixel / rad, quads
    // too (0.56 of the camera's resolution at 1024 x 768, 0.9 at 640 x 480):
    // a face seen nearly edge-on 0.5 m away, as robots setting out to cage
    // see it, is a sliver a few degrees wide whose quad is lost at 119-127
    // pixel / rad and decimated quads (tested by
    // Pipeline.EveryRobotSeesATagWhereTheSampleStarts). At 640 x 480 no view
    // is decimated. Tested by geometry in
    // TagDetectorTest.DefaultRingsHoldEveryTagWhole.
    static std::vector<Ring> DefaultRings();
    // DefaultRings for a down-looking camera `height` [m] above the floor
    // (> 0.2 m, the tags' top): each view's upper and lower edge, t degrees
    // below the horizon for the default camera, moves to t' with tan t' =
    // tan t (height - 0.125) / (0.45 - 0.125), the angle at which the
    // default camera's tag centre seen at t appears from this height; the
    // views' axes sit midway. Azimuths, widths and densities are kept.
    // DefaultRings() itself at 0.45 m.
    static std::vector<Ring> DownLookingRings(double height);
    // Rings that cover the camera's whole valid field of view in any
    // direction: a view along the optical axis (70 x 70 deg) and rings of
    // 60 x 60 deg views around it out to the widest ray the camera sees
    // (MaxRayAngle), placed so that every tag up to kFieldOfViewTagDeg
    // across whose centre the camera sees lies whole in one view, at the
    // camera's full resolution and without decimated quads. Each ring is
    // the one of fewest views per degree of field of view gained whose
    // every direction at the polar angles it adds keeps kFieldOfViewTagDeg
    // / 2 from its views' edges (checked at 1 deg steps of azimuth and 0.5
    // deg of polar angle). Precondition: ParamsValid(camera.model).
    static constexpr double kFieldOfViewTagDeg = 20;  // [deg]
    static std::vector<Ring> FieldOfViewRings(const Camera& camera);

    // The library's settings: TagLibraryDefaults() unless changed.
    AprilTagLibrary::Options library = TagLibraryDefaults();
    // Threads that search the views in a whole search, each view on one of
    // them with a library detector of its own (library.threads splits one
    // view's search instead, which costs more than it saves on views this
    // small); tracking's windows are searched on the calling thread. The
    // tags do not depend on it; 1: the calling thread alone.
    int view_threads = 1;

    // Refine the corners with cv::cornerSubPix in the original image (at
    // most 2..4 px half-window, below one tag bit); a corner that moves
    // farther than max_refine_px keeps the library's position.
    bool refine_corners = false;
    double max_refine_px = 1.0;  // [pixel]

    // Standard deviation of a corner in the image it was found in (the view,
    // or the original image when refined or detected directly) [pixel],
    // propagated to the bearing covariance, to which the camera's
    // calibration adds its own (DetectionBearingCovariance).
    double pixel_sigma = 0.5;

    // Tracking (views only; off: every frame is searched whole). After a
    // frame with tags, the next searches only windows of the views around
    // them: each tag's corners in a view, dilated by margin_deg of motion
    // and margin_tag of the tag's size, widened to the library's tile grid
    // (4 cells of the view's quad decimation) so that a tag in a window is
    // found with exactly the corners a full search gives. A tag is searched
    // in the view whose axis lies nearest it, and in its other views only
    // when that one misses it or finds it near a tie between two views, so
    // that it is reported from the view a full search reports it from. A
    // tracked tag not found again stays tracked, where it was last seen
    // with margin_deg grown by one margin_deg per frame missed, for up to
    // keep_lost frames (a tag that flickers is not lost), then is dropped;
    // when one is dropped the frame is searched whole at once (a tag that
    // jumped is found keep_lost + 1 frames later, or at the next periodic
    // whole search). A frame after which nothing is tracked, and every
    // full_scan_interval-th frame, are searched whole, so a tag entering
    // where none was tracked is found within full_scan_interval frames
    // whatever keep_lost is. Detect then depends on the frames
    // before: give each detector the frames of one camera in order, or call
    // ResetTracking between unrelated images. whole_search = false: a frame
    // is never searched whole here, only in the windows (none when nothing
    // is tracked), and the tags a search elsewhere finds join tracking
    // through Track (AsyncTagDetector searches whole on a thread of its own).
    struct Tracking {
      bool enabled = false;
      bool whole_search = true;
      int full_scan_interval = 10;  // [frames], 1: every frame whole
      double margin_deg = 4;        // [deg]
      double margin_tag = 0.5;      // [1]
      int keep_lost = 2;            // [frames], 0..full_scan_interval; 0: dropped when missed
    };
    Tracking tracking;

    bool IsValid(std::string* error) const;
  };

  // Nothing, with the reason in *error, when the options are invalid or the
  // camera has no size or invalid parameters.
  static std::optional<TagDetector> Create(const Camera& camera, const Options& options,
                                           std::string* error);
  // A detector for another thread: this one's camera, views and library
  // settings (the resampling and decode tables shared, read-only), with
  // `tracking`, its own scratch and no tracked tags.
  TagDetector Twin(const Options::Tracking& tracking) const;
  TagDetector(TagDetector&&) noexcept;
  TagDetector& operator=(TagDetector&&) noexcept;
  ~TagDetector();

  const Camera& camera() const { return camera_; }
  const Options& options() const { return options_; }
  // The views the library runs on; empty when it runs on the image itself.
  const std::vector<TagView>& views() const { return views_; }
  const AprilTagLibrary& library() const { return library_; }
  // Whether the two share their views' resampling tables: Twin's do, and so
  // do detectors alive with the same camera and views (a rendered team's
  // robots), which Create builds once.
  bool SharesTablesWith(const TagDetector& other) const { return tables_ == other.tables_; }

  // The tags of the family in an 8-bit image of the camera's size (CV_8UC1
  // grey, CV_8UC3 BGR or CV_8UC4 BGRA), sorted by id then by the first
  // corner's pixel: kind kTag, family, target = id, the 4 corners in the
  // library's order (counter-clockwise as a person sees the tag, from the
  // bottom-left corner of the upright tag) as original-image pixels with the
  // centre of pixel (u, v) at (u, v) (the library's p minus 0.5), their unit
  // bearings in the camera frame, rank-2 bearing covariances [rad^2] from
  // pixel_sigma, and quality = decision margin. A tag seen in two views is
  // reported once, from the view whose axis is nearer the tag's centre.
  // With tracking on, the views are searched only around the last frame's
  // tags when it had some (Options::tracking). Nothing, with the reason in
  // *error, for an empty image, another type or another size (the tracked
  // tags are kept).
  std::optional<std::vector<Detection>> Detect(const cv::Mat& image, std::string* error);

  // Detect into a frame: sets its stamp and observer and replaces its tag
  // detections, keeping those of other kinds. False, with the reason in
  // *error and the frame unchanged, when Detect fails.
  bool DetectFrame(const cv::Mat& image, std::chrono::nanoseconds stamp, int observer,
                   FrameDetections* frame, std::string* error);

  // The grey image and its views (the library's inputs), in views() order;
  // the views are empty when the library runs on the image itself. Nothing,
  // with the reason in *error, for an image Detect refuses.
  struct Rectified {
    cv::Mat gray;
    std::vector<cv::Mat> views;
  };
  std::optional<Rectified> Rectify(const cv::Mat& image, std::string* error) const;

  // How the last Detect searched: whole (every view) or in windows around
  // the tracked tags; rescanned: windows first, then whole because a
  // tracked tag was dropped (missed for more than keep_lost frames).
  struct Window {
    int view = 0;  // index into views()
    cv::Rect rect;
  };
  struct FrameStats {
    bool full_scan = true;
    bool rescanned = false;
    int lost = 0;                 // tracked tags not found again in the windows
    int dropped = 0;              // of those, missed more than keep_lost frames: no longer tracked
    int tracked = 0;              // tags tracked for the next frame (found, or missed but kept)
    bool expecting = false;       // no tag tracked: the windows went around Expect's tags
    int expected = 0;             // how many of those
    std::vector<Window> windows;  // searched by the library (none for a full scan)
    double view_pixels = 0;       // view pixels resampled and searched
    int white_black_diff = 0;     // the library's min_white_black_diff [grey levels]
  };
  const FrameStats& last_frame() const { return stats_; }
  // Forgets the tracked tags: the next Detect searches the whole image.
  void ResetTracking();
  // Tracking on: the tags of `tags` (kind kTag, 4 bearings, as Detect gives
  // them) that no tracked tag of the same id overlaps join the tracked ones,
  // so the next Detect searches around them too; one that overlaps a tag
  // tracked though missed replaces it (seen, no longer missed).
  void Track(const std::vector<Detection>& tags);
  // A tag where the caller's estimate puts it in the next frame: its
  // corners' bearings in the camera frame (the library's corner order), and
  // how far [rad] they may lie off them beyond the motion tracking allows a
  // frame (tracking.margin_deg).
  struct ExpectedTag {
    int id = 0;
    std::array<Eigen::Vector3d, 4> bearings;
    double margin = 0;  // [rad]
  };
  // Tracking on: the tags the next frame is expected to show. A next Detect
  // that tracks no tag and is not due for its full scan searches windows
  // around these instead of every view, as it searches around tracked tags;
  // one not found there is not looked for elsewhere until the full scan (a
  // tag appearing away from every expected and tracked one is found within
  // full_scan_interval frames either way), and an empty list searches
  // nothing. Used by the next Detect only; ResetTracking forgets it.
  void Expect(std::vector<ExpectedTag> tags);

 private:
  // The resampling of a view (cv::remap's bilinear fixed point): per view
  // pixel (row-major) the grey image's index of the top-left pixel of its
  // 2 x 2 neighbourhood (-1: not seen, or an edge pixel) and the weights of
  // the right and lower neighbours, fx | fy << 8 [1/32]; the pixels whose
  // neighbourhood leaves the image, each with its four neighbours.
  // source: per tile of kSourceTile x kSourceTile view pixels (row-major,
  // source_cols tiles a row) the rectangle of the grey image its pixels read
  // (empty: none), so that a window's grey pixels can be made alone.
  static constexpr int kSourceTile = 16;  // [view pixels]
  struct Tables {
    std::vector<int32_t> offset;
    std::vector<uint16_t> weight;
    std::vector<EdgePixel> edges;
    std::vector<cv::Rect> source;
    int source_cols = 0;
  };
  // One tracked tag, where it was last seen.
  struct Tracked {
    int id = 0;
    std::array<Eigen::Vector3d, 4> bearings;
    Eigen::Vector3d centre = Eigen::Vector3d::UnitZ();
    double size = 0;   // [rad]
    int missed = 0;    // frames since it was last seen [frames]
    double extra = 0;  // margin beyond the motion's (ExpectedTag::margin) [rad]
    // The motion allowed since it was seen, margin_deg per frame, and extra [rad].
    double Margin(double margin_deg) const;
  };
  static Tracked MakeTracked(const Detection& tag);
  // From tag `id`'s 4 corner bearings (unit), bearings[0..3].
  static Tracked MakeTracked(int id, const Eigen::Vector3d* bearings);
  TagDetector(const Camera& camera, const Options& options, AprilTagLibrary library,
              std::vector<AprilTagLibrary> helpers, std::vector<TagView> views,
              std::shared_ptr<const std::vector<Tables>> tables,
              std::vector<int32_t> spread_samples);
  // Whether Detect accepts the image; false with the reason otherwise.
  bool Valid(const cv::Mat& image, std::string* error) const;
  // The grey image of a valid image, continuous (into *gray_buffer when it
  // is converted or copied); false with the reason otherwise.
  bool Gray(const cv::Mat& image, cv::Mat* gray_buffer, cv::Mat* gray, std::string* error) const;
  // The pairs (internal::MakePairRow) of a continuous grey image's pixels in
  // `rect` whose lower neighbour lies in `rect` too or below the image, into
  // *pairs (sized as the image; its other pixels left as they were).
  static void MakePairs(const cv::Mat& gray, const cv::Rect& rect, std::vector<uint16_t>* pairs);
  // Resamples the rectangle `rect` of view i from a grey image and its pairs
  // (made wherever the rectangle's pixels read them) into *view (allocated
  // at the view's size).
  void Resample(const cv::Mat& gray, const std::vector<uint16_t>& pairs, size_t i,
                const cv::Rect& rect, cv::Mat* view) const;
  // Rectify into *out, the grey conversion into *gray_buffer and its pairs
  // into *pairs, reusing the buffers of earlier calls.
  bool RectifyInto(const cv::Mat& image, cv::Mat* gray_buffer, std::vector<uint16_t>* pairs,
                   Rectified* out, std::string* error) const;
  // The library's min_white_black_diff for a valid, continuous image of the
  // camera, grey or colour (its samples' grey levels as cv::cvtColor's)
  // (Options::relative_white_black_diff).
  int WhiteBlackDiff(const cv::Mat& image) const;
  // The rectangle of the grey image that resampling `rect` of view i reads.
  cv::Rect SourceRect(size_t i, const cv::Rect& rect) const;
  // Whether a tag of `id` at the unit bearing `centre` is the tracked tag t
  // again: same id, centre within its size and margin of where it was last seen.
  bool Matches(const Tracked& t, int id, const Eigen::Vector3d& centre) const;
  // Whether `tags` hold the tracked tag t again (Matches).
  bool Seen(const Tracked& t, const std::vector<Detection>& tags) const;
  // The window of view i around the tracked tag t, on the library's tile
  // grid; nothing when t lies behind or outside the view.
  std::optional<cv::Rect> TrackingWindow(size_t i, const Tracked& t) const;
  // Merges overlapping windows of view i until none overlap.
  void MergeWindows(size_t i, std::vector<cv::Rect>* rects) const;
  Camera camera_;
  Options options_;
  AprilTagLibrary library_;
  std::vector<AprilTagLibrary> helpers_;  // view_threads - 1, for the other threads
  std::vector<TagView> views_;
  std::shared_ptr<const std::vector<Tables>> tables_;  // resampling, one per view; Twin's shared
  // The grey image's indices whose levels give the frame's spread: every 8th
  // seen pixel each way of the views (of the image when there are none), in
  // memory order.
  std::vector<int32_t> spread_samples_;
  // Detect's grey image and views, kept so that each frame reuses their
  // memory (the 1.0 Mpx of views at 1024 x 768) instead of faulting in new
  // pages; scratch only: without tracking no frame's result depends on an
  // earlier frame.
  cv::Mat scratch_gray_;
  std::vector<uint16_t> scratch_pairs_;  // scratch_gray_'s pairs
  Rectified scratch_;
  // Tracking: the last frame's tags and the frames searched in windows
  // since the last full search.
  std::vector<Tracked> tracked_;
  std::optional<std::vector<Tracked>> expected_;  // Expect's, for the next Detect
  int frames_since_full_ = 0;
  FrameStats stats_;
};

// The largest angle between the optical axis and a ray the camera sees
// [rad]: over the unprojections of every 4th image pixel each way and every
// pixel on the image's border whose bearing projects back to the pixel
// within 0.01 px. 0 when none does.
double MaxRayAngle(const Camera& camera);

// The views a camera needs on its mount (robot frame z up): DownLookingRings
// of the mount's height when its optical axis is within 25 deg of straight
// down and it is more than 0.2 m up (the tags' top), else (forward, upward,
// tilted, or no mount known) FieldOfViewRings.
std::vector<TagDetector::Options::Ring> RingsForMount(
    const Camera& camera, const std::optional<Eigen::Isometry3d>& robot_from_camera);

// The covariance [rad^2] of the unit bearing of a pixel with isotropic
// standard deviation pixel_sigma [pixel], given the Jacobian d_px_d_p of the
// pixel with respect to the 3D point at the bearing (any camera's Project at
// the unit bearing): sigma^2 T A^-1 A^-T T^T with T an orthonormal basis of
// the plane orthogonal to the bearing and A = d_px_d_p T. Rank 2, zero along
// the bearing. Precondition: A invertible.
Eigen::Matrix3d BearingCovariance(const Eigen::Vector3d& bearing,
                                  const Eigen::Matrix<double, 2, 3>& d_px_d_p, double pixel_sigma);

// As above for a pixel covariance [pixel^2]: T A^-1 C A^-T T^T.
Eigen::Matrix3d BearingCovariance(const Eigen::Vector3d& bearing,
                                  const Eigen::Matrix<double, 2, 3>& d_px_d_p,
                                  const Eigen::Matrix2d& pixel_covariance);

// The covariance [rad^2] the camera's calibration adds to the unit bearing
// of a point seen at `bearing`: CalibrationPixelCovariance (RMS residual,
// intrinsics' covariance through d px / d params) propagated through the
// camera's own projection as BearingCovariance. Zero when the bearing does
// not project.
Eigen::Matrix3d CalibrationBearingCovariance(const Camera& camera, const Eigen::Vector3d& bearing);

// The covariance [rad^2] of a detected point's unit bearing: the detector's
// own isotropic pixel_sigma [pixel] in the image it was found in (d_px_d_p:
// that image's Jacobian at the bearing, the camera's or a view's) plus
// CalibrationBearingCovariance.
Eigen::Matrix3d DetectionBearingCovariance(const Camera& camera, const Eigen::Vector3d& bearing,
                                           const Eigen::Matrix<double, 2, 3>& d_px_d_p,
                                           double pixel_sigma);

}  // namespace corral
