// Kalibr target YAML, checkerboard and aprilgrid corner detection.
#include "corral/calib/target.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <map>
#include <mutex>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <thread>

#include "corral/perception/apriltag_library.h"

namespace corral {
namespace {

// Kalibr's tagFamily names (t36h11, t25h9, t16h5), which the library owner
// also accepts.
bool KalibrFamily(const std::string& name) {
  return name.rfind("tag", 0) != 0 && AprilTagLibrary::FamilySupported(name);
}

}  // namespace

std::vector<Eigen::Vector3d> CalibrationTarget::Points() const {
  std::vector<Eigen::Vector3d> points;
  if (type == Type::kAprilgrid) {
    const double pitch = tag_size * (1 + tag_spacing);  // [m]
    for (int r = 0; r < 2 * rows; ++r) {
      for (int c = 0; c < 2 * cols; ++c) {
        points.emplace_back((c / 2) * pitch + (c % 2) * tag_size,
                            (r / 2) * pitch + (r % 2) * tag_size, 0.0);
      }
    }
    return points;
  }
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) points.emplace_back(c * col_spacing, r * row_spacing, 0.0);
  }
  return points;
}

bool LoadTarget(const std::filesystem::path& path, CalibrationTarget* target, std::string* error) {
  const std::string file = path.string();
  YAML::Node root;
  try {
    root = YAML::LoadFile(file);
  } catch (const YAML::BadFile&) {
    *error = file + ": cannot read";
    return false;
  } catch (const YAML::ParserException& e) {
    *error = file + ":" + std::to_string(e.mark.line + 1) + ": YAML syntax error: " + e.msg;
    return false;
  }
  auto fail = [&](const std::string& field, const std::string& reason) {
    *error = file + ": " + field + ": " + reason;
    return false;
  };
  if (!root.IsMap()) return fail("(root)", "expected a map");
  CalibrationTarget t;
  const YAML::Node type = root["target_type"];
  if (!type || !type.IsScalar()) return fail("target_type", "missing (checkerboard or aprilgrid)");
  const std::string name = type.as<std::string>();
  // Reads key as a number > 0 (an integer when `integer`).
  auto positive = [&](const char* key, bool integer, double* value) {
    const YAML::Node n = root[key];
    if (!n) return fail(key, "missing");
    try {
      *value = n.as<double>();
    } catch (const YAML::BadConversion&) {
      return fail(key, "expected a number");
    }
    if (!(*value > 0) || !std::isfinite(*value)) return fail(key, "must be > 0");
    if (integer && *value != std::floor(*value)) return fail(key, "expected an integer");
    return true;
  };
  double cols = 0, rows = 0;
  if (name == "checkerboard") {
    t.type = CalibrationTarget::Type::kCheckerboard;
    if (!positive("targetCols", true, &cols) || !positive("targetRows", true, &rows) ||
        !positive("rowSpacingMeters", false, &t.row_spacing) ||
        !positive("colSpacingMeters", false, &t.col_spacing)) {
      return false;
    }
    if (cols < 2 || rows < 2) return fail("targetCols, targetRows", "need at least 2x2 corners");
  } else if (name == "aprilgrid") {
    t.type = CalibrationTarget::Type::kAprilgrid;
    if (!positive("tagCols", true, &cols) || !positive("tagRows", true, &rows) ||
        !positive("tagSize", false, &t.tag_size) ||
        !positive("tagSpacing", false, &t.tag_spacing)) {
      return false;
    }
    if (const YAML::Node family = root["tagFamily"]) {
      if (!family.IsScalar()) return fail("tagFamily", "expected a name");
      t.tag_family = family.as<std::string>();
      if (!KalibrFamily(t.tag_family)) {
        return fail("tagFamily", "unsupported '" + t.tag_family + "' (t36h11, t25h9 or t16h5)");
      }
    }
    if (const YAML::Node border = root["blackTagBorder"]) {
      int bits = 0;
      try {
        bits = border.as<int>();
      } catch (const YAML::BadConversion&) {
        return fail("blackTagBorder", "expected an integer (1 or 2 bits)");
      }
      if (bits != 1 && bits != 2) {
        return fail("blackTagBorder", "unsupported " + std::to_string(bits) +
                                          " (1: the AprilTag layout, 2: Kalibr's)");
      }
      t.tag_border_bits = bits;
    }
  } else {
    return fail("target_type", "unsupported '" + name + "' (checkerboard or aprilgrid)");
  }
  t.cols = static_cast<int>(cols);
  t.rows = static_cast<int>(rows);
  *target = t;
  return true;
}

