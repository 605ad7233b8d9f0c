// Private to corral_estimation: TeamEstimator's closed-form seeds, the
// detections in their observers' frames and the search for the placement
// most of them agree with (behind a header so tests/estimation/seed_test can
// hold the search against a reference).
#pragma once

#include <array>
#include <map>
#include <optional>
#include <set>
#include <vector>

#include <Eigen/Core>

#include "corral/estimation/estimator.h"
#include "observations.h"

namespace corral::estimation_internal {

// One detection as its observer sees it in its own frame: a collar ray meets
// the collar's height plane (or uses the range) -> the seen robot's position;
// a tag's corner rays meet their heights and a 2D Procrustes fit gives the
// object's pose.
struct View {
  static constexpr int kMaxRays = 4;
  const Bearing* first = nullptr;  // its bearings are first[0 .. count)
  int count = 0;
  std::optional<Eigen::Vector2d> collar;        // observer_from_robot position [m]
  std::optional<PoseVec> observer_from_object;  // tags
  // For the agreement: the rays in the observer's frame, the points they aim
  // at in the target's [m].
  Eigen::Vector3d origin;
  std::array<Eigen::Vector3d, kMaxRays> direction;
  std::array<Eigen::Vector3d, kMaxRays> point;
  const Bearing& b() const { return *first; }
};

// The views of `bearings`, consecutive bearings of one group in one view.
std::vector<View> LocalViews(const TeamModel& model, const std::vector<Bearing>& bearings);

// Poses in robot i's frame: robot_i_from_robot_j per placed neighbour j (j !=
// i), which of them have an estimated heading, robot_i_from_object.
struct Placement {
  std::map<int, PoseVec> robots;
  std::set<int> heading_free;
  std::optional<PoseVec> object;
};

// The seed of robot `self_id`'s solve from `views` (estimator.cc explains the
// search); `previous`, when given, lends unobserved headings.
Placement Seed(int self_id, const TeamModel& model, const std::vector<View>& views,
               const EstimatorOptions& options, const TeamEstimate* previous);

// The previous estimate `warm` (robot i's frame) as a seed: as it is when
// every one of `views` agrees with it (Agreement > 0: its observer placed
// with a heading, its target placed, each ray within
// options.consensus_distance of the point it predicts; no seed the search
// could find has more views agreeing), else improved by the search's climb
// from it (each move the one that raises the agreement most, until none
// does). all_agree says which.
struct WarmSeed {
  Placement placement;
  bool all_agree = false;
};
WarmSeed ClimbFrom(int self_id, const TeamModel& model, const std::vector<View>& views,
                   const EstimatorOptions& options, const Placement& warm);

}  // namespace corral::estimation_internal
