// AprilTag detection on virtual perspective views of an omnidirectional image.
#include "corral/perception/tag_detector.h"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <opencv2/imgproc.hpp>
#include <utility>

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

// A view of the given fields of view [rad] along the unit axis (camera
// frame), image y toward the optical axis (down for a down-looking camera),
// with the focal length at which its coarsest resolution, f cos(alpha) at
// angle alpha from its axis, matches the camera's finest over the view.
// Nothing when no part of it is seen by the camera.
std::optional<TagView> MakeView(const Camera& camera, const Eigen::Vector3d& axis,
                                double horizontal_fov, double vertical_fov, double scale) {
  Eigen::Vector3d down = Eigen::Vector3d::UnitZ() - axis.z() * axis;
  if (down.norm() < 1e-6) down = Eigen::Vector3d::UnitY() - axis.y() * axis;  // along the axis
  TagView view;
  view.cam_from_view.col(1) = down.normalized();
  view.cam_from_view.col(2) = axis;
  view.cam_from_view.col(0) = view.cam_from_view.col(1).cross(axis);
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

// The camera's pixel seen by each view pixel, as cv::remap's fixed-point
// maps; pixels the camera does not see map outside the image.
void BuildMaps(const Camera& camera, const TagView& view, cv::Mat* map1, cv::Mat* map2) {
  cv::Mat map_x(view.height, view.width, CV_32FC1), map_y(view.height, view.width, CV_32FC1);
  for (int v = 0; v < view.height; ++v) {
    for (int u = 0; u < view.width; ++u) {
      const Eigen::Vector3d ray((u - view.cu) / view.fu, (v - view.cv) / view.fv, 1);
      Eigen::Vector2d px;
      if (!camera.Project(view.cam_from_view * ray, &px) || !InImage(camera, px)) {
        px = Eigen::Vector2d(-10, -10);
      }
      map_x.at<float>(v, u) = static_cast<float>(px.x());
      map_y.at<float>(v, u) = static_cast<float>(px.y());
    }
  }
  cv::convertMaps(map_x, map_y, *map1, *map2, CV_16SC2);
}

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
};

}  // namespace

