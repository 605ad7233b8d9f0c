// corral::TeamEstimate -> the IDL's TeamEstimate on corral/team_estimate: what
// one robot believes of its neighbours and the object, in its own frame, with
// covariances and stamps (for monitors, recorders and evaluation), and the
// checks a receiver applies before trusting one.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "corral.h"
#include "corral/estimation/estimator.h"

namespace corral::net {

// Robot `robot`'s estimate. The sample points into this object: keep it
// alive until the write returns. Precondition: at most 64 neighbours.
class EstimateMessage {
 public:
  EstimateMessage() = default;
  EstimateMessage(const EstimateMessage&) = delete;
  EstimateMessage& operator=(const EstimateMessage&) = delete;
  void Assign(int robot, uint32_t seq, const TeamEstimate& estimate);
  const corral_TeamEstimate& sample() const { return sample_; }

 private:
  corral_TeamEstimate sample_{};
  std::vector<corral_NeighbourPose> neighbours_;
};

struct PoseView {
  Pose2 pose;                                            // in the publisher's frame
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // (x, y, theta)
};

struct NeighbourView {
  int robot = 0;
  PoseView estimate;
  Nanoseconds stamp{0};
  bool heading_observed = false;
};

struct EstimateView {
  int robot = 0;
  Nanoseconds stamp{0};
  uint32_t seq = 0;
  std::vector<NeighbourView> neighbours;
  std::optional<PoseView> object;
  Nanoseconds object_stamp{0}, object_theta_stamp{0};
  bool object_fresh = false;
};

// Nothing, with the field and reason in *error, for an estimate whose key
// and header disagree, with a robot outside `team` (empty: any id) or itself
// among its neighbours, a number that is not finite, or a covariance that is
// asymmetric or has a negative variance.
std::optional<EstimateView> ReadEstimate(const corral_TeamEstimate& estimate,
                                         const std::vector<int>& team, std::string* error);

}  // namespace corral::net