std::string TargetYaml(const CalibrationTarget& target) {
  std::ostringstream out;
  out.precision(17);
  if (target.type == CalibrationTarget::Type::kCheckerboard) {
    out << "target_type: 'checkerboard'\ntargetCols: " << target.cols
        << "\ntargetRows: " << target.rows << "\nrowSpacingMeters: " << target.row_spacing
        << "\ncolSpacingMeters: " << target.col_spacing << "\n";
  } else {
    out << "target_type: 'aprilgrid'\ntagCols: " << target.cols << "\ntagRows: " << target.rows
        << "\ntagSize: " << target.tag_size << "\ntagSpacing: " << target.tag_spacing
        << "\ntagFamily: '" << target.tag_family << "'\nblackTagBorder: " << target.tag_border_bits
        << "\n";
  }
  return out.str();
}

std::optional<std::vector<Eigen::Vector2d>> DetectCheckerboard(const cv::Mat& gray,
                                                               const CalibrationTarget& target) {
  if (target.type != CalibrationTarget::Type::kCheckerboard || gray.empty()) return std::nullopt;
  const cv::Size pattern(target.cols, target.rows);
  std::vector<cv::Point2f> corners;
  if (!cv::findChessboardCorners(gray, pattern, corners,
                                 cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE)) {
    return std::nullopt;
  }
  // Per corner, a half-window of a third of the distance to its nearest
  // grid neighbour (along either axis), 2..11 px: never reaching the next
  // corner, as wide as OpenCV's usual 11 where the squares allow. A common
  // cap of 5 px left corners on opencv-fisheye-stereo-jy up to 6.7 px off
  // (the detector's start was too far for the window); a common window from
  // the smallest spacing of the board would be too narrow elsewhere, since
  // a fisheye compresses the squares towards the edge.
  const cv::TermCriteria criteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 40, 0.001);
  const std::vector<cv::Point2f> start = corners;
  for (int r = 0; r < target.rows; ++r) {
    for (int c = 0; c < target.cols; ++c) {
      const cv::Point2f& p = start[r * target.cols + c];
      double spacing = 1e9;
      for (const auto& [dr, dc] : {std::pair{0, 1}, {0, -1}, {1, 0}, {-1, 0}}) {
        if (r + dr < 0 || r + dr >= target.rows || c + dc < 0 || c + dc >= target.cols) continue;
        const cv::Point2f d = start[(r + dr) * target.cols + c + dc] - p;
        spacing = std::min(spacing, std::hypot(double{d.x}, double{d.y}));
      }
      const int half = std::clamp(static_cast<int>(spacing / 3), 2, 11);
      std::vector<cv::Point2f> one = {p};
      cv::cornerSubPix(gray, one, cv::Size(half, half), cv::Size(-1, -1), criteria);
      corners[r * target.cols + c] = one[0];
    }
  }
  std::vector<Eigen::Vector2d> out;
  for (const cv::Point2f& p : corners) out.emplace_back(p.x, p.y);
  return out;
}

struct AprilgridDetector::Impl {
  AprilTagLibrary library;
};

bool AprilgridDetector::Options::IsValid(std::string* error) const {
  if (!(min_decision_margin >= 0) || min_tags < 1 || !(quad_decimate >= 1) || threads < 1 ||
      !(max_subpixel_displacement > 0)) {
    *error =
        "need min_decision_margin >= 0, min_tags >= 1, quad_decimate >= 1, threads >= 1 and "
        "max_subpixel_displacement > 0";
    return false;
  }
  return true;
}