Eigen::Matrix3d BearingCovariance(const Eigen::Vector3d& bearing,
                                  const Eigen::Matrix<double, 2, 3>& d_px_d_p, double pixel_sigma) {
  const Eigen::Matrix<double, 3, 2> t = TangentBasis(bearing);
  const Eigen::Matrix2d a = d_px_d_p * t;
  const Eigen::Matrix<double, 3, 2> d_b_d_px = t * a.inverse();
  return pixel_sigma * pixel_sigma * d_b_d_px * d_b_d_px.transpose();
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
  if (view_count < 1 || view_count > 64) return fail("view_count must lie in 1..64");
  if (!(view_horizontal_fov_deg > 0 && view_horizontal_fov_deg < 150) ||
      !(view_vertical_fov_deg > 0 && view_vertical_fov_deg < 150)) {
    return fail("view fields of view must lie in (0, 150) deg");
  }
  if (view_count * view_horizontal_fov_deg < 360) {
    return fail("view_count * view_horizontal_fov_deg must cover 360 deg");
  }
  if (near_view_count < 0 || near_view_count > 64) {
    return fail("near_view_count must lie in 0..64");
  }
  if (near_view_count > 0) {
    if (!(near_view_horizontal_fov_deg > 0 && near_view_horizontal_fov_deg < 150) ||
        !(near_view_vertical_fov_deg > 0 && near_view_vertical_fov_deg < 150)) {
      return fail("near view fields of view must lie in (0, 150) deg");
    }
    if (near_view_count * near_view_horizontal_fov_deg < 360) {
      return fail("near_view_count * near_view_horizontal_fov_deg must cover 360 deg");
    }
    if (!(near_view_tilt_deg >= -90 && near_view_tilt_deg <= 90)) {
      return fail("near_view_tilt_deg must lie in [-90, 90]");
    }
  }
  if (!(view_tilt_deg >= -90 && view_tilt_deg <= 90)) {
    return fail("view_tilt_deg must lie in [-90, 90]");
  }
  if (!(axis_view_fov_deg >= 0 && axis_view_fov_deg < 150)) {
    return fail("axis_view_fov_deg must lie in [0, 150) deg");
  }
  if (!(view_resolution >= 0.25 && view_resolution <= 4)) {
    return fail("view_resolution must lie in [0.25, 4]");
  }
  if (!(near_view_resolution >= 0.25 && near_view_resolution <= 4)) {
    return fail("near_view_resolution must lie in [0.25, 4]");
  }
  if (!(quad_resolution >= 0) || !(near_quad_resolution >= 0)) {
    return fail("quad_resolution and near_quad_resolution must be >= 0");
  }
  if (!(pixel_sigma > 0) || !std::isfinite(pixel_sigma)) return fail("pixel_sigma must be > 0");
  if (!(max_refine_px > 0)) return fail("max_refine_px must be > 0");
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
    // A ring of views at `tilt` below the horizon; the near ring is turned
    // by half a step so its seams fall mid-view of the first.
    auto add_view = [&](TagView view, double quad_resolution) {
      view.quad_decimate = QuadDecimate(view.fu, quad_resolution, options.library.quad_decimate);
      view.refine_edges = options.library.refine_edges || view.quad_decimate > 1;
      views.push_back(view);
    };
    auto ring = [&](int count, double tilt_deg, double hfov_deg, double vfov_deg, double resolution,
                    double quad_resolution, double phase) {
      const double tilt = tilt_deg * kDegree;
      for (int i = 0; i < count; ++i) {
        const double azimuth = 2 * std::numbers::pi * (i + phase) / count;
        const Eigen::Vector3d axis(std::cos(tilt) * std::cos(azimuth),
                                   std::cos(tilt) * std::sin(azimuth), std::sin(tilt));
        if (auto view =
                MakeView(camera, axis, hfov_deg * kDegree, vfov_deg * kDegree, resolution)) {
          add_view(*view, quad_resolution);
        }
      }
    };
    ring(options.view_count, options.view_tilt_deg, options.view_horizontal_fov_deg,
         options.view_vertical_fov_deg, options.view_resolution, options.quad_resolution, 0.0);
    ring(options.near_view_count, options.near_view_tilt_deg, options.near_view_horizontal_fov_deg,
         options.near_view_vertical_fov_deg, options.near_view_resolution,
         options.near_quad_resolution, 0.5);
    if (options.axis_view_fov_deg > 0) {
      const double fov = options.axis_view_fov_deg * kDegree;
      if (auto view =
              MakeView(camera, Eigen::Vector3d::UnitZ(), fov, fov, options.view_resolution)) {
        add_view(*view, options.quad_resolution);
      }
    }
    if (views.empty()) {
      *error = "no view is seen by the camera (check view_tilt_deg)";
      return std::nullopt;
    }
  }
  std::vector<Tables> tables(views.size());
  for (size_t i = 0; i < views.size(); ++i) {
    BuildMaps(camera, views[i], &tables[i].map1, &tables[i].map2);
  }
  return TagDetector(camera, options, std::move(*library), std::move(views), std::move(tables));
}

TagDetector::TagDetector(const Camera& camera, const Options& options, AprilTagLibrary library,
                         std::vector<TagView> views, std::vector<Tables> tables)
    : camera_(camera),
      options_(options),
      library_(std::move(library)),
      views_(std::move(views)),
      tables_(std::move(tables)) {}
TagDetector::TagDetector(TagDetector&&) noexcept = default;
TagDetector& TagDetector::operator=(TagDetector&&) noexcept = default;
TagDetector::~TagDetector() = default;

std::optional<TagDetector::Rectified> TagDetector::Rectify(const cv::Mat& image,
                                                           std::string* error) const {
  Rectified out;
  cv::Mat gray_buffer;
  if (!RectifyInto(image, &gray_buffer, &out, error)) return std::nullopt;
  return out;
}

