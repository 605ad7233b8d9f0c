// AprilTag detection on virtual perspective views of an omnidirectional image.
#include "corral/perception/tag_detector.h"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <numbers>
#include <opencv2/imgproc.hpp>
#include <thread>
#include <utility>

#include "grey_level.h"
#include "shared_tables.h"
#include "view_resample.h"

namespace corral {
namespace {

constexpr double kDegree = std::numbers::pi / 180;

// The camera's pixel of a point and d_px_d_p; false outside its valid region.
bool ProjectWithJacobian(const Camera& camera, const Eigen::Vector3d& point_in_cam,
                         Eigen::Vector2d* px, Eigen::Matrix<double, 2, 3>* d_px_d_p) {
  return std::visit([&](const auto& m) { return m.Project(point_in_cam, px, d_px_d_p); },
                    camera.model);
}

bool InImage(const Camera& camera, const Eigen::Vector2d& px) {
  return px.x() >= -0.5 && px.y() >= -0.5 && px.x() <= camera.width - 0.5 &&
         px.y() <= camera.height - 0.5;
}

// An orthonormal basis (columns) of the plane orthogonal to the unit vector b.
Eigen::Matrix<double, 3, 2> TangentBasis(const Eigen::Vector3d& b) {
  const Eigen::Vector3d helper =
      std::abs(b.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  Eigen::Matrix<double, 3, 2> t;
  t.col(0) = b.cross(helper).normalized();
  t.col(1) = b.cross(t.col(0));
  return t;
}

// The camera's finest angular resolution at a bearing [pixel / rad]: the
// larger singular value of the projection restricted to the tangent plane.
// Nothing where the bearing does not project into the image.
std::optional<double> Resolution(const Camera& camera, const Eigen::Vector3d& bearing) {
  Eigen::Vector2d px;
  Eigen::Matrix<double, 2, 3> d_px_d_p;
  if (!ProjectWithJacobian(camera, bearing, &px, &d_px_d_p) || !InImage(camera, px)) {
    return std::nullopt;
  }
  const Eigen::Matrix2d a = d_px_d_p * TangentBasis(bearing);
  // Largest singular value of a 2x2 matrix from the eigenvalues of a^T a.
  const Eigen::Matrix2d ata = a.transpose() * a;
  const double half_trace = 0.5 * ata.trace();
  const double disc = std::sqrt(std::max(0.0, half_trace * half_trace - ata.determinant()));
  return std::sqrt(half_trace + disc);
}

// The rotation cam_from_view of a view along the unit axis, its image y
// toward the optical axis (MakeView).
Eigen::Matrix3d ViewFrame(const Eigen::Vector3d& axis) {
  Eigen::Vector3d down = Eigen::Vector3d::UnitZ() - axis.z() * axis;
  if (down.norm() < 1e-6) down = Eigen::Vector3d::UnitY() - axis.y() * axis;  // along the axis
  Eigen::Matrix3d r;
  r.col(1) = down.normalized();
  r.col(2) = axis;
  r.col(0) = r.col(1).cross(axis);
  return r;
}

// The axis of view i of a ring (camera frame).
Eigen::Vector3d RingAxis(const TagDetector::Options::Ring& ring, int i) {
  const double tilt = ring.tilt_deg * kDegree;
  const double azimuth = 2 * std::numbers::pi * (i + ring.phase) / ring.count;
  return {std::cos(tilt) * std::cos(azimuth), std::cos(tilt) * std::sin(azimuth), std::sin(tilt)};
}

// A view of the given fields of view [rad] along the unit axis (camera
// frame), image y toward the optical axis (down for a down-looking camera),
// with the focal length at which its coarsest resolution, f cos(alpha) at
// angle alpha from its axis, matches the camera's finest over the view,
// times `scale` and at most max_density [pixel / rad] (0: no cap).
// Nothing when no part of it is seen by the camera.
std::optional<TagView> MakeView(const Camera& camera, const Eigen::Vector3d& axis,
                                double horizontal_fov, double vertical_fov, double scale,
                                double max_density) {
  TagView view;
  view.cam_from_view = ViewFrame(axis);
  const double tx = std::tan(horizontal_fov / 2), ty = std::tan(vertical_fov / 2);
  double f = 0;
  constexpr int kSamples = 16;
  for (int i = 0; i <= kSamples; ++i) {
    for (int j = 0; j <= kSamples; ++j) {
      const Eigen::Vector3d ray(tx * (2.0 * i / kSamples - 1), ty * (2.0 * j / kSamples - 1), 1);
      const std::optional<double> res = Resolution(camera, (view.cam_from_view * ray).normalized());
      if (res) f = std::max(f, *res / ray.norm());  // ray.norm() = 1 / cos(alpha)
    }
  }
  if (!(f > 0)) return std::nullopt;
  f *= scale;
  if (max_density > 0) f = std::min(f, max_density);
  view.fu = view.fv = f;
  view.width = static_cast<int>(std::ceil(2 * f * tx));
  view.height = static_cast<int>(std::ceil(2 * f * ty));
  view.cu = (view.width - 1) / 2.0;
  view.cv = (view.height - 1) / 2.0;
  return view;
}

// The library's quad_decimate for a view of focal length f [pixel] to find
// quads at about quad_resolution [pixel / rad] (0: none), at least
// `least`: f / quad_resolution rounded down to a factor the library
// supports (1.5 or an integer, at most 4).
float QuadDecimate(double f, double quad_resolution, float least) {
  if (!(quad_resolution > 0)) return least;
  const double ratio = f / quad_resolution;
  const float factor = ratio >= 2     ? static_cast<float>(std::min(4.0, std::floor(ratio)))
                       : ratio >= 1.5 ? 1.5f
                                      : 1.0f;
  return std::max(factor, least);
}

// The camera's pixel seen by each view pixel, resampled bilinearly as
// cv::remap does with its fixed-point maps (convertMaps to CV_16SC2, 1/32
// pixel, INTER_LINEAR, BORDER_CONSTANT black), to the same grey levels: the
// grey image's index of the pixel's 2 x 2 neighbourhood and the lower right
// neighbour's weights fx | fy << 8 [1/32]. A neighbourhood that leaves the
// image goes to the view's edge list with its four neighbours (index -1:
// outside, black); pixels the camera does not see get offset -1 (black).
void BuildTables(const Camera& camera, const TagView& view, int tile, std::vector<int32_t>* offset,
                 std::vector<uint16_t>* weight, std::vector<EdgePixel>* edges,
                 std::vector<cv::Rect>* source, int* source_cols) {
  offset->assign(static_cast<size_t>(view.width) * view.height, -1);
  weight->assign(offset->size(), 0);
  edges->clear();
  *source_cols = (view.width + tile - 1) / tile;
  source->assign(static_cast<size_t>(*source_cols) * ((view.height + tile - 1) / tile), cv::Rect());
  const cv::Rect image(0, 0, camera.width, camera.height);
  // The grey pixels (x, y) .. (x + w - 1, y + h - 1) join view pixel (u, v)'s tile.
  auto reads = [&](int u, int v, int x, int y, int w, int h) {
    cv::Rect& r = (*source)[static_cast<size_t>(v / tile) * *source_cols + u / tile];
    const cv::Rect pixels = cv::Rect(x, y, w, h) & image;
    r = r.empty() ? pixels : r | pixels;
  };
  for (int v = 0; v < view.height; ++v) {
    for (int u = 0; u < view.width; ++u) {
      const Eigen::Vector3d ray((u - view.cu) / view.fu, (v - view.cv) / view.fv, 1);
      Eigen::Vector2d px;
      if (!camera.Project(view.cam_from_view * ray, &px) || !InImage(camera, px)) continue;
      // As convertMaps: the float map rounded to 1/32 pixel.
      const long ix = std::lrint(static_cast<float>(px.x()) * 32.0f);
      const long iy = std::lrint(static_cast<float>(px.y()) * 32.0f);
      const int x0 = static_cast<int>(ix >> 5), y0 = static_cast<int>(iy >> 5);
      const int fx = static_cast<int>(ix & 31), fy = static_cast<int>(iy & 31);
      const int k = v * view.width + u;
      const bool inside = x0 >= 0 && y0 >= 0 && x0 + 1 < camera.width && y0 + 1 < camera.height;
      if (inside) {
        (*offset)[k] = y0 * camera.width + x0;
        (*weight)[k] = static_cast<uint16_t>(fx | fy << 8);
        reads(u, v, x0, y0, 2, 2);
        continue;
      }
      EdgePixel e;
      e.index = k;
      for (int n = 0; n < 4; ++n) {
        const int x = x0 + (n & 1), y = y0 + (n >> 1);
        const bool inside = x >= 0 && y >= 0 && x < camera.width && y < camera.height;
        e.neighbour[n] = inside ? y * camera.width + x : -1;
        if (inside) reads(u, v, x, y, 1, 1);
        e.weight[n] = static_cast<int16_t>(((n & 1) ? fx : 32 - fx) * ((n >> 1) ? fy : 32 - fy));
      }
      edges->push_back(e);
    }
  }
}

// The library's threshold tiles (4 quad pixels) in view pixels: windows
// aligned to them see the same tiles, and so the same quads, as the view.
int TileGrid(float quad_decimate) { return static_cast<int>(std::lround(4 * quad_decimate)); }

// Bilinear grey level at (x, y) (pixel centres at integers); nothing
// outside the image.
std::optional<double> Sample(const cv::Mat& gray, double x, double y) {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= gray.cols || y0 + 1 >= gray.rows) return std::nullopt;
  const double ax = x - x0, ay = y - y0;
  const uint8_t* r0 = gray.ptr<uint8_t>(y0);
  const uint8_t* r1 = gray.ptr<uint8_t>(y0 + 1);
  return (1 - ay) * ((1 - ax) * r0[x0] + ax * r0[x0 + 1]) +
         ay * ((1 - ax) * r1[x0] + ax * r1[x0 + 1]);
}

// The tag's contrast in the image it was found in [grey levels]: the mean
// of the white ring just outside its black square minus that of the black
// border bit, both sampled half a bit from the square's edge along the
// middle of each side (tag coordinates: the square spans [-1, 1]^2, a bit is
// 2 / border_bits wide). Nothing when too few samples fall in the image.
std::optional<double> TagContrast(const cv::Mat& gray, const LibraryTag& tag, int border_bits) {
  // Tag coordinates of the library's corners (apriltag_detection_t::p).
  const cv::Point2f square[4] = {{-1, 1}, {1, 1}, {1, -1}, {-1, -1}};
  cv::Point2f corners[4];
  for (int m = 0; m < 4; ++m) {
    corners[m] = cv::Point2f(static_cast<float>(tag.corners_px[m].x() - 0.5),
                             static_cast<float>(tag.corners_px[m].y() - 0.5));
  }
  const cv::Matx33d h = cv::getPerspectiveTransform(square, corners);
  double white = 0, black = 0;
  int white_n = 0, black_n = 0;
  const double half_bit = 1.0 / border_bits;
  constexpr int kPerSide = 6;
  for (int side = 0; side < 4; ++side) {
    for (int i = 0; i < kPerSide; ++i) {
      const double t = -0.6 + 1.2 * i / (kPerSide - 1);  // along the side, clear of the corners
      for (const double r : {1 + half_bit, 1 - half_bit}) {
        const double x = side == 0 ? t : side == 1 ? r : side == 2 ? t : -r;
        const double y = side == 0 ? r : side == 1 ? t : side == 2 ? -r : t;
        const cv::Vec3d p = h * cv::Vec3d(x, y, 1);
        if (!(p[2] > 0)) continue;
        const std::optional<double> g = Sample(gray, p[0] / p[2], p[1] / p[2]);
        if (!g) continue;
        if (r > 1) {
          white += *g;
          ++white_n;
        } else {
          black += *g;
          ++black_n;
        }
      }
    }
  }
  if (white_n < kPerSide || black_n < kPerSide) return std::nullopt;
  return white / white_n - black / black_n;
}

bool IsDistortionFree(const PinholeRadtanCamera<double>& pinhole) {
  return pinhole.params().tail<4>().isZero();
}

// A tag before deduplication.
struct Candidate {
  Detection detection;
  Eigen::Vector3d centre;  // unit bearing of the corners' mean direction
  double size = 0;         // largest angle between two corners [rad]
  double off_axis = 0;     // angle of the centre from its view's axis [rad]
  int view = -1;           // index into views_, -1 the image itself
  int window = 0;          // which library call of its view found it
};

// The angle of a unit bearing (camera frame) from the view's axis [rad].
double OffAxis(const TagView& view, const Eigen::Vector3d& bearing) {
  return std::acos(std::clamp(bearing.dot(view.cam_from_view.col(2)), -1.0, 1.0));
}

// A bound on the angle between the centres two views give one tag [rad]:
// their corners differ by the views' resampling and the library's fit, a
// pixel or two of a view.
constexpr double kViewTie = 0.02;

// How far the unit bearing lies inside a view of half-widths tan_x, tan_y
// (tangents of half its fields of view) turned by cam_from_view: the least
// angle between the bearing and the planes of the view's four edges [rad],
// negative outside. A cap of directions of angular radius r around the
// bearing lies whole in the view iff this is >= r.
double ViewMargin(const Eigen::Matrix3d& cam_from_view, double tan_x, double tan_y,
                  const Eigen::Vector3d& bearing) {
  const Eigen::Vector3d p = cam_from_view.transpose() * bearing;
  if (!(p.z() > 0)) return -std::numbers::pi;
  // Inward unit normals of the planes x = +-tan_x z and y = +-tan_y z.
  const double nx = 1 / std::hypot(1.0, tan_x), ny = 1 / std::hypot(1.0, tan_y);
  const double m = std::min({(tan_x * p.z() - p.x()) * nx, (tan_x * p.z() + p.x()) * nx,
                             (tan_y * p.z() - p.y()) * ny, (tan_y * p.z() + p.y()) * ny});
  return std::asin(std::clamp(m, -1.0, 1.0));
}

// The largest polar angle [deg] up to which every direction from polar
// angle `from` on keeps `margin` [rad] inside one of the ring's views,
// scanned at 0.5 deg steps and checked at 1 deg steps of azimuth between
// the axes of two neighbouring views (the others are farther), up to
// `limit`; nothing when the direction at `from` does not.
std::optional<double> RingReach(const TagDetector::Options::Ring& ring, double from, double limit,
                                double margin) {
  const Eigen::Vector3d a0 = RingAxis(ring, 0), a1 = RingAxis(ring, ring.count > 1 ? 1 : 0);
  const Eigen::Matrix3d r0 = ViewFrame(a0), r1 = ViewFrame(a1);
  const double tx = std::tan(ring.horizontal_fov_deg * kDegree / 2);
  const double ty = std::tan(ring.vertical_fov_deg * kDegree / 2);
  const double az0 = std::atan2(a0.y(), a0.x());
  const double step = 2 * std::numbers::pi / ring.count;
  const int n_azimuth = std::max(1, static_cast<int>(std::ceil(step / kDegree)));
  std::optional<double> reach;
  for (double polar = from; polar <= limit + 1e-9; polar += 0.5) {
    const double st = std::sin(polar * kDegree), ct = std::cos(polar * kDegree);
    for (int k = 0; k <= n_azimuth; ++k) {
      const double az = az0 + step * k / n_azimuth;
      const Eigen::Vector3d b(st * std::cos(az), st * std::sin(az), ct);
      if (std::max(ViewMargin(r0, tx, ty, b), ViewMargin(r1, tx, ty, b)) < margin) return reach;
    }
    reach = polar;
  }
  return reach;
}

}  // namespace

double MaxRayAngle(const Camera& camera) {
  double widest = 0;
  auto consider = [&](int u, int v) {
    const Eigen::Vector2d px(u, v);
    Eigen::Vector3d bearing;
    Eigen::Vector2d back;
    if (!camera.Unproject(px, &bearing) || !camera.Project(bearing, &back) ||
        !((back - px).norm() <= 0.01)) {
      return;
    }
    widest = std::max(widest, std::acos(std::clamp(bearing.normalized().z(), -1.0, 1.0)));
  };
  for (int v = 0; v < camera.height; v += 4) {
    for (int u = 0; u < camera.width; u += 4) consider(u, v);
  }
  for (int u = 0; u < camera.width; ++u) {
    consider(u, 0);
    consider(u, camera.height - 1);
  }
  for (int v = 0; v < camera.height; ++v) {
    consider(0, v);
    consider(camera.width - 1, v);
  }
  return widest;
}

std::vector<TagDetector::Options::Ring> TagDetector::Options::DownLookingRings(double height) {
  constexpr double kDefaultHeight = 0.45, kTagCentre = 0.125;  // [m]
  std::vector<Ring> rings = DefaultRings();
  const double scale = (height - kTagCentre) / (kDefaultHeight - kTagCentre);
  if (scale == 1) return rings;
  auto map = [scale](double deg) { return std::atan(std::tan(deg * kDegree) * scale) / kDegree; };
  for (Ring& r : rings) {
    const double upper = map(r.tilt_deg - r.vertical_fov_deg / 2);
    const double lower = map(r.tilt_deg + r.vertical_fov_deg / 2);
    r.tilt_deg = (upper + lower) / 2;
    r.vertical_fov_deg = lower - upper;
  }
  return rings;
}

std::vector<TagDetector::Options::Ring> TagDetector::Options::FieldOfViewRings(
    const Camera& camera) {
  constexpr double kCentreFov = 70, kRingFov = 60;  // [deg]
  const double margin = kFieldOfViewTagDeg / 2 * kDegree;
  const double widest = MaxRayAngle(camera) / kDegree;
  std::vector<Ring> rings = {{1, kCentreFov, kCentreFov, 90, 1, 0, 0, 0}};
  // The polar angle up to which every direction is held [deg]: the central
  // view's inscribed cone less the margin.
  double held = kCentreFov / 2 - kFieldOfViewTagDeg / 2;
  const int least = static_cast<int>(std::ceil(360 / kRingFov));
  // Directions within the margin of the widest ray show no whole tag.
  while (held < widest - kFieldOfViewTagDeg / 2 && rings.size() < 8) {
    std::optional<Ring> best;
    double best_reach = held, best_rate = 0;
    for (int count = least; count <= least + 8; ++count) {
      for (double polar = held + kRingFov / 2; polar > held; polar -= 1) {
        const Ring ring{count, kRingFov, kRingFov, 90 - polar, 1, 0, 0, 0};
        const std::optional<double> reach = RingReach(ring, held, 180, margin);
        if (!reach || *reach <= held) continue;
        const double rate = (*reach - held) / count;
        if (rate > best_rate) {
          best = ring;
          best_reach = *reach;
          best_rate = rate;
        }
      }
    }
    if (!best) break;
    rings.push_back(*best);
    held = best_reach;
  }
  return rings;
}

std::vector<TagDetector::Options::Ring> RingsForMount(
    const Camera& camera, const std::optional<Eigen::Isometry3d>& robot_from_camera) {
  constexpr double kTagTop = 0.2;                  // [m]
  const double kDownCos = std::cos(25 * kDegree);  // [1]
  if (robot_from_camera) {
    const Eigen::Vector3d optical_axis = robot_from_camera->linear().col(2);
    const double height = robot_from_camera->translation().z();
    if (optical_axis.z() <= -kDownCos && height > kTagTop) {
      return TagDetector::Options::DownLookingRings(height);
    }
  }
  return TagDetector::Options::FieldOfViewRings(camera);
}

Eigen::Matrix3d BearingCovariance(const Eigen::Vector3d& bearing,
                                  const Eigen::Matrix<double, 2, 3>& d_px_d_p, double pixel_sigma) {
  return BearingCovariance(
      bearing, d_px_d_p, Eigen::Matrix2d(pixel_sigma * pixel_sigma * Eigen::Matrix2d::Identity()));
}

Eigen::Matrix3d BearingCovariance(const Eigen::Vector3d& bearing,
                                  const Eigen::Matrix<double, 2, 3>& d_px_d_p,
                                  const Eigen::Matrix2d& pixel_covariance) {
  const Eigen::Matrix<double, 3, 2> t = TangentBasis(bearing);
  const Eigen::Matrix2d a = d_px_d_p * t;
  const Eigen::Matrix<double, 3, 2> d_b_d_px = t * a.inverse();
  return d_b_d_px * pixel_covariance * d_b_d_px.transpose();
}

Eigen::Matrix3d CalibrationBearingCovariance(const Camera& camera, const Eigen::Vector3d& bearing) {
  Eigen::Matrix2d pixel_covariance;
  Eigen::Matrix<double, 2, 3> d_px_d_p;
  if (!CalibrationPixelCovariance(camera, bearing, &pixel_covariance, &d_px_d_p)) {
    return Eigen::Matrix3d::Zero();
  }
  return BearingCovariance(bearing, d_px_d_p, pixel_covariance);
}

Eigen::Matrix3d DetectionBearingCovariance(const Camera& camera, const Eigen::Vector3d& bearing,
                                           const Eigen::Matrix<double, 2, 3>& d_px_d_p,
                                           double pixel_sigma) {
  return BearingCovariance(bearing, d_px_d_p, pixel_sigma) +
         CalibrationBearingCovariance(camera, bearing);
}

std::vector<TagDetector::Options::Ring> TagDetector::Options::DefaultRings() {
  return {{8, 58, 28, 12, 1.05, 220, 0, 0}, {7, 80, 70, 46, 1, 143, 0.5, 143}};
}

bool TagDetector::Options::IsValid(std::string* error) const {
  auto fail = [&](const std::string& why) {
    *error = why;
    return false;
  };
  if (!AprilTagLibrary::FamilySupported(family) || family.rfind("tag", 0) != 0) {
    return fail("unsupported tag family '" + family + "' (tag36h11, tag25h9 or tag16h5)");
  }
  if (!(min_decision_margin >= 0)) return fail("min_decision_margin must be >= 0");
  if (!(min_relative_margin >= 0 && min_relative_margin < 1)) {
    return fail("min_relative_margin must lie in [0, 1)");
  }
  if (!(relative_white_black_diff >= 0 && relative_white_black_diff < 1)) {
    return fail("relative_white_black_diff must lie in [0, 1)");
  }
  if (rings.empty()) return fail("rings: at least one ring of views");
  for (size_t i = 0; i < rings.size(); ++i) {
    const Ring& r = rings[i];
    const std::string name = "rings[" + std::to_string(i) + "].";
    if (r.count < 1 || r.count > 64) return fail(name + "count must lie in 1..64");
    if (!(r.horizontal_fov_deg > 0 && r.horizontal_fov_deg < 150) ||
        !(r.vertical_fov_deg > 0 && r.vertical_fov_deg < 150)) {
      return fail(name + "horizontal_fov_deg and vertical_fov_deg must lie in (0, 150) deg");
    }
    if (!(r.tilt_deg >= -90 && r.tilt_deg <= 90)) {
      return fail(name + "tilt_deg must lie in [-90, 90]");
    }
    if (std::abs(r.tilt_deg) == 90) {
      if (r.count != 1) return fail(name + "count must be 1 along the optical axis (tilt_deg 90)");
    } else if (r.count * r.horizontal_fov_deg < 360) {
      return fail(name + "count * horizontal_fov_deg must cover 360 deg");
    }
    if (!(r.resolution >= 0.25 && r.resolution <= 4)) {
      return fail(name + "resolution must lie in [0.25, 4]");
    }
    if (!(r.quad_resolution >= 0)) return fail(name + "quad_resolution must be >= 0");
    if (!(r.phase >= 0 && r.phase < 1)) return fail(name + "phase must lie in [0, 1)");
    if (!(r.max_density >= 0 && std::isfinite(r.max_density))) {
      return fail(name + "max_density must be >= 0 (0: none)");
    }
  }
  if (view_threads < 1 || view_threads > 64) return fail("view_threads must lie in 1..64");
  if (!(pixel_sigma > 0) || !std::isfinite(pixel_sigma)) return fail("pixel_sigma must be > 0");
  if (!(max_refine_px > 0)) return fail("max_refine_px must be > 0");
  if (tracking.full_scan_interval < 1) return fail("tracking.full_scan_interval must be >= 1");
  if (!(tracking.margin_deg >= 0 && tracking.margin_deg <= 90) ||
      !(tracking.margin_tag >= 0 && tracking.margin_tag <= 10)) {
    return fail("tracking margins must lie in [0, 90] deg and [0, 10] tag sizes");
  }
  if (!(tracking.keep_lost >= 0 && tracking.keep_lost <= tracking.full_scan_interval)) {
    return fail("tracking.keep_lost must lie in 0..tracking.full_scan_interval");
  }
  return library.IsValid(error);
}

std::optional<TagDetector> TagDetector::Create(const Camera& camera, const Options& options,
                                               std::string* error) {
  if (!options.IsValid(error)) return std::nullopt;
  if (camera.width <= 0 || camera.height <= 0) {
    *error = "the camera needs its image size";
    return std::nullopt;
  }
  if (!ParamsValid(camera.model, error)) return std::nullopt;
  std::optional<AprilTagLibrary> library =
      AprilTagLibrary::Create(options.family, options.library, error);
  if (!library) return std::nullopt;

  std::vector<TagView> views;
  if (const auto* pinhole = std::get_if<PinholeRadtanCamera<double>>(&camera.model)) {
    if (options.rectify && !IsDistortionFree(*pinhole)) {
      const auto& p = pinhole->params();
      views.push_back({Eigen::Matrix3d::Identity(), p[0], p[1], p[2], p[3], camera.width,
                       camera.height, options.library.quad_decimate, options.library.refine_edges});
    }
  } else if (options.rectify) {
    for (const Options::Ring& ring : options.rings) {
      for (int i = 0; i < ring.count; ++i) {
        std::optional<TagView> view =
            MakeView(camera, RingAxis(ring, i), ring.horizontal_fov_deg * kDegree,
                     ring.vertical_fov_deg * kDegree, ring.resolution, ring.max_density);
        if (!view) continue;
        view->quad_decimate =
            QuadDecimate(view->fu, ring.quad_resolution, options.library.quad_decimate);
        view->refine_edges = options.library.refine_edges || view->quad_decimate > 1;
        views.push_back(*view);
      }
    }
    if (views.empty()) {
      *error = "no view is seen by the camera (check the rings' tilt_deg)";
      return std::nullopt;
    }
  }
  // The resampling tables depend on the camera and the views alone.
  static internal::SharedTables<std::vector<Tables>> shared;
  internal::TableKey key;
  key.Add(camera);
  for (const TagView& v : views) {
    key.AddAll(v.cam_from_view).Add(v.fu).Add(v.fv).Add(v.cu).Add(v.cv).Add(v.width).Add(v.height);
  }
  std::shared_ptr<const std::vector<Tables>> tables = shared.Get(key, [&] {
    auto built = std::make_shared<std::vector<Tables>>(views.size());
    for (size_t i = 0; i < views.size(); ++i) {
      Tables& t = (*built)[i];
      BuildTables(camera, views[i], kSourceTile, &t.offset, &t.weight, &t.edges, &t.source,
                  &t.source_cols);
    }
    return std::shared_ptr<const std::vector<Tables>>(std::move(built));
  });
  std::vector<int32_t> spread_samples;
  for (size_t i = 0; i < views.size(); ++i) {
    for (int v = 4; v < views[i].height; v += 8) {
      for (int u = 4; u < views[i].width; u += 8) {
        const int32_t o = (*tables)[i].offset[static_cast<size_t>(v) * views[i].width + u];
        if (o >= 0) spread_samples.push_back(o);
      }
    }
  }
  for (int v = 4; views.empty() && v < camera.height; v += 8) {
    for (int u = 4; u < camera.width; u += 8) spread_samples.push_back(v * camera.width + u);
  }
  // In memory order: the histogram does not depend on it, the reads stream.
  std::sort(spread_samples.begin(), spread_samples.end());
  // The image itself is one search: no helper threads.
  std::vector<AprilTagLibrary> helpers;
  for (int t = 1; t < options.view_threads && views.size() > 1; ++t) {
    helpers.push_back(library->Share());
  }
  return TagDetector(camera, options, std::move(*library), std::move(helpers), std::move(views),
                     std::move(tables), std::move(spread_samples));
}

TagDetector TagDetector::Twin(const Options::Tracking& tracking) const {
  Options options = options_;
  options.tracking = tracking;
  std::vector<AprilTagLibrary> helpers;
  for (const AprilTagLibrary& h : helpers_) helpers.push_back(h.Share());
  return TagDetector(camera_, options, library_.Share(), std::move(helpers), views_, tables_,
                     spread_samples_);
}

TagDetector::TagDetector(const Camera& camera, const Options& options, AprilTagLibrary library,
                         std::vector<AprilTagLibrary> helpers, std::vector<TagView> views,
                         std::shared_ptr<const std::vector<Tables>> tables,
                         std::vector<int32_t> spread_samples)
    : camera_(camera),
      options_(options),
      library_(std::move(library)),
      helpers_(std::move(helpers)),
      views_(std::move(views)),
      tables_(std::move(tables)),
      spread_samples_(std::move(spread_samples)) {}
TagDetector::TagDetector(TagDetector&&) noexcept = default;
TagDetector& TagDetector::operator=(TagDetector&&) noexcept = default;
TagDetector::~TagDetector() = default;

std::optional<TagDetector::Rectified> TagDetector::Rectify(const cv::Mat& image,
                                                           std::string* error) const {
  Rectified out;
  cv::Mat gray_buffer;
  std::vector<uint16_t> pairs;
  if (!RectifyInto(image, &gray_buffer, &pairs, &out, error)) return std::nullopt;
  return out;
}

bool TagDetector::Valid(const cv::Mat& image, std::string* error) const {
  if (image.empty()) {
    *error = "empty image";
    return false;
  }
  if (image.depth() != CV_8U ||
      (image.channels() != 1 && image.channels() != 3 && image.channels() != 4)) {
    *error = "expected an 8-bit grey, BGR or BGRA image (CV_8UC1, CV_8UC3, CV_8UC4), got type " +
             std::to_string(image.type());
    return false;
  }
  if (image.cols != camera_.width || image.rows != camera_.height) {
    *error = "image is " + std::to_string(image.cols) + "x" + std::to_string(image.rows) +
             ", the camera's " + std::to_string(camera_.width) + "x" +
             std::to_string(camera_.height);
    return false;
  }
  return true;
}

bool TagDetector::Gray(const cv::Mat& image, cv::Mat* gray_buffer, cv::Mat* gray,
                       std::string* error) const {
  if (!Valid(image, error)) return false;
  if (image.channels() == 1 && image.isContinuous()) {
    *gray = image;
    return true;
  }
  if (image.channels() == 1) {
    image.copyTo(*gray_buffer);
  } else {
    cv::cvtColor(image, *gray_buffer,
                 image.channels() == 3 ? cv::COLOR_BGR2GRAY : cv::COLOR_BGRA2GRAY);
  }
  *gray = *gray_buffer;
  return true;
}

void TagDetector::MakePairs(const cv::Mat& gray, const cv::Rect& rect,
                            std::vector<uint16_t>* pairs) {
  pairs->resize(gray.total());
  for (int y = rect.y; y < rect.br().y; ++y) {
    if (y + 1 == rect.br().y && y + 1 < gray.rows) break;
    internal::MakePairRow(gray.ptr<uint8_t>(y) + rect.x,
                          y + 1 < gray.rows ? gray.ptr<uint8_t>(y + 1) + rect.x : nullptr,
                          rect.width, pairs->data() + static_cast<size_t>(y) * gray.cols + rect.x);
  }
}

void TagDetector::Resample(const cv::Mat& gray, const std::vector<uint16_t>& pairs, size_t i,
                           const cv::Rect& rect, cv::Mat* view) const {
  const TagView& v = views_[i];
  view->create(v.height, v.width, CV_8UC1);
  const Tables& t = (*tables_)[i];
  for (int y = rect.y; y < rect.y + rect.height; ++y) {
    const size_t k = static_cast<size_t>(y) * v.width + rect.x;
    internal::ResampleRow(pairs.data(), &t.offset[k], &t.weight[k], rect.width,
                          view->ptr<uint8_t>(y) + rect.x);
  }
  for (const EdgePixel& e : t.edges) {
    const int u = e.index % v.width, w = e.index / v.width;
    if (!rect.contains(cv::Point(u, w))) continue;
    int sum = 0;
    for (int n = 0; n < 4; ++n) {
      if (e.neighbour[n] >= 0) sum += gray.data[e.neighbour[n]] * e.weight[n];
    }
    view->at<uint8_t>(w, u) = static_cast<uint8_t>((sum + 512) >> 10);
  }
}

bool TagDetector::RectifyInto(const cv::Mat& image, cv::Mat* gray_buffer,
                              std::vector<uint16_t>* pairs, Rectified* out,
                              std::string* error) const {
  if (!Gray(image, gray_buffer, &out->gray, error)) return false;
  out->views.resize(views_.size());
  if (!views_.empty()) MakePairs(out->gray, cv::Rect(0, 0, image.cols, image.rows), pairs);
  for (size_t i = 0; i < views_.size(); ++i) {
    Resample(out->gray, *pairs, i, cv::Rect(0, 0, views_[i].width, views_[i].height),
             &out->views[i]);
  }
  return true;
}

cv::Rect TagDetector::SourceRect(size_t i, const cv::Rect& rect) const {
  const Tables& t = (*tables_)[i];
  cv::Rect source;
  for (int ty = rect.y / kSourceTile; ty <= (rect.br().y - 1) / kSourceTile; ++ty) {
    for (int tx = rect.x / kSourceTile; tx <= (rect.br().x - 1) / kSourceTile; ++tx) {
      const cv::Rect& r = t.source[static_cast<size_t>(ty) * t.source_cols + tx];
      if (!r.empty()) source = source.empty() ? r : source | r;
    }
  }
  return source;
}

void TagDetector::ResetTracking() {
  tracked_.clear();
  expected_.reset();
  frames_since_full_ = 0;
}

void TagDetector::Expect(std::vector<ExpectedTag> tags) {
  if (!options_.tracking.enabled) return;
  std::vector<Tracked> expected;
  for (const ExpectedTag& e : tags) {
    std::array<Eigen::Vector3d, 4> bearings;
    for (int m = 0; m < 4; ++m) bearings[m] = e.bearings[m].normalized();
    Tracked t = MakeTracked(e.id, bearings.data());
    t.extra = std::max(0.0, e.margin);
    expected.push_back(t);
  }
  expected_ = std::move(expected);
}

// Beyond 60 deg a window covers its whole view anyway (the views are at
// most 90 deg wide), and tan stays finite.
double TagDetector::Tracked::Margin(double margin_deg) const {
  return std::min(margin_deg * (missed + 1), 60.0) * kDegree + extra;
}

TagDetector::Tracked TagDetector::MakeTracked(const Detection& d) {
  return MakeTracked(d.target, d.bearings.data());
}

TagDetector::Tracked TagDetector::MakeTracked(int id, const Eigen::Vector3d* bearings) {
  Tracked t;
  t.id = id;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (int m = 0; m < 4; ++m) {
    t.bearings[m] = bearings[m];
    sum += bearings[m];
  }
  t.centre = sum.normalized();
  for (int a = 0; a < 4; ++a) {
    for (int b = a + 1; b < 4; ++b) {
      t.size = std::max(t.size, std::acos(std::clamp(t.bearings[a].dot(t.bearings[b]), -1.0, 1.0)));
    }
  }
  return t;
}

void TagDetector::Track(const std::vector<Detection>& tags) {
  if (!options_.tracking.enabled) return;
  const size_t known = tracked_.size();
  for (const Detection& d : tags) {
    if (d.kind != Detection::Kind::kTag || d.bearings.size() != 4) continue;
    const Tracked t = MakeTracked(d);
    const auto same = std::find_if(
        tracked_.begin(), tracked_.begin() + static_cast<std::ptrdiff_t>(known),
        [&](const Tracked& k) {
          return k.id == t.id && std::acos(std::clamp(k.centre.dot(t.centre), -1.0, 1.0)) <
                                     0.5 * std::min(k.size, t.size);
        });
    if (same == tracked_.begin() + static_cast<std::ptrdiff_t>(known)) {
      tracked_.push_back(t);
    } else if (same->missed > 0) {
      *same = t;
    }
  }
}

int TagDetector::WhiteBlackDiff(const cv::Mat& image) const {
  const int least = options_.library.min_white_black_diff;
  if (!(options_.relative_white_black_diff > 0)) return least;
  std::array<int, 256> histogram{};
  // The samples lie all over the frame, mostly one to a cache line, so the
  // loop waits on memory: the pixel kAhead samples on is fetched meanwhile.
  constexpr size_t kAhead = 64;
  const uint8_t* data = image.data;
  const size_t channels = static_cast<size_t>(image.channels()), n = spread_samples_.size();
  const auto pixel = [&](size_t k) {
    return data + channels * static_cast<size_t>(spread_samples_[k]);
  };
  for (size_t k = 0; k < n; ++k) {
    if (k + kAhead < n) __builtin_prefetch(pixel(k + kAhead));
    const uint8_t* p = pixel(k);
    ++histogram[channels == 1 ? p[0] : internal::GreyLevel(p[0], p[1], p[2])];
  }
  // The grey levels below which lie 1 % and above which lie 1 % of the samples.
  const int tail = static_cast<int>(spread_samples_.size() / 100);
  int lo = 0, hi = 255;
  for (int c = histogram[0]; c <= tail && lo < 255;) c += histogram[++lo];
  for (int c = histogram[255]; c <= tail && hi > 0;) c += histogram[--hi];
  const double spread = std::max(0, hi - lo);
  return std::max(least,
                  static_cast<int>(std::lround(options_.relative_white_black_diff * spread)));
}

bool TagDetector::Matches(const Tracked& t, int id, const Eigen::Vector3d& centre) const {
  return id == t.id && std::acos(std::clamp(centre.dot(t.centre), -1.0, 1.0)) <
                           t.size + t.Margin(options_.tracking.margin_deg);
}

bool TagDetector::Seen(const Tracked& t, const std::vector<Detection>& tags) const {
  return std::any_of(tags.begin(), tags.end(), [&](const Detection& d) {
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    for (const Eigen::Vector3d& b : d.bearings) centre += b;
    return Matches(t, d.target, centre.normalized());
  });
}

std::optional<cv::Rect> TagDetector::TrackingWindow(size_t i, const Tracked& t) const {
  const TagView& v = views_[i];
  const int grid = TileGrid(v.quad_decimate);
  const double margin = t.Margin(options_.tracking.margin_deg);
  double u0 = 1e30, u1 = -1e30, v0 = 1e30, v1 = -1e30;
  bool in_front = true;
  for (const Eigen::Vector3d& b : t.bearings) {
    const Eigen::Vector3d p = v.cam_from_view.transpose() * b;
    if (!(p.z() > 0.1)) {  // behind the view or more than 84 deg off its axis
      in_front = false;
      break;
    }
    const double u = v.fu * p.x() / p.z() + v.cu, w = v.fv * p.y() / p.z() + v.cv;
    u0 = std::min(u0, u), u1 = std::max(u1, u), v0 = std::min(v0, w), v1 = std::max(v1, w);
  }
  if (!in_front) return std::nullopt;
  // Motion and tag size in view pixels; at least 3 tiles, so that the
  // tiles the library's threshold sees around the tag are the view's.
  const double pad =
      std::max({v.fu * std::tan(margin) + options_.tracking.margin_tag * std::max(u1 - u0, v1 - v0),
                3.0 * grid});
  const double x0 = std::floor((u0 - pad) / grid) * grid, y0 = std::floor((v0 - pad) / grid) * grid;
  const double x1 = std::ceil((u1 + pad) / grid) * grid, y1 = std::ceil((v1 + pad) / grid) * grid;
  if (x1 <= 0 || y1 <= 0 || x0 >= v.width || y0 >= v.height) return std::nullopt;
  int ix0 = static_cast<int>(std::max(0.0, x0)), iy0 = static_cast<int>(std::max(0.0, y0));
  int ix1 = static_cast<int>(std::min<double>(v.width, x1)),
      iy1 = static_cast<int>(std::min<double>(v.height, y1));
  // At least 20 tiles (80 quad pixels) each way, grown into the view on
  // the grid: the library needs 5120 quad pixels (AprilTagLibrary::Detect).
  const int least = 20 * grid;
  if (ix1 - ix0 < least) {
    if (ix0 == 0) {
      ix1 = std::min(v.width, least);
    } else {
      ix0 = std::max(0, (ix1 - least) / grid * grid);
    }
  }
  if (iy1 - iy0 < least) {
    if (iy0 == 0) {
      iy1 = std::min(v.height, least);
    } else {
      iy0 = std::max(0, (iy1 - least) / grid * grid);
    }
  }
  return cv::Rect(ix0, iy0, ix1 - ix0, iy1 - iy0);
}

void TagDetector::MergeWindows(size_t i, std::vector<cv::Rect>* rects) const {
  // Overlapping windows become their bounding box (still on the grid, or at
  // the view's edge), until none overlap: no quad is searched twice.
  const cv::Rect whole(0, 0, views_[i].width, views_[i].height);
  for (bool merged = true; merged;) {
    merged = false;
    for (size_t a = 0; a < rects->size() && !merged; ++a) {
      for (size_t b = a + 1; b < rects->size() && !merged; ++b) {
        if (((*rects)[a] & (*rects)[b]).area() > 0) {
          (*rects)[a] = ((*rects)[a] | (*rects)[b]) & whole;
          rects->erase(rects->begin() + static_cast<std::ptrdiff_t>(b));
          merged = true;
        }
      }
    }
  }
}

std::optional<std::vector<Detection>> TagDetector::Detect(const cv::Mat& image,
                                                          std::string* error) {
  if (!Valid(image, error)) return std::nullopt;
  const std::optional<std::vector<Tracked>> expected = std::move(expected_);
  expected_.reset();
  // Nothing tracked: the windows go around the expected tags, if any.
  const bool expecting = tracked_.empty() && expected.has_value();
  const std::vector<Tracked>& sought = expecting ? *expected : tracked_;
  const bool track = options_.tracking.enabled && !views_.empty() &&
                     (!options_.tracking.whole_search ||
                      ((!tracked_.empty() || expecting) &&
                       frames_since_full_ + 1 < options_.tracking.full_scan_interval));
  // A colour frame searched in windows is made grey only where the windows'
  // resampling reads it (cv::cvtColor is per pixel, so those pixels are the
  // whole conversion's); the rest of the grey image is left stale.
  const bool partial_gray =
      track && image.channels() != 1 && image.isContinuous() && !options_.refine_corners;
  cv::Mat gray;
  if (partial_gray) {
    scratch_gray_.create(image.rows, image.cols, CV_8UC1);
    gray = scratch_gray_;
  } else if (!Gray(image, &scratch_gray_, &gray, error)) {
    return std::nullopt;
  }
  const double sigma = options_.pixel_sigma;
  const int bits = library_.family_border_bits();

  std::vector<Candidate> candidates;
  // Maps one library tag (found in `found_in`, at `origin` of view `view`,
  // -1 the image itself) to a candidate; drops it when a corner leaves the
  // camera's valid region.
  auto add = [&](const LibraryTag& tag, const cv::Mat& found_in, const cv::Point& origin, int view,
                 int window) {
    if (tag.hamming > options_.library.max_hamming ||
        tag.decision_margin < options_.min_decision_margin) {
      return;
    }
    const std::optional<double> contrast = TagContrast(found_in, tag, bits);
    if (contrast &&
        !(*contrast > 0 && tag.decision_margin >= options_.min_relative_margin * *contrast)) {
      return;
    }

    Candidate c;
    Detection& d = c.detection;
    d.kind = Detection::Kind::kTag;
    d.target = tag.id;
    d.family = library_.family_name();
    d.quality = tag.decision_margin;
    for (const Eigen::Vector2d& lib_px : tag.corners_px) {
      // Pixel centres at (u, v), in the view (or image).
      const Eigen::Vector2d found =
          lib_px - Eigen::Vector2d(0.5, 0.5) + Eigen::Vector2d(origin.x, origin.y);
      Eigen::Vector3d bearing;
      Eigen::Vector2d px;
      Eigen::Matrix<double, 2, 3> d_px_d_p;
      if (view < 0) {
        px = found;
        if (!camera_.Unproject(px, &bearing)) return;
        if (!ProjectWithJacobian(camera_, bearing, &px, &d_px_d_p)) return;
        px = found;
      } else {
        const TagView& v = views_[view];
        const Eigen::Vector3d ray((found.x() - v.cu) / v.fu, (found.y() - v.cv) / v.fv, 1);
        bearing = (v.cam_from_view * ray).normalized();
        if (!camera_.Project(bearing, &px)) return;
        // The view's pinhole Jacobian at the bearing, rotated into the camera frame.
        const Eigen::Vector3d p = v.cam_from_view.transpose() * bearing;
        Eigen::Matrix<double, 2, 3> d_view_d_p;
        d_view_d_p << v.fu / p.z(), 0, -v.fu * p.x() / (p.z() * p.z()),  //
            0, v.fv / p.z(), -v.fv * p.y() / (p.z() * p.z());
        d_px_d_p = d_view_d_p * v.cam_from_view.transpose();
      }
      d.pixels.push_back(px);
      d.bearings.push_back(bearing);
      d.bearing_covariances.push_back(
          DetectionBearingCovariance(camera_, bearing, d_px_d_p, sigma));
    }
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (const Eigen::Vector3d& b : d.bearings) sum += b;
    c.centre = sum.normalized();
    for (int i = 0; i < 4; ++i) {
      for (int j = i + 1; j < 4; ++j) {
        c.size =
            std::max(c.size, std::acos(std::clamp(d.bearings[i].dot(d.bearings[j]), -1.0, 1.0)));
      }
    }
    c.view = view;
    c.window = window;
    c.off_axis = view < 0 ? 0 : OffAxis(views_[view], c.centre);
    candidates.push_back(std::move(c));
  };
  // The library's searches of view rectangles (windows), each view
  // resampled first; `spread`, the views are shared among view_threads
  // threads, each with its own library detector (a view's searches on one
  // thread, as they share its buffer). Their tags are added afterwards in
  // the searches' order, so the result does not depend on the threads.
  struct Search {
    size_t view = 0;
    cv::Rect rect;
    int window = 0;
    std::vector<LibraryTag> tags;
  };
  scratch_.views.resize(views_.size());
  double searched = 0;
  auto run = [&](std::vector<Search>& searches, bool spread) {
    std::vector<size_t> first;  // each view's first search; searches come grouped by view
    for (size_t k = 0; k < searches.size(); ++k) {
      if (k == 0 || searches[k].view != searches[k - 1].view) first.push_back(k);
    }
    first.push_back(searches.size());
    std::atomic<size_t> next{0};
    auto work = [&](AprilTagLibrary& library) {
      for (size_t g; (g = next.fetch_add(1)) + 1 < first.size();) {
        for (size_t k = first[g]; k < first[g + 1]; ++k) {
          Search& s = searches[k];
          Resample(gray, scratch_pairs_, s.view, s.rect, &scratch_.views[s.view]);
          const TagView& v = views_[s.view];
          s.tags = library.Detect(scratch_.views[s.view](s.rect), v.quad_decimate, v.refine_edges,
                                  stats_.white_black_diff);
        }
      }
    };
    {
      std::vector<std::jthread> threads;
      for (size_t t = 0; spread && t < helpers_.size() && t + 2 < first.size(); ++t) {
        threads.emplace_back(work, std::ref(helpers_[t]));
      }
      work(library_);
    }
    for (const Search& s : searches) {
      const cv::Mat part = scratch_.views[s.view](s.rect);
      searched += s.rect.area();
      for (const LibraryTag& tag : s.tags) {
        add(tag, part, s.rect.tl(), static_cast<int>(s.view), s.window);
      }
    }
  };
  // One tag seen in two views (or two windows of one view): same id,
  // centres closer than half the tag. Within one search of a view the
  // library reports each quad once, and equal ids there are distinct tags
  // (the real test photos hold many id 0 tags).
  auto finish = [&]() {
    std::sort(candidates.begin(), candidates.end(),
              [](const Candidate& a, const Candidate& b) { return a.off_axis < b.off_axis; });
    std::vector<Detection> tags;
    std::vector<const Candidate*> kept;
    for (const Candidate& c : candidates) {
      const bool seen = std::any_of(kept.begin(), kept.end(), [&](const Candidate* k) {
        return (k->view != c.view || k->window != c.window) &&
               k->detection.target == c.detection.target &&
               std::acos(std::clamp(k->centre.dot(c.centre), -1.0, 1.0)) <
                   0.5 * std::min(k->size, c.size);
      });
      if (!seen) kept.push_back(&c);
    }
    for (const Candidate* c : kept) tags.push_back(c->detection);
    return tags;
  };

  std::vector<Detection> tags;
  stats_ = FrameStats{};
  stats_.white_black_diff = WhiteBlackDiff(partial_gray ? image : gray);
  bool whole = !track;
  if (track) {
    // Each tracked tag (or, none tracked, each expected one) in its nearest
    // view first (the view, of those with a window for it, whose axis lies
    // nearest its centre), then in its other views only when that one did
    // not find it or found it within kViewTie of a tie: elsewhere another
    // view's candidate would lose the deduplication (finish) to the nearest
    // view's, and the tags are those that searching every view's window
    // gives.
    const size_t n = sought.size(), m = views_.size();
    stats_.expecting = expecting;
    if (expecting) stats_.expected = static_cast<int>(n);
    std::vector<std::optional<cv::Rect>> around(n * m);  // tag k's window in view i at k * m + i
    std::vector<size_t> nearest(n, m);
    for (size_t k = 0; k < n; ++k) {
      double least = std::numeric_limits<double>::infinity();
      for (size_t i = 0; i < m; ++i) {
        around[k * m + i] = TrackingWindow(i, sought[k]);
        const double off = OffAxis(views_[i], sought[k].centre);
        if (around[k * m + i] && off < least) {
          least = off;
          nearest[k] = i;
        }
      }
    }
    std::vector<int> searched_in(m, 0);  // windows so far per view
    auto search = [&](std::vector<std::vector<cv::Rect>>& rects) {
      std::vector<Search> searches;
      for (size_t i = 0; i < m; ++i) {
        MergeWindows(i, &rects[i]);
        for (const cv::Rect& r : rects[i]) {
          searches.push_back({i, r, searched_in[i]++, {}});
          stats_.windows.push_back({static_cast<int>(i), r});
          const cv::Rect source = SourceRect(i, r);
          if (source.empty()) continue;
          if (partial_gray) {
            cv::Mat part = gray(source);
            cv::cvtColor(image(source), part,
                         image.channels() == 3 ? cv::COLOR_BGR2GRAY : cv::COLOR_BGRA2GRAY);
          }
          MakePairs(gray, source, &scratch_pairs_);
        }
      }
      run(searches, false);  // a few small windows: threads would cost more than they save
    };
    std::vector<std::vector<cv::Rect>> first(m), rest(m);
    for (size_t k = 0; k < n; ++k) {
      if (nearest[k] < m) first[nearest[k]].push_back(*around[k * m + nearest[k]]);
    }
    search(first);
    bool more = false;
    for (size_t k = 0; k < n; ++k) {
      const size_t a = nearest[k];
      if (a == m) continue;
      const bool settled =
          std::any_of(candidates.begin(), candidates.end(), [&](const Candidate& c) {
            if (c.view != static_cast<int>(a) ||
                !Matches(sought[k], c.detection.target, c.centre)) {
              return false;
            }
            for (size_t i = 0; i < m; ++i) {
              if (i != a && around[k * m + i] &&
                  !(OffAxis(views_[i], c.centre) > c.off_axis + kViewTie)) {
                return false;
              }
            }
            return true;
          });
      if (settled) continue;
      for (size_t i = 0; i < m; ++i) {
        if (i != a && around[k * m + i]) {
          rest[i].push_back(*around[k * m + i]);
          more = true;
        }
      }
    }
    if (more) search(rest);
    tags = finish();
    for (const Tracked& t : tracked_) {
      if (Seen(t, tags)) continue;
      ++stats_.lost;
      stats_.dropped += t.missed + 1 > options_.tracking.keep_lost;
    }
    if (stats_.dropped > 0 && options_.tracking.whole_search) {
      whole = true;
      stats_.rescanned = true;
    }
    stats_.full_scan = false;
  }
  if (whole) {
    candidates.clear();
    if (partial_gray && !Gray(image, &scratch_gray_, &gray, error)) return std::nullopt;
    if (!views_.empty()) MakePairs(gray, cv::Rect(0, 0, gray.cols, gray.rows), &scratch_pairs_);
    if (views_.empty()) {
      searched += gray.total();
      for (const LibraryTag& tag :
           library_.Detect(gray, options_.library.quad_decimate, options_.library.refine_edges,
                           stats_.white_black_diff)) {
        add(tag, gray, cv::Point(0, 0), -1, 0);
      }
    } else {
      std::vector<Search> searches;
      for (size_t i = 0; i < views_.size(); ++i) {
        searches.push_back({i, cv::Rect(0, 0, views_[i].width, views_[i].height), 0, {}});
      }
      run(searches, true);
    }
    tags = finish();
    stats_.full_scan = true;
    stats_.windows.clear();
    frames_since_full_ = 0;
  } else {
    ++frames_since_full_;
  }
  stats_.view_pixels = searched;

  if (options_.refine_corners) {
    for (Detection& d : tags) {
      std::vector<cv::Point2f> points;
      double edge = 1e9;  // shortest edge [pixel]
      for (int m = 0; m < 4; ++m) {
        points.emplace_back(static_cast<float>(d.pixels[m].x()),
                            static_cast<float>(d.pixels[m].y()));
        edge = std::min(edge, (d.pixels[m] - d.pixels[(m + 1) % 4]).norm());
      }
      const std::vector<cv::Point2f> initial = points;
      // The half-window stays below one bit: it sees the border's corner only.
      const int half = std::clamp(static_cast<int>(0.8 * edge / bits), 2, 4);
      cv::cornerSubPix(gray, points, cv::Size(half, half), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 30, 0.01));
      for (int m = 0; m < 4; ++m) {
        const Eigen::Vector2d px(points[m].x, points[m].y);
        Eigen::Vector3d bearing;
        Eigen::Vector2d check;
        Eigen::Matrix<double, 2, 3> d_px_d_p;
        if ((px - d.pixels[m]).norm() > options_.max_refine_px ||
            !camera_.Unproject(px, &bearing) ||
            !ProjectWithJacobian(camera_, bearing, &check, &d_px_d_p)) {
          continue;
        }
        d.pixels[m] = px;
        d.bearings[m] = bearing;
        d.bearing_covariances[m] = DetectionBearingCovariance(camera_, bearing, d_px_d_p, sigma);
      }
    }
  }

