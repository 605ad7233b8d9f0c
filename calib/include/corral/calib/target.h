// Calibration targets: Kalibr's target YAML (checkerboard, aprilgrid) and
// the detection of a checkerboard's inner corners in an image.
#pragma once

#include <Eigen/Core>
#include <filesystem>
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

  // The checkerboard's corners in the target frame (z = 0), x fastest: the
  // order of cv::findChessboardCorners with pattern size (cols, rows).
  std::vector<Eigen::Vector3d> Points() const;
};

// Reads a Kalibr target YAML (target_type checkerboard: targetCols,
// targetRows, rowSpacingMeters, colSpacingMeters; aprilgrid: tagCols,
// tagRows, tagSize, tagSpacing). False with "FILE: FIELD: REASON".
bool LoadTarget(const std::filesystem::path& path, CalibrationTarget* target, std::string* error);

// The target's corners found in a grayscale image [pixel], in Points()
// order: cv::findChessboardCorners (adaptive threshold, normalized image)
// refined by cv::cornerSubPix (window from the corner spacing, at most
// 11x11). Nothing when the whole board is not found. Checkerboards only.
std::optional<std::vector<Eigen::Vector2d>> DetectCheckerboard(const cv::Mat& gray,
                                                               const CalibrationTarget& target);

}  // namespace corral
