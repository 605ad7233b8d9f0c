// Colour-collar and goal-marker detection: per-pixel hue/saturation
// classification inside the elevation annulus where targets can appear,
// run-based connected components, and a band (or disc) appearance model
// against range for the range, the checks and the bearing correction.
#include "corral/perception/collar_detector.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <memory>
#include <numbers>
#include <numeric>
#include <utility>

#include <opencv2/core.hpp>

#include "colour_classify.h"
#include "colour_prefilter.h"
#include "corral/perception/tag_detector.h"
#include "falling_inverse.h"
#include "shared_tables.h"
#include "surface_moments.h"

namespace corral {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kRadToDeg = 180.0 / kPi;

std::string Format(const char* fmt, double a, double b = 0, double c = 0) {
  char buf[256];
  std::snprintf(buf, sizeof(buf), fmt, a, b, c);
  return buf;
}

bool Fail(std::string* error, std::string message) {
  if (error) *error = std::move(message);
  return false;
}

std::nullopt_t FailNone(std::string* error, std::string message) {
  Fail(error, std::move(message));
  return std::nullopt;
}

double WrapHue(double h) {
  h = std::fmod(h, 360.0);
  return h < 0 ? h + 360 : h;
}

using internal::Hue;
using internal::HueDiff;

bool ColourFromSpec(const std::optional<RgbColour>& rgb, const std::optional<HsvBounds>& hsv,
                    const CollarDetector::Options& o, const std::string& what, HsvBounds* bounds,
                    std::string* error) {
  if (hsv) {
    std::string why;
    if (!hsv->IsValid(&why)) return Fail(error, what + ": hsv: " + why);
    *bounds = *hsv;
    return true;
  }
  if (!rgb) return Fail(error, what + ": needs a colour (rgb and/or hsv)");
  for (const int c : {rgb->r, rgb->g, rgb->b}) {
    if (c < 0 || c > 255) return Fail(error, what + ": rgb: channels must lie in [0, 255]");
  }
  const Eigen::Vector3d ref = RgbToHsv(*rgb);
  if (ref[1] < o.min_saturation) {
    return Fail(error, what + Format(": rgb has saturation %.2f < min_saturation %.2f; hue "
                                     "segmentation needs a saturated colour",
                                     ref[1], o.min_saturation));
  }
  bounds->h_min = WrapHue(ref[0] - o.hue_tolerance);
  bounds->h_max = WrapHue(ref[0] + o.hue_tolerance);
  bounds->s_min = std::max(o.min_saturation, o.saturation_fraction * ref[1]);
  bounds->s_max = 1;
  bounds->v_min = o.min_value;
  bounds->v_max = 1;
  return true;
}

// Solid-angle-weighted moments of a set of unit bearings.
struct Moments {
  double weight = 0;                                  // total solid angle [sr]
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();      // sum of w b
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();  // sum of w b b^T
  int pixels = 0;
  Eigen::Vector2d px_sum = Eigen::Vector2d::Zero();

  void Add(const Moments& o) {
    weight += o.weight;
    sum += o.sum;
    scatter += o.scatter;
    pixels += o.pixels;
    px_sum += o.px_sum;
  }
  // One pixel's angular size at the blob: its mean solid angle's square
  // root [rad].
  double PixelAngle() const { return std::sqrt(weight / pixels); }
};

// What a blob's moments say, in the levelled frame (robot axes at the camera
// centre): the mean direction's depression below the horizontal and azimuth,
// and the angular standard deviations along the horizontal (tangential) and
// across it (elevation) [rad].
struct Appearance {
  double depression = 0;
  double azimuth = 0;
  double sigma_t = 0;
  double sigma_e = 0;
  double solid_angle = 0;  // [sr]
};

Appearance Describe(const Moments& m, const Eigen::Matrix3d& level_from_cam) {
  Appearance a;
  const Eigen::Vector3d mean = level_from_cam * (m.sum / m.weight);
  const Eigen::Matrix3d cov = level_from_cam * (m.scatter / m.weight) * level_from_cam.transpose() -
                              mean * mean.transpose();
  const double horiz = std::hypot(mean.x(), mean.y());
  a.depression = std::atan2(-mean.z(), horiz);
  a.azimuth = std::atan2(mean.y(), mean.x());
  const Eigen::Vector3d u = mean.normalized();
  const Eigen::Vector3d t(-std::sin(a.azimuth), std::cos(a.azimuth), 0);
  const Eigen::Vector3d e = t.cross(u).normalized();
  a.sigma_t = std::sqrt(std::max(0.0, t.dot(cov * t)));
  a.sigma_e = std::sqrt(std::max(0.0, e.dot(cov * e)));
  a.solid_angle = m.weight;
  return a;
}

// The predicted appearance of a target at axis (or centre) range R, from
// samples of its visible surface in the levelled frame (camera centre at the
// origin, target along +x).
struct Target {
  Detection::Kind kind = Detection::Kind::kCollar;
  int id = 0;
  HsvBounds bounds;
  // The first target of this kind with the same bounds: the label its
  // colour's pixels get (robots may share a colour and differ in band).
  int colour = 0;
  double hue_centre = 0;
  double z0 = 0, z1 = 0, radius = 0;  // collars: band and body; goal: disc radius
  double height = 0;                  // camera centre above the floor [m]
  // The range of a predicted depression (PredictDepression's inverse).
  internal::FallingInverse range_of_depression;
  // z of the point the bearing is corrected to, relative to the camera [m].
  double AimDz() const { return kind == Detection::Kind::kGoal ? -height : (z0 + z1) / 2 - height; }

  Appearance Predict(double range) const {
    return Describe(Sample<true>(range), Eigen::Matrix3d::Identity());
  }

  // Predict(range).depression, bit for bit, at half the cost: the
  // depression needs only the weight and the sum.
  double PredictDepression(double range) const {
    return Describe(Sample<false>(range), Eigen::Matrix3d::Identity()).depression;
  }

  // The moments of the visible surface at range R in the levelled frame;
  // without kScatter the scatter stays zero (the rest comes out the same).
  template <bool kScatter>
  Moments Sample(double range) const {
    const internal::SurfaceMoments s =
        kind == Detection::Kind::kCollar
            ? internal::BandMoments<kScatter>(range, radius, z0, z1, height)
            : internal::DiscMoments<kScatter>(range, radius, height);
    Moments m;
    m.weight = s.weight;
    m.sum = s.sum;
    m.scatter = s.scatter;
    return m;
  }