std::optional<AprilgridDetector> AprilgridDetector::Create(const CalibrationTarget& target,
                                                           const Options& options,
                                                           std::string* error) {
  if (target.type != CalibrationTarget::Type::kAprilgrid || target.cols < 1 || target.rows < 1 ||
      !(target.tag_size > 0) || !(target.tag_spacing > 0)) {
    *error = "not an aprilgrid with tags, tag size and spacing";
    return std::nullopt;
  }
  if (!KalibrFamily(target.tag_family)) {
    *error = "unsupported tag family '" + target.tag_family + "' (t36h11, t25h9 or t16h5)";
    return std::nullopt;
  }
  if (target.tag_border_bits != 1 && target.tag_border_bits != 2) {
    *error = "unsupported tag border of " + std::to_string(target.tag_border_bits) +
             " bits (1: the AprilTag layout, 2: Kalibr's)";
    return std::nullopt;
  }
  if (!options.IsValid(error)) return std::nullopt;
  AprilTagLibrary::Options library_options;
  library_options.border_bits = target.tag_border_bits;
  // Kalibr's print: its gap squares merge with the tags in real images.
  library_options.part_squares = target.tag_border_bits == 2;
  library_options.quad_decimate = options.quad_decimate;
  library_options.refine_edges = options.refine_edges;
  library_options.threads = options.threads;
  library_options.deglitch = options.deglitch;
  std::optional<AprilTagLibrary> library =
      AprilTagLibrary::Create(target.tag_family, library_options, error);
  if (!library) return std::nullopt;
  if (static_cast<int64_t>(target.cols) * target.rows > library->family_codes()) {
    *error = "the grid has more tags than family " + target.tag_family + " has codes (" +
             std::to_string(library->family_codes()) + ")";
    return std::nullopt;
  }
  auto impl = std::make_unique<Impl>(Impl{std::move(*library)});
  return AprilgridDetector(target, options, std::move(impl));
}

AprilgridDetector::AprilgridDetector(const CalibrationTarget& target, const Options& options,
                                     std::unique_ptr<Impl> impl)
    : target_(target), options_(options), impl_(std::move(impl)) {}
AprilgridDetector::AprilgridDetector(AprilgridDetector&&) noexcept = default;
AprilgridDetector& AprilgridDetector::operator=(AprilgridDetector&&) noexcept = default;
AprilgridDetector::~AprilgridDetector() = default;

std::vector<AprilTag> AprilgridDetector::DetectTags(const cv::Mat& gray) {
  std::vector<AprilTag> tags;
  for (const LibraryTag& t : impl_->library.Detect(gray)) {
    tags.push_back({t.id, t.hamming, t.decision_margin, t.corners_px});
  }
  return tags;
}

std::optional<TargetCorners> AprilgridDetector::Detect(const cv::Mat& gray) {
  std::map<int, AprilTag> by_id;
  std::vector<int> repeated;
  for (const AprilTag& tag : DetectTags(gray)) {
    if (tag.hamming != 0 || tag.decision_margin < options_.min_decision_margin ||
        tag.id >= target_.cols * target_.rows) {
      continue;
    }
    if (!by_id.emplace(tag.id, tag).second) repeated.push_back(tag.id);
  }
  for (int id : repeated) by_id.erase(id);
  if (static_cast<int>(by_id.size()) < options_.min_tags) return std::nullopt;

  // (i, j) of the library's corner m, in Points()' row-major tag corner grid.
  constexpr int kRow[4] = {0, 0, 1, 1};
  constexpr int kCol[4] = {0, 1, 1, 0};
  const int width = impl_->library.family_border_bits();  // tag edge [bits]
  std::map<int, Eigen::Vector2d> corners;                 // by point index
  for (const auto& [id, tag] : by_id) {
    const int row = id / target_.cols, col = id % target_.cols;
    std::vector<cv::Point2f> raw, refined;
    double edge = 1e9;  // shortest tag edge [pixel]
    for (int m = 0; m < 4; ++m) {
      raw.emplace_back(tag.corners_px[m].x(), tag.corners_px[m].y());
      edge = std::min(edge, (tag.corners_px[m] - tag.corners_px[(m + 1) % 4]).norm());
    }
    refined = raw;
    if (options_.subpixel) {
      // The half-window stays below one bit so that it sees only the corner
      // of the black border, not the data bits behind it.
      const int half = std::clamp(static_cast<int>(0.8 * edge / width), 2, 5);
      cv::cornerSubPix(
          gray, refined, cv::Size(half, half), cv::Size(-1, -1),
          cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 40, 0.001));
    }
    for (int m = 0; m < 4; ++m) {
      const cv::Point2f moved = refined[m] - raw[m];
      if (std::hypot(moved.x, moved.y) > options_.max_subpixel_displacement) continue;
      const int index = (2 * row + kRow[m]) * 2 * target_.cols + 2 * col + kCol[m];
      corners[index] = Eigen::Vector2d(refined[m].x, refined[m].y);
    }
  }
  const std::vector<Eigen::Vector3d> points = target_.Points();
  TargetCorners out;
  for (const auto& [index, px] : corners) {
    out.point_indices.push_back(index);
    out.corners_px.push_back(px);
    out.points_in_target.push_back(points[index]);
  }
  return out;
}