  std::sort(tags.begin(), tags.end(), [](const Detection& a, const Detection& b) {
    if (a.target != b.target) return a.target < b.target;
    const Eigen::Vector2d &pa = a.pixels[0], &pb = b.pixels[0];
    return pa.x() != pb.x() ? pa.x() < pb.x() : pa.y() < pb.y();
  });
  if (options_.tracking.enabled) {
    // The tags found, then those missed for at most keep_lost frames.
    std::vector<Tracked> next;
    for (const Detection& d : tags) next.push_back(MakeTracked(d));
    for (Tracked& t : tracked_) {
      if (Seen(t, tags)) continue;
      if (++t.missed <= options_.tracking.keep_lost) next.push_back(t);
    }
    tracked_ = std::move(next);
    stats_.tracked = static_cast<int>(tracked_.size());
  }
  return tags;
}

bool TagDetector::DetectFrame(const cv::Mat& image, std::chrono::nanoseconds stamp, int observer,
                              FrameDetections* frame, std::string* error) {
  std::optional<std::vector<Detection>> tags = Detect(image, error);
  if (!tags) return false;
  frame->stamp = stamp;
  frame->observer = observer;
  std::erase_if(frame->detections,
                [](const Detection& d) { return d.kind == Detection::Kind::kTag; });
  frame->detections.insert(frame->detections.end(), tags->begin(), tags->end());
  return true;
}

}  // namespace corral