  // The range whose predicted depression equals `depression`, to within
  // 1e-8 of it; nullopt outside the table. Depression falls as the range
  // grows.
  std::optional<double> RangeFor(double depression) const {
    return range_of_depression.RangeFor(depression);
  }
};

struct PixelRay {
  float x, y, z;  // unit bearing, camera frame
  float w;        // solid angle [sr]
};

struct Run {
  int y, x0, x1;  // x1 inclusive, ROI coordinates
  int label;      // target index
  bool cut;       // on an edge of the region searched where the mask goes on
};

// A connected component of runs: its moments, target index, whether a run of
// it is cut, and its bounding box (image coordinates, inclusive).
struct Blob {
  Moments moments;
  int label = -1;
  bool cut = false;
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
};

// Whether every pixel of a CV_8UC3 image has B = G = R; stops at the first
// coloured pixel, so a colour frame costs a few rows at most.
bool GreyOnly(const cv::Mat& bgr) {
  for (int y = 0; y < bgr.rows; ++y) {
    const uint8_t* row = bgr.ptr<uint8_t>(y);
    for (int x = 0; x < bgr.cols; ++x) {
      if (row[3 * x] != row[3 * x + 1] || row[3 * x] != row[3 * x + 2]) return false;
    }
  }
  return true;
}

int FindRoot(std::vector<int>& parent, int i) {
  while (parent[i] != i) {
    parent[i] = parent[parent[i]];
    i = parent[i];
  }
  return i;
}

}  // namespace

bool HsvBounds::Contains(double h, double s, double v) const {
  if (s < s_min || s > s_max || v < v_min || v > v_max) return false;
  return ContainsHue(h);
}

bool HsvBounds::ContainsHue(double h) const {
  return h_min <= h_max ? (h >= h_min && h <= h_max) : (h >= h_min || h <= h_max);
}

bool HsvBounds::IsValid(std::string* error) const {
  for (const double x : {h_min, h_max, s_min, s_max, v_min, v_max}) {
    if (!std::isfinite(x)) return Fail(error, "every bound must be finite");
  }
  if (h_min < 0 || h_min > 360 || h_max < 0 || h_max > 360) {
    return Fail(error, "hue bounds must lie in [0, 360] degrees");
  }
  if (h_min == h_max) return Fail(error, "h_min == h_max: an empty hue range");
  if (!(s_min >= 0 && s_min <= s_max && s_max <= 1)) {
    return Fail(error, "needs 0 <= s_min <= s_max <= 1");
  }
  if (!(v_min >= 0 && v_min <= v_max && v_max <= 1)) {
    return Fail(error, "needs 0 <= v_min <= v_max <= 1");
  }
  return true;
}

double HsvBounds::HueCentre() const {
  const double span = h_min <= h_max ? h_max - h_min : h_max + 360 - h_min;
  return WrapHue(h_min + span / 2);
}

Eigen::Vector3d RgbToHsv(const RgbColour& c) {
  const int mx = std::max({c.r, c.g, c.b}), mn = std::min({c.r, c.g, c.b});
  const double h = mx > mn ? Hue(c.r, c.g, c.b, mx, mn) : 0.0;
  return {h, mx > 0 ? (mx - mn) / static_cast<double>(mx) : 0.0, mx / 255.0};
}

std::string CollarDetectorSummary::BriefReport() const {
  char buf[256];
  std::snprintf(buf, sizeof(buf),
                "%d collars, %d goals from %d blobs (%d candidate px, %d merged; rejected: %d "
                "elevation, %d size, %d shape, %d other band, %d duplicate)",
                collars, goals, blobs, candidate_pixels, merged, rejected_elevation, rejected_size,
                rejected_shape, other_band, duplicates);
  return buf;
}

bool CollarDetector::Options::IsValid(std::string* error) const {
  const double values[] = {
      hue_tolerance,   saturation_fraction, min_saturation,  min_value,         min_range,
      max_range,       min_area_ratio,      max_area_ratio,  min_height_ratio,  max_height_ratio,
      max_width_ratio, merge_width_factor,  centre_sigma_px, blur_allowance_px, band_margin};
  for (const double v : values) {
    if (!std::isfinite(v)) return Fail(error, "options: every value must be finite");
  }
  if (!(hue_tolerance > 0 && hue_tolerance < 90)) {
    return Fail(error, "options: hue_tolerance must lie in (0, 90) degrees");
  }
  if (!(saturation_fraction >= 0 && saturation_fraction <= 1)) {
    return Fail(error, "options: saturation_fraction must lie in [0, 1]");
  }
  if (!(min_saturation > 0 && min_saturation < 1)) {
    return Fail(error, "options: min_saturation must lie in (0, 1)");
  }
  if (!(min_value >= 0 && min_value < 1)) return Fail(error, "options: min_value in [0, 1)");
  if (!(min_range > 0 && min_range < max_range)) {
    return Fail(error, "options: needs 0 < min_range < max_range [m]");
  }
  if (min_pixels < 1) return Fail(error, "options: min_pixels must be >= 1");
  if (smoothing_px < 0 || smoothing_px > 5) {
    return Fail(error, "options: smoothing_px must lie in [0, 5] [px]");
  }
  if (!(blur_allowance_px >= 0)) return Fail(error, "options: blur_allowance_px must be >= 0");
  if (!(min_area_ratio >= 0 && min_area_ratio < max_area_ratio)) {
    return Fail(error, "options: needs 0 <= min_area_ratio < max_area_ratio");
  }
  if (!(min_height_ratio >= 0 && min_height_ratio < max_height_ratio)) {
    return Fail(error, "options: needs 0 <= min_height_ratio < max_height_ratio");
  }
  if (!(max_width_ratio > 0)) return Fail(error, "options: max_width_ratio must be > 0");
  if (!(merge_width_factor >= 0)) return Fail(error, "options: merge_width_factor must be >= 0");
  if (!(centre_sigma_px > 0)) return Fail(error, "options: centre_sigma_px must be > 0 [px]");
  if (!(band_margin >= 0)) return Fail(error, "options: band_margin must be >= 0");
  if (tracking.full_scan_interval < 1) {
    return Fail(error, "options: tracking.full_scan_interval must be >= 1 [frames]");
  }
  if (!(tracking.margin_deg >= 0 && tracking.margin_deg <= 90)) {
    return Fail(error, "options: tracking.margin_deg must lie in [0, 90] [deg]");
  }
  return true;
}

namespace {

// The pixels a search reads and their rays. They depend on the camera, its
// levelling and the elevations the targets can appear at alone, so the
// detectors alive that agree on those share them (internal::SharedTables).
struct PixelGeometry {
  cv::Rect roi;                // bounding box of the elevation mask
  std::vector<PixelRay> rays;  // per ROI pixel; w = 0 outside the mask
  // Per ROI row, the maximal spans (image columns) of its pixels of w > 0.
  // A pixel of w = 0 would end a run as a span's end does, so Detect tests no
  // w: reading it (16 bytes of `rays` a pixel, cold between frames) was most
  // of Detect's per-pixel time in a replay.
  std::vector<std::vector<internal::Span>> spans;
  int max_span = 0;  // the longest span [px]
};

// The geometry of the pixels whose centre's depression below the level
// plane lies in one of `bands` [rad]; null, with the reason in *error, when
// there are none.
std::shared_ptr<const PixelGeometry> BuildPixelGeometry(
    const Camera& camera, const Eigen::Matrix3d& rot,
    const std::vector<std::pair<double, double>>& bands, std::string* error);

}  // namespace