std::optional<TargetDetector> TargetDetector::Create(const CalibrationTarget& target,
                                                     std::string* error) {
  if (target.type != CalibrationTarget::Type::kAprilgrid) return TargetDetector(target, {});
  auto aprilgrid = AprilgridDetector::Create(target, {}, error);
  if (!aprilgrid) return std::nullopt;
  return TargetDetector(target, std::move(aprilgrid));
}

std::optional<TargetCorners> TargetDetector::Detect(const cv::Mat& gray) {
  if (aprilgrid_) return aprilgrid_->Detect(gray);
  auto corners = DetectCheckerboard(gray, target_);
  if (!corners) return std::nullopt;
  TargetCorners c;
  c.points_in_target = target_.Points();
  c.corners_px = std::move(*corners);
  for (size_t i = 0; i < c.corners_px.size(); ++i) c.point_indices.push_back(static_cast<int>(i));
  return c;
}

std::optional<std::vector<ImageTarget>> DetectInImages(
    const CalibrationTarget& target, const std::vector<std::filesystem::path>& images, int threads,
    const std::function<bool(size_t, const ImageTarget&)>& done, std::string* error) {
  const size_t n = images.size();
  const size_t workers = std::clamp<size_t>(threads < 1 ? 1 : threads, 1, std::max<size_t>(1, n));
  std::vector<TargetDetector> detectors;
  for (size_t t = 0; t < workers; ++t) {
    std::optional<TargetDetector> detector = TargetDetector::Create(target, error);
    if (!detector) return std::nullopt;
    detectors.push_back(std::move(*detector));
  }
  std::vector<ImageTarget> results(n);
  std::vector<bool> finished(n, false);
  std::mutex mutex;             // guards finished, reported and stop, and serializes done
  size_t reported = 0;          // images 0..reported-1 went to done
  bool stop = false;            // done returned false
  std::atomic<size_t> next{0};  // the next image to start
  const auto work = [&](TargetDetector& detector) {
    for (size_t k; (k = next++) < n;) {
      {
        const std::lock_guard<std::mutex> lock(mutex);
        if (stop) return;
      }
      ImageTarget result;
      const cv::Mat gray = cv::imread(images[k].string(), cv::IMREAD_GRAYSCALE);
      if (!gray.empty()) {
        result.read = true;
        result.width = gray.cols;
        result.height = gray.rows;
        result.corners = detector.Detect(gray);
      }
      const std::lock_guard<std::mutex> lock(mutex);
      results[k] = std::move(result);
      finished[k] = true;
      while (!stop && reported < n && finished[reported]) {
        stop = !done(reported, results[reported]);
        ++reported;
      }
    }
  };
  {
    std::vector<std::jthread> pool;
    for (size_t t = 1; t < workers; ++t) pool.emplace_back(work, std::ref(detectors[t]));
    work(detectors[0]);
  }
  // Images after a refusal that were already under way are dropped: left empty.
  for (size_t k = reported; k < n; ++k) results[k] = ImageTarget{};
  return results;
}

}  // namespace corral
