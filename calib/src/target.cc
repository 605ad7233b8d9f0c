// Kalibr target YAML and checkerboard corner detection.
#include "corral/calib/target.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

namespace corral {

std::vector<Eigen::Vector3d> CalibrationTarget::Points() const {
  std::vector<Eigen::Vector3d> points;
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
  } else {
    return fail("target_type", "unsupported '" + name + "' (checkerboard or aprilgrid)");
  }
  t.cols = static_cast<int>(cols);
  t.rows = static_cast<int>(rows);
  *target = t;
  return true;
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
  // Half-window: a third of the smallest distance between neighbouring
  // corners, 2..5 px, so the window never reaches the next corner.
  double spacing = 1e9;
  for (int r = 0; r < target.rows; ++r) {
    for (int c = 0; c + 1 < target.cols; ++c) {
      const cv::Point2f d = corners[r * target.cols + c + 1] - corners[r * target.cols + c];
      spacing = std::min(spacing, std::hypot(double{d.x}, double{d.y}));
    }
  }
  const int half = std::clamp(static_cast<int>(spacing / 3), 2, 5);
  cv::cornerSubPix(gray, corners, cv::Size(half, half), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 40, 0.001));
  std::vector<Eigen::Vector2d> out;
  for (const cv::Point2f& p : corners) out.emplace_back(p.x, p.y);
  return out;
}

}  // namespace corral