struct CollarDetector::Impl {
  Camera camera;
  Eigen::Matrix3d level_from_cam;  // rotation of T_BS
  Options options;
  std::vector<Target> targets;  // collars in spec order, then the goal
  std::shared_ptr<const PixelGeometry> pixels;
  cv::Rect roi;                    // pixels->roi
  int max_span = 0;                // pixels->max_span
  float s_floor = 1, v_floor = 1;  // loosest saturation and value over the ranges
  internal::PassFloor pass_floor;  // LeastPassing(s_floor, 255 v_floor)
  // Each pixel's label: the colour targets (those whose colour is their own
  // index) and the floors.
  internal::ColourClassifier classifier;

  // Tracking: the targets the last frame detected, in target order, each
  // with the image rectangle its next search covers.
  struct Track {
    int target = 0;
    cv::Rect window;
  };
  std::vector<Track> tracks;
  int frames_since_whole = 0;

  // One search's scratch, kept between frames.
  std::vector<uint16_t> column_sums;
  std::vector<uint8_t> smoothed;
  std::vector<Run> runs;
  std::vector<int> row_start;
  std::vector<int> parent;
  std::vector<int> blob_of;
  std::vector<Blob> blobs;

  // Classifies the pixels of the mask inside `region` (image coordinates,
  // within roi) into runs of one target's range each; with only >= 0, runs
  // of the other targets are dropped. Fills runs and row_start (per row of
  // the region, the first run's index).
  void Classify(const cv::Mat& bgr, const cv::Rect& region, int only, CollarDetectorSummary* sum);
  // The 8-connected components of runs of one label, with their moments.
  void Components(const cv::Rect& region);
  // A blob's size and shape against a target's prediction `want` at the
  // blob's range.
  struct Shape {
    double area_ratio = 0;    // solid angle seen / predicted
    double height_ratio = 0;  // angular spread across the band, seen / predicted
    double width_ratio = 0;   // along the band
    double quant = 0;         // the spread a pixel and blur_allowance_px add [rad^2]
    bool SizeFits(const Options& o) const {
      return area_ratio >= o.min_area_ratio && area_ratio <= o.max_area_ratio;
    }
    bool FormFits(const Options& o) const {
      return height_ratio >= o.min_height_ratio && height_ratio <= o.max_height_ratio &&
             width_ratio <= o.max_width_ratio;
    }
  };
  static double HeightMisfit(const Moments& mo, const Appearance& seen, const Appearance& want);
  static Shape Compare(const Moments& mo, const Appearance& seen, const Appearance& want,
                       const Options& o);
  Shape Compare(const Moments& mo, const Appearance& seen, const Appearance& want) const {
    return Compare(mo, seen, want, options);
  }
  // Whether target k's band, predicted `want` at the blob's range, explains a
  // blob of its colour that k accepts better than every other band of that
  // colour whose range for the blob is in bounds, by band_margin in
  // HeightMisfit (the range follows from the band, and the angular height
  // from both). A band the shape checks would refuse still competes: a tall
  // band seen thin fails them as itself and fits a thin band's.
  bool BandFitsBest(int k, const Moments& mo, const Appearance& seen, const Appearance& want) const;
  // Target k's detection among the blobs: fragments merged, checks, the
  // strongest kept. With `window`, the rectangle its next search covers.
  std::optional<Detection> Select(int k, CollarDetectorSummary* sum, cv::Rect* window) const;
  // Every target in the whole mask, appended to detections; tracks from them.
  void SearchWhole(const cv::Mat& bgr, std::vector<Detection>* detections,
                   CollarDetectorSummary* sum);
  // Every tracked target in its window, appended to detections, and the
  // tracks moved to the new windows; false (detections and tracks
  // unchanged) when one was not found there or its colour's blobs met the
  // window's edge.
  bool SearchWindows(const cv::Mat& bgr, std::vector<Detection>* detections,
                     CollarDetectorSummary* sum);
};

CollarDetector::CollarDetector(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
CollarDetector::~CollarDetector() = default;
CollarDetector::CollarDetector(CollarDetector&&) noexcept = default;
CollarDetector& CollarDetector::operator=(CollarDetector&&) noexcept = default;

bool CollarDetector::SharesPixelsWith(const CollarDetector& other) const {
  return impl_->pixels == other.impl_->pixels;
}

std::vector<HsvBounds> CollarDetector::Ranges() const {
  std::vector<HsvBounds> out;
  for (const Target& t : impl_->targets) out.push_back(t.bounds);
  return out;
}

namespace {

std::shared_ptr<const PixelGeometry> BuildPixelGeometry(
    const Camera& camera, const Eigen::Matrix3d& rot,
    const std::vector<std::pair<double, double>>& bands, std::string* error) {
  // The elevation mask and its bounding box, each masked pixel's centre
  // bearing kept for its ray.
  const int w = camera.width, h = camera.height;
  std::vector<uint8_t> mask(static_cast<size_t>(w) * h, 0);
  std::vector<PixelRay> centres(mask.size());
  int x_lo = w, x_hi = -1, y_lo = h, y_hi = -1;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      Eigen::Vector3d b;
      if (!camera.Unproject(Eigen::Vector2d(x, y), &b)) continue;
      const Eigen::Vector3d d = rot * b;
      const double dep = std::atan2(-d.z(), std::hypot(d.x(), d.y()));
      bool in = false;
      for (const auto& [a, c] : bands) in = in || (dep >= a && dep <= c);
      if (!in) continue;
      const size_t i = static_cast<size_t>(y) * w + x;
      mask[i] = 1;
      centres[i] = PixelRay{static_cast<float>(b.x()), static_cast<float>(b.y()),
                            static_cast<float>(b.z()), 0};
      x_lo = std::min(x_lo, x);
      x_hi = std::max(x_hi, x);
      y_lo = std::min(y_lo, y);
      y_hi = std::max(y_hi, y);
    }
  }
  if (x_hi < 0) {
    if (error) *error = "camera: no pixel sees the elevations where the targets can appear";
    return nullptr;
  }
  auto g = std::make_shared<PixelGeometry>();
  g->roi = cv::Rect(x_lo, y_lo, x_hi - x_lo + 1, y_hi - y_lo + 1);
  // Per masked pixel: its centre bearing and the solid angle from its
  // corners' bearings, each corner unprojected once, when a masked pixel
  // first needs it (kUnseen until then).
  const cv::Rect& roi = g->roi;
  enum : uint8_t { kUnseen, kOk, kFailed };
  std::vector<Eigen::Vector3d> corners(static_cast<size_t>(roi.width + 1) * (roi.height + 1));
  std::vector<uint8_t> corner_state(corners.size(), kUnseen);
  const auto corner = [&](int x, int y) {
    const size_t i = static_cast<size_t>(y) * (roi.width + 1) + x;
    if (corner_state[i] == kUnseen) {
      corner_state[i] =
          camera.Unproject(Eigen::Vector2d(roi.x + x - 0.5, roi.y + y - 0.5), &corners[i])
              ? kOk
              : kFailed;
    }
    return corner_state[i] == kOk ? &corners[i] : nullptr;
  };
  g->rays.assign(static_cast<size_t>(roi.width) * roi.height, PixelRay{0, 0, 0, 0});
  for (int y = 0; y < roi.height; ++y) {
    for (int x = 0; x < roi.width; ++x) {
      const size_t i = static_cast<size_t>(roi.y + y) * w + roi.x + x;
      if (!mask[i]) continue;
      const Eigen::Vector3d *c00 = corner(x, y), *c10 = corner(x + 1, y), *c01 = corner(x, y + 1),
                            *c11 = corner(x + 1, y + 1);
      if (!c00 || !c10 || !c01 || !c11) continue;
      PixelRay& ray = g->rays[static_cast<size_t>(y) * roi.width + x];
      ray = centres[i];
      ray.w = static_cast<float>(0.5 * (*c11 - *c00).cross(*c01 - *c10).norm());
    }
  }
  g->spans.resize(roi.height);
  for (int y = 0; y < roi.height; ++y) {
    std::vector<internal::Span>& row = g->spans[y];
    for (int x = 0; x < roi.width; ++x) {
      if (!(g->rays[static_cast<size_t>(y) * roi.width + x].w > 0)) continue;
      if (!row.empty() && roi.x + x == row.back().x1 + 1) {
        row.back().x1 = roi.x + x;
      } else {
        row.push_back({roi.x + x, roi.x + x});
      }
    }
    for (const internal::Span& span : row) {
      g->max_span = std::max(g->max_span, span.x1 - span.x0 + 1);
    }
  }
  return g;
}

}  // namespace

