// The goal in one robot's own frame, from its own sightings of the goal marker
// and those its neighbours share (brought into its frame through its estimates
// of them), carried through its own motion between sightings. Every robot
// fuses the same shared sightings, so the team agrees on u_T (eq. 3), which
// Proposition 5 needs.
#pragma once

#include <map>
#include <optional>
#include <string>

#include <Eigen/Core>

#include "corral/base/time.h"
#include "corral/control/geometry.h"
#include "corral/estimation/estimator.h"
#include "corral/perception/detection.h"

namespace corral {

struct GoalTrackerOptions {
  // Sightings older than this before the update's stamp are not used.
  Nanoseconds window = FromSeconds(0.3);
  // The motion robot i's frame is carried through between updates is
  // uncertain by this much per axis [m/s] (and, without a motion, assumed
  // zero with this spread).
  double motion_sigma = 0.05;
  // Added to every sighting's standard deviation per axis [m]: the marker's
  // centre is a blob's, not a point's.
  double min_sighting_sigma = 0.01;
  // A sighting whose squared Mahalanobis distance from the carried estimate
  // exceeds this (chi^2 with 2 dof: 13.8 is the 99.9 % quantile) is rejected.
  double outlier_chi2 = 13.8;

  bool IsValid(std::string* error) const;
};

struct GoalEstimate {
  Vec2 position = Vec2::Zero();                          // in robot i's frame [m]
  Eigen::Matrix2d covariance = Eigen::Matrix2d::Zero();  // [m^2]
  Nanoseconds stamp{0};                                  // the update's reference stamp
  Nanoseconds sighting_stamp{0};                         // of the newest sighting fused
  int sightings = 0;                                     // fused at this update
  int rejected = 0;                                      // gated out at this update
};

// The goal marker's centre on the floor in the frame of the robot whose camera
// is mounted at robot_from_camera, from a goal detection's bearing (its ray
// meets the floor z = 0), with the covariance of that point from the bearing's
// [m^2]; nothing when the ray does not point below the horizon.
std::optional<Vec2> GoalOnFloor(const Detection& goal, const Eigen::Isometry3d& robot_from_camera,
                                Eigen::Matrix2d* covariance = nullptr);

class GoalTracker {
 public:
  // Preconditions: model.IsValid(), options.IsValid(), model.robots holds self_id.
  GoalTracker(int self_id, TeamModel model, GoalTrackerOptions options = {});

  // Buffers the newest goal detection of a frame (own or a neighbour's);
  // frames without one are ignored. Each sighting is fused by one Update.
  void Add(const FrameDetections& frame);

  // The goal at estimate.stamp in robot i's frame there: the previous goal
  // carried through robot i's own body velocity since the previous update
  // (`motion`: odometry or the command it followed; nullptr: none known),
  // fused with the newest buffered, not yet fused sighting of every observer
  // i can place (itself, or a neighbour of `estimate`) within the window.
  // Nothing until some robot has seen the goal.
  const std::optional<GoalEstimate>& Update(const TeamEstimate& estimate,
                                            const BodyVelocity* motion = nullptr);

  // Starts the estimate at `goal` (robot i's frame at `stamp`) with that
  // covariance, when there is none yet: a goal given in a frame the team
  // shares rather than sighted. Later sightings refine or replace it.
  void Seed(Nanoseconds stamp, const Vec2& goal, const Eigen::Matrix2d& covariance);

  const std::optional<GoalEstimate>& goal() const { return goal_; }
  void Reset();

 private:
  int self_id_;
  TeamModel model_;
  GoalTrackerOptions options_;
  std::map<int, std::pair<Nanoseconds, Detection>> sightings_;  // newest per observer
  std::optional<GoalEstimate> goal_;
};

}  // namespace corral