bool TagDetector::RectifyInto(const cv::Mat& image, cv::Mat* gray_buffer, Rectified* out,
                              std::string* error) const {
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
  if (image.channels() == 1) {
    out->gray = image;
  } else {
    cv::cvtColor(image, *gray_buffer,
                 image.channels() == 3 ? cv::COLOR_BGR2GRAY : cv::COLOR_BGRA2GRAY);
    out->gray = *gray_buffer;
  }
  out->views.resize(views_.size());
  for (size_t i = 0; i < views_.size(); ++i) {
    cv::remap(out->gray, out->views[i], tables_[i].map1, tables_[i].map2, cv::INTER_LINEAR,
              cv::BORDER_CONSTANT, cv::Scalar(0));
  }
  return true;
}

std::optional<std::vector<Detection>> TagDetector::Detect(const cv::Mat& image,
                                                          std::string* error) const {
  if (!RectifyInto(image, &scratch_gray_, &scratch_, error)) return std::nullopt;
  const Rectified* rectified = &scratch_;
  const cv::Mat& gray = rectified->gray;
  const double sigma = options_.pixel_sigma;
  const int bits = library_.family_border_bits();

  std::vector<Candidate> candidates;
  // Maps one library tag (found in view `view`, -1 the image itself) to a
  // candidate; drops it when a corner leaves the camera's valid region.
  auto add = [&](const LibraryTag& tag, int view) {
    if (tag.hamming > options_.library.max_hamming ||
        tag.decision_margin < options_.min_decision_margin) {
      return;
    }
    const std::optional<double> contrast =
        TagContrast(view < 0 ? gray : rectified->views[view], tag, bits);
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
      const Eigen::Vector2d found = lib_px - Eigen::Vector2d(0.5, 0.5);  // pixel centres at (u, v)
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
      d.bearing_covariances.push_back(BearingCovariance(bearing, d_px_d_p, sigma));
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
    c.off_axis =
        view < 0
            ? 0
            : std::acos(std::clamp(c.centre.dot(views_[view].cam_from_view.col(2)), -1.0, 1.0));
    candidates.push_back(std::move(c));
  };
  if (views_.empty()) {
    for (const LibraryTag& tag : library_.Detect(gray)) add(tag, -1);
  } else {
    for (size_t i = 0; i < views_.size(); ++i) {
      for (const LibraryTag& tag :
           library_.Detect(rectified->views[i], views_[i].quad_decimate, views_[i].refine_edges)) {
        add(tag, static_cast<int>(i));
      }
    }
  }

  // One tag seen in two views: same id, centres closer than half the tag.
  // Within one view the library reports each quad once, and equal ids there
  // are distinct tags (the real test photos hold many id 0 tags).
  std::sort(candidates.begin(), candidates.end(),
            [](const Candidate& a, const Candidate& b) { return a.off_axis < b.off_axis; });
  std::vector<Detection> tags;
  std::vector<const Candidate*> kept;
  for (const Candidate& c : candidates) {
    const bool seen = std::any_of(kept.begin(), kept.end(), [&](const Candidate* k) {
      return k->view != c.view && k->detection.target == c.detection.target &&
             std::acos(std::clamp(k->centre.dot(c.centre), -1.0, 1.0)) <
                 0.5 * std::min(k->size, c.size);
    });
    if (!seen) kept.push_back(&c);
  }
  for (const Candidate* c : kept) tags.push_back(c->detection);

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
        d.bearing_covariances[m] = BearingCovariance(bearing, d_px_d_p, sigma);
      }
    }
  }

  std::sort(tags.begin(), tags.end(), [](const Detection& a, const Detection& b) {
    if (a.target != b.target) return a.target < b.target;
    const Eigen::Vector2d &pa = a.pixels[0], &pb = b.pixels[0];
    return pa.x() != pb.x() ? pa.x() < pb.x() : pa.y() < pb.y();
  });
  scratch_.gray.release();  // a grey input is the caller's: not kept
  return tags;
}

bool TagDetector::DetectFrame(const cv::Mat& image, std::chrono::nanoseconds stamp, int observer,
                              FrameDetections* frame, std::string* error) const {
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