std::optional<CollarDetector> CollarDetector::Create(const Camera& camera,
                                                     const Eigen::Isometry3d& robot_from_camera,
                                                     std::vector<CollarSpec> collars,
                                                     std::optional<GoalSpec> goal,
                                                     const Options& options, std::string* error) {
  std::string why;
  if (!options.IsValid(&why)) return FailNone(error, why);
  if (camera.width <= 0 || camera.height <= 0) {
    return FailNone(error, "camera: needs its image size (width, height > 0)");
  }
  if (!ParamsValid(camera.model, &why)) return FailNone(error, "camera: " + why);
  const Eigen::Matrix4d m = robot_from_camera.matrix();
  const Eigen::Matrix3d rot = robot_from_camera.linear();
  if (!m.allFinite() || !(rot.transpose() * rot).isIdentity(1e-6) ||
      !(std::abs(rot.determinant() - 1) < 1e-6)) {
    return FailNone(error, "robot_from_camera: must be a finite rigid transform");
  }
  const double height = robot_from_camera.translation().z();
  if (!(height > 0)) {
    return FailNone(error, "robot_from_camera: the camera must be above the floor (z > 0)");
  }
  if (collars.empty() && !goal) {
    return FailNone(error, "nothing to detect: no collar and no goal spec");
  }

  auto impl = std::make_unique<Impl>();
  impl->camera = camera;
  impl->level_from_cam = rot;
  impl->options = options;
  for (size_t i = 0; i < collars.size(); ++i) {
    const CollarSpec& c = collars[i];
    const std::string what = "collar of robot " + std::to_string(c.robot_id);
    for (size_t j = 0; j < i; ++j) {
      if (collars[j].robot_id == c.robot_id) {
        return FailNone(error, what + ": robot id given twice");
      }
    }
    if (!std::isfinite(c.z0) || !std::isfinite(c.z1) || !std::isfinite(c.body_radius)) {
      return FailNone(error, what + ": z0, z1 and body_radius must be finite");
    }
    if (!(c.z0 >= 0 && c.z0 < c.z1)) {
      return FailNone(error, what + ": needs 0 <= z0 < z1 [m]");
    }
    if (!(c.body_radius > 0)) return FailNone(error, what + ": body_radius must be > 0 [m]");
    if (!(c.z1 < height)) {
      return FailNone(error, what + Format(": the band top z1 = %.3f m must lie below the camera "
                                           "(%.3f m above the floor)",
                                           c.z1, height));
    }
    Target t;
    t.kind = Detection::Kind::kCollar;
    t.id = c.robot_id;
    if (!ColourFromSpec(c.rgb, c.hsv, options, what, &t.bounds, error)) return std::nullopt;
    t.z0 = c.z0;
    t.z1 = c.z1;
    t.radius = c.body_radius;
    impl->targets.push_back(t);
  }
  if (goal) {
    if (!std::isfinite(goal->radius) || !(goal->radius > 0)) {
      return FailNone(error, "goal: radius must be finite and > 0 [m]");
    }
    Target t;
    t.kind = Detection::Kind::kGoal;
    t.id = 0;
    if (!ColourFromSpec(goal->rgb, goal->hsv, options, "goal", &t.bounds, error)) {
      return std::nullopt;
    }
    t.radius = goal->radius;
    impl->targets.push_back(t);
  }

  auto same = [](const HsvBounds& a, const HsvBounds& b) {
    return a.h_min == b.h_min && a.h_max == b.h_max && a.s_min == b.s_min && a.s_max == b.s_max &&
           a.v_min == b.v_min && a.v_max == b.v_max;
  };
  for (size_t k = 0; k < impl->targets.size(); ++k) {
    Target& t = impl->targets[k];
    t.colour = static_cast<int>(k);
    for (size_t j = 0; j < k; ++j) {
      const Target& u = impl->targets[j];
      if (u.kind == t.kind && same(u.bounds, t.bounds)) {
        t.colour = static_cast<int>(j);
        break;
      }
    }
  }

  // Depression tables, log-spaced in range around [min_range, max_range],
  // fine enough for RangeFor's 1e-8.
  constexpr int kTable = 320;
  std::vector<std::pair<double, double>> depression_bands;
  for (Target& t : impl->targets) {
    t.hue_centre = t.bounds.HueCentre();
    t.height = height;
    const double lo = t.kind == Detection::Kind::kCollar
                          ? std::max(0.8 * options.min_range, 1.05 * t.radius)
                          : 0.8 * options.min_range;
    const double hi = 1.25 * options.max_range;
    std::vector<double> ranges, depressions;
    for (int i = 0; i < kTable; ++i) {
      ranges.push_back(lo * std::pow(hi / lo, i / (kTable - 1.0)));
      depressions.push_back(t.PredictDepression(ranges.back()));
      if (i > 0 && !(depressions[i] < depressions[i - 1])) {
        return FailNone(error, "internal: the appearance model is not monotonic in range");
      }
    }
    t.range_of_depression = internal::FallingInverse(ranges, std::move(depressions));
    // Pixels whose depression lies near [depression(max_range), depression(min_range)].
    const Appearance near = t.Predict(std::max(options.min_range, lo));
    const Appearance far = t.Predict(options.max_range);
    depression_bands.emplace_back(far.depression - 4 * far.sigma_e - 0.02,
                                  near.depression + 4 * near.sigma_e + 0.02);
    impl->s_floor = std::min(impl->s_floor, static_cast<float>(t.bounds.s_min));
    impl->v_floor = std::min(impl->v_floor, static_cast<float>(t.bounds.v_min));
  }

  impl->pass_floor = internal::LeastPassing(impl->s_floor, impl->v_floor * 255.f);
  std::vector<internal::HueTarget> colours;
  for (int k = 0; k < static_cast<int>(impl->targets.size()); ++k) {
    const Target& t = impl->targets[k];
    if (t.colour == k) colours.emplace_back(k, t.bounds, t.hue_centre);
  }
  impl->classifier =
      internal::ColourClassifier(std::move(colours), impl->s_floor, impl->v_floor * 255.f);

  // A pixel is in the mask when it is in any band, so the bands are a set:
  // robots that each leave out their own collar, of a band their teammates
  // share, build the same mask.
  std::sort(depression_bands.begin(), depression_bands.end());
  depression_bands.erase(std::unique(depression_bands.begin(), depression_bands.end()),
                         depression_bands.end());
  static internal::SharedTables<PixelGeometry> shared;
  internal::TableKey key;
  key.Add(camera).AddAll(rot);
  for (const auto& [a, c] : depression_bands) key.Add(a).Add(c);
  impl->pixels =
      shared.Get(key, [&] { return BuildPixelGeometry(camera, rot, depression_bands, error); });
  if (!impl->pixels) return std::nullopt;
  impl->roi = impl->pixels->roi;
  impl->max_span = impl->pixels->max_span;
  return CollarDetector(std::move(impl));
}

