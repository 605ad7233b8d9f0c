// Private to corral_estimation: the validated, windowed bearings both the
// estimator and the linear baseline consume, and the closed-form geometry
// (rays, height planes, Procrustes, pose algebra) they share.
#pragma once

#include <optional>
#include <vector>

#include <Eigen/Core>

#include "corral/estimation/estimator.h"

namespace corral::estimation_internal {

// A planar pose as (x, y, theta), the layout of the Ceres parameter blocks.
using PoseVec = Eigen::Vector3d;

// One bearing of one detection, checked against the model.
struct Bearing {
  int observer = 0;
  Detection::Kind kind = Detection::Kind::kCollar;
  int target = 0;  // robot id (collar) or tag id
  int corner = 0;  // 0..3 for a tag corner, 0 for a collar
  int group = 0;   // index of its detection among the selected ones
  Nanoseconds stamp{0};
  bool newest = true;                 // of its (observer, kind, target)
  Eigen::Vector3d bearing;            // unit, camera frame
  Eigen::Matrix3d covariance;         // [rad^2]
  std::optional<double> range;        // collars only [m]
  std::optional<double> range_sigma;  // [m]
};

// The frames within [now - window, now], each detection checked (finite unit
// bearings, finite symmetric covariance, known ids, the right corner count),
// the newest detection(s) kept per (observer, kind, target), or with
// kConstantVelocity all of them. Counts every refusal into *summary.
std::vector<Bearing> SelectBearings(const TeamModel& model,
                                    const std::vector<FrameDetections>& frames, Nanoseconds now,
                                    const EstimatorOptions& options, EstimatorSummary* summary);

// The point a bearing aims at, in the frame of the observer's target
// (object frame for a tag corner, the seen robot's frame for a collar).
Eigen::Vector3d PointInTarget(const TeamModel& model, const Bearing& b);

struct Ray {
  Eigen::Vector3d origin;     // camera centre [m]
  Eigen::Vector3d direction;  // unit
};

// The bearing's ray in robot i's frame given robot_i_from_observer.
Ray RayInFrame(const TeamModel& model, const Bearing& b, const PoseVec& robot_i_from_observer);

// Where a ray meets the horizontal plane z = height, ahead of its origin;
// nullopt when it runs (nearly) parallel to it or away from it.
std::optional<Eigen::Vector3d> AtHeight(const Ray& ray, double height);

// The floor position of a seen robot's axis: from the range when given, else
// from the collar height plane.
std::optional<Eigen::Vector2d> CollarAxis(const Ray& ray, double collar_height,
                                          std::optional<double> range);

// frame_from_body minimizing sum |frame_from_body * body_i - frame_i|^2 (2D
// Procrustes); nullopt with fewer than 2 distinct points.
std::optional<PoseVec> Procrustes(const std::vector<Eigen::Vector2d>& in_body,
                                  const std::vector<Eigen::Vector2d>& in_frame);

// Pose algebra on (x, y, theta).
PoseVec Compose(const PoseVec& a_from_b, const PoseVec& b_from_c);
PoseVec Inverse(const PoseVec& a_from_b);

// The whitened squared norm threshold per residual kind.
inline double RangeChi2(const EstimatorOptions& o) { return o.outlier_chi2 / 2; }

}  // namespace corral::estimation_internal
