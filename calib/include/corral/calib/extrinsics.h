// Camera-to-robot extrinsics of a vertical omnidirectional camera: its mount
// height and yaw on the robot, from views of a target at known robot-frame
// positions, with standard deviations: the height and yaw of
// DownLookingMount (perception/mount.h).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "corral/perception/camera_model.h"

namespace corral {

// One image: target corners [px] and the same points in the robot frame [m].
struct MountView {
  std::vector<Eigen::Vector2d> corners_px;
  std::vector<Eigen::Vector3d> points_in_robot;
};

struct MountEstimate {
  double height = 0.0;  // [m]
  double yaw = 0.0;     // [rad], in (-pi, pi]
  double height_stddev = 0.0;
  double yaw_stddev = 0.0;
  double rms_px = 0.0;  // RMS of the corners' reprojection error vectors [px]
  int corners = 0;
};

// Least squares over every corner of every view (Huber loss, 1 px), started
// from the best of 72 yaws at initial_height; standard deviations from the
// Gauss-Newton covariance scaled by the residual variance. nullopt, with the
// reason, when there are fewer than 4 corners or the fit fails.
std::optional<MountEstimate> EstimateMount(const Camera& camera,
                                           const std::vector<MountView>& views,
                                           double initial_height, std::string* error);

}  // namespace corral