void CollarDetector::Impl::Classify(const cv::Mat& bgr, const cv::Rect& region, int only,
                                    CollarDetectorSummary* sum) {
  // Only the spans' pixels are classified: the others have no solid angle
  // and are never labelled. So only they are smoothed, a span at a time into
  // `smoothed` (the box filter of the whole image there).
  const int rad = options.smoothing_px;
  column_sums.resize(rad > 0 ? 3 * (max_span + 2 * rad) : 0);
  smoothed.resize(rad > 0 ? 3 * max_span : 0);
  runs.clear();
  row_start.assign(region.height + 1, 0);
  const bool skip_avx2 = internal::HasAvx2();
  constexpr int kBlock = 16;
  std::array<int8_t, kBlock> labels;
  const int region_x1 = region.x + region.width - 1;
  // A run on the region's edge may go on outside it, where the mask goes on.
  const bool open_top = region.y > roi.y;
  const bool open_bottom = region.y + region.height < roi.y + roi.height;
  for (int ry = 0; ry < region.height; ++ry) {
    row_start[ry] = static_cast<int>(runs.size());
    const int y = region.y - roi.y + ry;  // ROI row
    const bool edge_row = (ry == 0 && open_top) || (ry == region.height - 1 && open_bottom);
    for (const internal::Span& mask_span : pixels->spans[y]) {
      const internal::Span span{std::max(mask_span.x0, region.x),
                                std::min(mask_span.x1, region_x1)};
      if (span.x0 > span.x1) continue;
      // ROI coordinates from here on.
      const int x0 = span.x0 - roi.x, x1 = span.x1 - roi.x;
      const bool open_left = span.x0 > mask_span.x0, open_right = span.x1 < mask_span.x1;
      auto emit = [&](int from, int to, int label) {
        if (label < 0 || (only >= 0 && label != only)) return;
        const bool cut = edge_row || (open_left && from == x0) || (open_right && to == x1);
        runs.push_back({y, from, to, label, cut});
      };
      // row[3 (x - x0) + channel]: the span's (smoothed) pixels.
      const uint8_t* row = bgr.ptr<uint8_t>(roi.y + y) + 3 * span.x0;
      if (rad > 0) {
        internal::BoxFilterSpan(bgr.data, bgr.step, bgr.cols, bgr.rows, roi.y + y, span, rad,
                                column_sums.data(), smoothed.data());
        row = smoothed.data();
      }
      int open = -1, open_label = -1;
      // Pixels x in [tested_from, tested_until) have their labels[x - tested_from].
      int tested_from = x0, tested_until = x0;
      for (int x = x0; x <= x1; ++x) {
        // Runs of pixels that cannot pass the classifier's floors are skipped
        // whole; where a block may pass, the next kBlock are classified.
        if (x >= tested_until) {
          const int skip =
              skip_avx2 ? internal::SkipFailingAvx2(row + 3 * (x - x0), x1 + 1 - x, pass_floor)
                        : internal::SkipFailing(row + 3 * (x - x0), x1 + 1 - x, pass_floor);
          if (skip > 0) {
            emit(open, x - 1, open_label);
            open = x;
            open_label = -1;
            x += skip - 1;
            continue;
          }
          const int n = std::min(kBlock, x1 + 1 - x);
          classifier.Classify(row + 3 * (x - x0), n, labels.data());
          tested_from = x;
          tested_until = x + n;
        }
        const int label = labels[x - tested_from];
        if (label != open_label) {
          emit(open, x - 1, open_label);
          open = x;
          open_label = label;
        }
        if (label >= 0 && (only < 0 || label == only)) ++sum->candidate_pixels;
      }
      emit(open, x1, open_label);
    }
  }
  row_start[region.height] = static_cast<int>(runs.size());
}

void CollarDetector::Impl::Components(const cv::Rect& region) {
  // 8-connected runs of one label, by union-find.
  const int nr = static_cast<int>(runs.size());
  parent.resize(nr);
  std::iota(parent.begin(), parent.end(), 0);
  for (int ry = 1; ry < region.height; ++ry) {
    int j = row_start[ry - 1];
    const int j_end = row_start[ry];
    for (int i = row_start[ry]; i < row_start[ry + 1]; ++i) {
      const Run& cur = runs[i];
      while (j < j_end && runs[j].x1 + 1 < cur.x0) ++j;
      for (int k = j; k < j_end && runs[k].x0 <= cur.x1 + 1; ++k) {
        if (runs[k].label != cur.label) continue;
        const int a = FindRoot(parent, i), c = FindRoot(parent, k);
        if (a != c) parent[std::max(a, c)] = std::min(a, c);
      }
    }
  }
  blobs.clear();
  blob_of.assign(nr, -1);
  for (int i = 0; i < nr; ++i) {
    const int root = FindRoot(parent, i);
    const Run& run = runs[i];
    const int x0 = run.x0 + roi.x, x1 = run.x1 + roi.x, y = run.y + roi.y;
    if (blob_of[root] < 0) {
      blob_of[root] = static_cast<int>(blobs.size());
      blobs.push_back({Moments{}, run.label, false, x0, y, x1, y});
    }
    Blob& blob = blobs[blob_of[root]];
    blob.cut = blob.cut || run.cut;
    blob.x0 = std::min(blob.x0, x0);
    blob.x1 = std::max(blob.x1, x1);
    blob.y1 = std::max(blob.y1, y);
    Moments& bm = blob.moments;
    const PixelRay* ray = pixels->rays.data() + static_cast<size_t>(run.y) * roi.width;
    // float partial sums per run keep the inner loop cheap; runs are short.
    float w = 0, sx = 0, sy = 0, sz = 0, xx = 0, xy = 0, xz = 0, yy = 0, yz = 0, zz = 0;
    for (int x = run.x0; x <= run.x1; ++x) {
      const PixelRay& p = ray[x];
      w += p.w;
      sx += p.w * p.x;
      sy += p.w * p.y;
      sz += p.w * p.z;
      xx += p.w * p.x * p.x;
      xy += p.w * p.x * p.y;
      xz += p.w * p.x * p.z;
      yy += p.w * p.y * p.y;
      yz += p.w * p.y * p.z;
      zz += p.w * p.z * p.z;
    }
    bm.weight += w;
    bm.sum += Eigen::Vector3d(sx, sy, sz);
    Eigen::Matrix3d s;
    s << xx, xy, xz, xy, yy, yz, xz, yz, zz;
    bm.scatter += s;
    const int len = run.x1 - run.x0 + 1;
    bm.pixels += len;
    bm.px_sum +=
        Eigen::Vector2d((run.x0 + run.x1) * 0.5 * len + roi.x * len, static_cast<double>(y) * len);
  }
}

// |log| of the ratio of the blob's angular spread across the band to the
// band's predicted at the blob's range, widened by a pixel's quantization
// alone (1/12 px^2). Bands of one colour are told apart by it: the blur
// allowance Compare adds, there to accept blurred thin bands, pads every band
// alike and hides the difference between a thin band and a tall one seen
// thinner (its edge pixels fall outside the colour range).
double CollarDetector::Impl::HeightMisfit(const Moments& mo, const Appearance& seen,
                                          const Appearance& want) {
  const double pixel2 = mo.weight / mo.pixels / 12;
  return std::abs(std::log(seen.sigma_e / std::sqrt(want.sigma_e * want.sigma_e + pixel2)));
}

CollarDetector::Impl::Shape CollarDetector::Impl::Compare(const Moments& mo, const Appearance& seen,
                                                          const Appearance& want,
                                                          const Options& o) {
  Shape s;
  const double pixel_angle = mo.PixelAngle();
  s.area_ratio = seen.solid_angle / want.solid_angle;
  // Quantization (a pixel's variance, 1/12 px^2) and blur_allowance_px widen thin blobs.
  s.quant = pixel_angle * pixel_angle * (1.0 / 12 + o.blur_allowance_px * o.blur_allowance_px);
  s.height_ratio = seen.sigma_e / std::sqrt(want.sigma_e * want.sigma_e + s.quant);
  s.width_ratio = seen.sigma_t / std::sqrt(want.sigma_t * want.sigma_t + s.quant);
  return s;
}

bool CollarDetector::Impl::BandFitsBest(int k, const Moments& mo, const Appearance& seen,
                                        const Appearance& want) const {
  const Target& t = targets[k];
  const double fit = HeightMisfit(mo, seen, want);
  for (int j = 0; j < static_cast<int>(targets.size()); ++j) {
    const Target& other = targets[j];
    if (j == k || other.colour != t.colour) continue;
    const std::optional<double> range = other.RangeFor(seen.depression);
    if (!range || *range < options.min_range || *range > options.max_range) continue;
    const Appearance as_other = other.Predict(*range);
    if (!(fit + options.band_margin <= HeightMisfit(mo, seen, as_other))) return false;
  }
  return true;
}

std::optional<Detection> CollarDetector::Impl::Select(int k, CollarDetectorSummary* sum,
                                                      cv::Rect* window) const {
  const Options& o = options;
  const Target& t = targets[k];
  std::vector<int> ids;
  for (size_t i = 0; i < blobs.size(); ++i) {
    const Moments& mo = blobs[i].moments;
    if (blobs[i].label == t.colour && mo.pixels >= o.min_pixels && mo.weight > 0) {
      ids.push_back(static_cast<int>(i));
    }
  }
  sum->blobs += static_cast<int>(ids.size());
  std::sort(ids.begin(), ids.end(),
            [&](int a, int b) { return blobs[a].moments.weight > blobs[b].moments.weight; });
  std::vector<bool> used(ids.size(), false);
  struct Candidate {
    Moments moments;
    Appearance seen;
    double range;
    double occluded_t;  // [rad], see below
    double occluded_e;  // [rad], see below
    double depression;  // [rad], the band's centre's (corrected)
    cv::Rect box;       // of the blob and the fragments merged into it [px]
  };
  std::optional<Candidate> best;
  for (size_t a = 0; a < ids.size(); ++a) {
    if (used[a]) continue;
    used[a] = true;
    const Blob& first = blobs[ids[a]];
    Moments mo = first.moments;
    cv::Rect box(first.x0, first.y0, first.x1 - first.x0 + 1, first.y1 - first.y0 + 1);
    Appearance seen = Describe(mo, level_from_cam);
    std::optional<double> range = t.RangeFor(seen.depression);
    std::optional<Appearance> want;  // Predict(*range), once
    if (range && o.merge_width_factor > 0) {
      want = t.Predict(*range);
      const double reach = o.merge_width_factor * std::sqrt(3.0) * want->sigma_t;
      const Eigen::Vector3d dir = mo.sum.normalized();
      bool grew = false;
      for (size_t c = a + 1; c < ids.size(); ++c) {
        if (used[c]) continue;
        const Blob& other = blobs[ids[c]];
        const double angle =
            std::acos(std::clamp(dir.dot(other.moments.sum.normalized()), -1.0, 1.0));
        if (angle > reach) continue;
        used[c] = true;
        mo.Add(other.moments);
        box |= cv::Rect(other.x0, other.y0, other.x1 - other.x0 + 1, other.y1 - other.y0 + 1);
        ++sum->merged;
        grew = true;
      }
      if (grew) {
        seen = Describe(mo, level_from_cam);
        range = t.RangeFor(seen.depression);
        want.reset();
      }
    }
    if (!range || *range < o.min_range || *range > o.max_range) {
      ++sum->rejected_elevation;
      continue;
    }
    if (!want) want = t.Predict(*range);
    const Shape shape = Compare(mo, seen, *want);
    if (!shape.SizeFits(o)) {
      ++sum->rejected_size;
      continue;
    }
    if (!shape.FormFits(o)) {
      ++sum->rejected_shape;
      continue;
    }
    if (!BandFitsBest(k, mo, seen, *want)) {
      ++sum->other_band;
      continue;
    }
    const double area_ratio = shape.area_ratio;
    if (best) {
      ++sum->duplicates;
      if (mo.weight <= best->moments.weight) continue;
    }
    // A band partly hidden (by the object, another robot) is seen off its
    // axis: the centre of its visible part moves by up to half the hidden
    // width, to a side nobody knows. Clean bands fill 0.82..0.96 of the
    // predicted solid angle (edge pixels fall outside the colour range);
    // the fraction hidden beyond kClean of a band of width sqrt(12)
    // sigma_t (a uniform band) becomes a standard deviation of the azimuth.
    constexpr double kClean = 0.9;
    const double hidden = std::max(0.0, 1.0 - area_ratio / kClean);
    const double occluded_t = 0.5 * hidden * std::sqrt(12.0) * want->sigma_t;
    // A collar hidden from below (by the object or a lower body in front;
    // nothing hangs over a collar, so its top edge stays) is seen thinner
    // than predicted, its centre too high and its range too long: the
    // visible part's centre lies (1 - f) H / 2 above the band's, f the
    // visible fraction of the band's angular height H = sqrt(12) sigma_e,
    // widened by a pixel's quantization (a clean band is seen a pixel
    // shorter: its edge pixels fall outside the colour range; at 1024x768
    // that is 0.955 H, at 320x240 beyond 2 m a quarter of H). The depression
    // is corrected by that, twice (H depends on the range), and half the
    // correction kept as a standard deviation. Seen: hidden by the object,
    // f = 0.7, the range 3 cm long. Area hidden beyond what the height
    // explains may be a lower corner (cut diagonally by a nearer edge): it
    // could lift the centre by up to half its share of H, a quarter of it
    // kept as a standard deviation.
    const double pixel_angle = mo.PixelAngle();
    const double pixel2 = pixel_angle * pixel_angle / 12;
    double corrected = *range, depression = seen.depression, occluded_e = 0.0;
    if (t.kind == Detection::Kind::kCollar) {
      double f = 1.0, full = std::sqrt(want->sigma_e * want->sigma_e + pixel2), shift = 0.0;
      for (int it = 0; it < 2; ++it) {
        if (it > 0) {
          const Appearance at = t.Predict(corrected);
          full = std::sqrt(at.sigma_e * at.sigma_e + pixel2);
        }
        const double clean = std::sqrt(12.0) * full - pixel_angle;
        f = clean > 0 ? std::min(1.0, std::sqrt(12.0) * seen.sigma_e / clean) : 1.0;
        const double s = 0.5 * (1.0 - f) * std::sqrt(12.0) * full;
        if (s == 0.0) break;
        const std::optional<double> r = t.RangeFor(seen.depression + s);
        if (!r) break;
        shift = s;
        corrected = *r;
        depression = seen.depression + s;
      }
      const double unexplained = std::max(0.0, 1.0 - area_ratio / (kClean * f));
      occluded_e = std::hypot(0.5 * shift, 0.25 * unexplained * std::sqrt(12.0) * full);
    }
    best = Candidate{mo, seen, corrected, occluded_t, occluded_e, depression, box};
  }
  if (!best) return std::nullopt;

  // The detection: bearing to the axis at mid-band height (the disc's
  // centre for the goal) at the blob's azimuth, range from the model.
  Detection det;
  det.kind = t.kind;
  det.target = t.id;
  const double az = best->seen.azimuth, range = best->range;
  const Eigen::Vector3d aim_in_level(range * std::cos(az), range * std::sin(az), t.AimDz());
  const Eigen::Vector3d bearing = (level_from_cam.transpose() * aim_in_level).normalized();
  Eigen::Vector2d px;
  if (!camera.Project(bearing, &px)) px = best->moments.px_sum / best->moments.pixels;
  // Bearing covariance: centre_sigma_px through the local pixel -> bearing
  // Jacobian, projected onto the plane orthogonal to the bearing (rank 2),
  // plus what the camera's calibration adds there.
  Eigen::Vector3d bu, bv, b0;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  if (camera.Unproject(px, &b0) && camera.Unproject(px + Eigen::Vector2d(1, 0), &bu) &&
      camera.Unproject(px + Eigen::Vector2d(0, 1), &bv)) {
    Eigen::Matrix<double, 3, 2> j;
    j << bu - b0, bv - b0;
    const Eigen::Matrix3d p = Eigen::Matrix3d::Identity() - bearing * bearing.transpose();
    cov = o.centre_sigma_px * o.centre_sigma_px * p * j * j.transpose() * p;
  } else {
    const double s = o.centre_sigma_px * best->moments.PixelAngle();
    cov = s * s * (Eigen::Matrix3d::Identity() - bearing * bearing.transpose());
  }
  cov += CalibrationBearingCovariance(camera, bearing);
  const Eigen::Vector3d b_level = level_from_cam * bearing;
  const Eigen::Vector3d tangent(-std::sin(az), std::cos(az), 0);
  const Eigen::Vector3d across = tangent.cross(b_level).normalized();
  const Eigen::Vector3d tangent_cam = level_from_cam.transpose() * tangent;
  cov += best->occluded_t * best->occluded_t * tangent_cam * tangent_cam.transpose();
  const Eigen::Vector3d across_cam = level_from_cam.transpose() * across;
  cov += best->occluded_e * best->occluded_e * across_cam * across_cam.transpose();
  // range_sigma: the elevation part of that covariance through dR/ddepression.
  const double sigma_dep = std::sqrt(
      std::max(0.0, across.dot(level_from_cam * cov * level_from_cam.transpose() * across)));
  const double dd = 1e-3;
  const double dep = best->depression;
  const double r_lo = t.RangeFor(dep + dd).value_or(range),
               r_hi = t.RangeFor(dep - dd).value_or(range);
  const double d_range_d_dep = (r_hi - r_lo) / (2 * dd);
  det.pixels = {px};
  det.bearings = {bearing};
  det.bearing_covariances = {cov};
  det.range = range;
  det.range_sigma = std::abs(d_range_d_dep) * sigma_dep;
  det.quality = best->moments.pixels;
  ++(t.kind == Detection::Kind::kGoal ? sum->goals : sum->collars);
  if (window) {
    // The blob and the fragments merged into it, grown by the motion allowed
    // between frames, in pixels of the blob's angular size.
    const double pixel_angle = best->moments.PixelAngle();
    const int grow =
        static_cast<int>(std::ceil(o.tracking.margin_deg * kPi / 180 / pixel_angle)) + 2;
    const cv::Rect& b = best->box;
    *window = cv::Rect(b.x - grow, b.y - grow, b.width + 2 * grow, b.height + 2 * grow) & roi;
  }
  return det;
}

void CollarDetector::Impl::SearchWhole(const cv::Mat& bgr, std::vector<Detection>* detections,
                                       CollarDetectorSummary* sum) {
  Classify(bgr, roi, -1, sum);
  Components(roi);
  tracks.clear();
  for (int k = 0; k < static_cast<int>(targets.size()); ++k) {
    Track track{k, {}};
    std::optional<Detection> det = Select(k, sum, &track.window);
    if (!det) continue;
    detections->push_back(*std::move(det));
    tracks.push_back(track);
  }
  frames_since_whole = 0;
}

bool CollarDetector::Impl::SearchWindows(const cv::Mat& bgr, std::vector<Detection>* detections,
                                         CollarDetectorSummary* sum) {
  std::vector<Detection> found;
  std::vector<Track> moved;
  for (const Track& track : tracks) {
    Classify(bgr, track.window, targets[track.target].colour, sum);
    Components(track.window);
    // A blob of the colour on the window's edge may go on outside it: only
    // a whole search sees it as a whole search would.
    for (const Blob& blob : blobs) {
      if (blob.cut) return false;
    }
    Track next{track.target, {}};
    std::optional<Detection> det = Select(track.target, sum, &next.window);
    if (!det) return false;
    found.push_back(*std::move(det));
    moved.push_back(next);
  }
  detections->insert(detections->end(), found.begin(), found.end());
  tracks = std::move(moved);
  ++frames_since_whole;
  return true;
}

bool CollarDetector::Detect(const cv::Mat& bgr, std::vector<Detection>* detections,
                            std::string* error, CollarDetectorSummary* summary) {
  Impl& m = *impl_;
  if (!detections) return Fail(error, "detections: null output vector");
  detections->clear();
  if (bgr.empty()) return Fail(error, "image: empty");
  if (bgr.depth() != CV_8U) return Fail(error, "image: needs 8-bit channels (CV_8UC3, BGR)");
  if (bgr.channels() == 1) {
    return Fail(error, "image: grey (one channel); colour collars need a BGR image (CV_8UC3)");
  }
  if (bgr.channels() != 3) return Fail(error, "image: needs 3 channels, BGR (CV_8UC3)");
  if (bgr.cols != m.camera.width || bgr.rows != m.camera.height) {
    return Fail(error, "image: " + std::to_string(bgr.cols) + " x " + std::to_string(bgr.rows) +
                           " px, but the camera is " + std::to_string(m.camera.width) + " x " +
                           std::to_string(m.camera.height));
  }
  if (GreyOnly(bgr)) {
    return Fail(error,
                "image: grey only (B = G = R at every pixel, a monochrome frame stored as "
                "BGR); colour collars need a colour camera");
  }
  CollarDetectorSummary local;
  CollarDetectorSummary& sum = summary ? *summary : local;
  sum = {};
  const Options::Tracking& tracking = m.options.tracking;
  if (tracking.enabled && !m.tracks.empty() &&
      m.frames_since_whole + 1 < tracking.full_scan_interval) {
    sum.windows = static_cast<int>(m.tracks.size());
    if (m.SearchWindows(bgr, detections, &sum)) {
      sum.whole_search = false;
      return true;
    }
    sum = {};
  }
  m.SearchWhole(bgr, detections, &sum);
  if (!tracking.enabled) m.tracks.clear();
  return true;
}

void CollarDetector::ResetTracking() {
  impl_->tracks.clear();
  impl_->frames_since_whole = 0;
}

namespace {

double Percentile(std::vector<double> v, double p) {
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(p / 100.0 * (v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + i, v.end());
  return v[i];
}

}  // namespace

std::optional<HsvBounds> LearnColour(const cv::Mat& bgr, const cv::Mat& mask,
                                     const LearnColourOptions& o, std::string* error) {
  if (bgr.empty() || bgr.type() != CV_8UC3) {
    return FailNone(error, "learn colour: needs a non-empty BGR image (CV_8UC3)");
  }
  if (mask.type() != CV_8UC1 || mask.size() != bgr.size()) {
    return FailNone(error, "learn colour: the mask must be CV_8UC1 of the image's size");
  }
  if (!(o.low_percentile >= 0 && o.low_percentile < o.high_percentile &&
        o.high_percentile <= 100) ||
      !(o.hue_window > 0 && o.hue_window <= 180) || !(o.min_saturation >= 0) ||
      !(o.min_value >= 0) || !(o.hue_margin >= 0) || !(o.saturation_margin >= 0) ||
      !(o.value_low_fraction >= 0 && o.value_low_fraction <= 1) || o.min_pixels < 1) {
    return FailNone(error, "learn colour: invalid options");
  }
  std::vector<double> hues, sats, vals;
  for (int y = 0; y < bgr.rows; ++y) {
    const uint8_t* row = bgr.ptr<uint8_t>(y);
    const uint8_t* mrow = mask.ptr<uint8_t>(y);
    for (int x = 0; x < bgr.cols; ++x) {
      if (!mrow[x]) continue;
      const RgbColour c{row[3 * x + 2], row[3 * x + 1], row[3 * x]};
      const Eigen::Vector3d hsv = RgbToHsv(c);
      if (hsv[1] < o.min_saturation || hsv[2] < o.min_value) continue;
      hues.push_back(hsv[0]);
      sats.push_back(hsv[1]);
      vals.push_back(hsv[2]);
    }
  }
  if (static_cast<int>(hues.size()) < o.min_pixels) {
    return FailNone(error, "learn colour: only " + std::to_string(hues.size()) +
                               " saturated pixels in the region (need " +
                               std::to_string(o.min_pixels) + ")");
  }
  // The dominant hue: the densest hue_window-wide arc (2-degree steps), then
  // the circular mean of the pixels in it.
  std::vector<int> hist(180, 0);
  for (const double h : hues) ++hist[static_cast<int>(h / 2) % 180];
  const int half = std::max(1, static_cast<int>(o.hue_window / 2 / 2));
  int best_bin = 0, best_count = -1;
  for (int b = 0; b < 180; ++b) {
    int count = 0;
    for (int d = -half; d <= half; ++d) count += hist[(b + d + 180) % 180];
    if (count > best_count) {
      best_count = count;
      best_bin = b;
    }
  }
  const double mode = best_bin * 2 + 1;
  double cx = 0, cy = 0;
  for (const double h : hues) {
    if (std::abs(HueDiff(h, mode)) > o.hue_window) continue;
    cx += std::cos(h / kRadToDeg);
    cy += std::sin(h / kRadToDeg);
  }
  const double centre = WrapHue(std::atan2(cy, cx) * kRadToDeg);
  std::vector<double> offsets, kept_s, kept_v;
  for (size_t i = 0; i < hues.size(); ++i) {
    const double d = HueDiff(hues[i], centre);
    if (std::abs(d) > o.hue_window) continue;
    offsets.push_back(d);
    kept_s.push_back(sats[i]);
    kept_v.push_back(vals[i]);
  }
  if (static_cast<int>(offsets.size()) < o.min_pixels) {
    return FailNone(error, "learn colour: no dominant hue among the region's saturated pixels");
  }
  HsvBounds out;
  const double lo = Percentile(offsets, o.low_percentile) - o.hue_margin;
  const double hi = Percentile(offsets, o.high_percentile) + o.hue_margin;
  out.h_min = WrapHue(centre + lo);
  out.h_max = WrapHue(centre + hi);
  // Edge pixels mixed with the grey body drag the low percentile down: no
  // lower than saturation_fraction of the median.
  out.s_min = std::clamp(std::max(Percentile(kept_s, o.low_percentile) - o.saturation_margin,
                                  o.saturation_fraction * Percentile(kept_s, 50)),
                         0.0, 1.0);
  out.s_max = 1;
  out.v_min = std::clamp(o.value_low_fraction * Percentile(kept_v, o.low_percentile), 0.0, 1.0);
  out.v_max = 1;
  return out;
}

std::optional<HsvBounds> LearnColour(const cv::Mat& bgr, const cv::Rect& region,
                                     const LearnColourOptions& options, std::string* error) {
  if (bgr.empty()) return FailNone(error, "learn colour: empty image");
  const cv::Rect clipped = region & cv::Rect(0, 0, bgr.cols, bgr.rows);
  if (clipped.area() <= 0) {
    return FailNone(error, "learn colour: the region lies outside the image");
  }
  cv::Mat mask(bgr.rows, bgr.cols, CV_8UC1, cv::Scalar(0));
  mask(clipped).setTo(255);
  return LearnColour(bgr, mask, options, error);
}

}  // namespace corral
