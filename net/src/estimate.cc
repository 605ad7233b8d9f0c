// TeamEstimate samples.
#include "corral/net/estimate.h"

#include <algorithm>
#include <cmath>

#include "corral/base/check.h"

namespace corral::net {
namespace {

corral_Pose2DCov Pose(const Pose2& pose, const Eigen::Matrix3d& covariance) {
  corral_Pose2DCov p{};
  p.x = pose.t.x();
  p.y = pose.t.y();
  p.theta = pose.theta;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) p.covariance[3 * r + c] = covariance(r, c);
  }
  return p;
}

// Empty when the pose can be trusted, else the reason.
std::string Check(const corral_Pose2DCov& p, PoseView* view) {
  if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.theta)) {
    return "pose not finite";
  }
  view->pose = Pose2(p.x, p.y, p.theta);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      const double v = p.covariance[3 * r + c];
      if (!std::isfinite(v)) return "covariance not finite";
      view->covariance(r, c) = v;
    }
  }
  if ((view->covariance - view->covariance.transpose()).cwiseAbs().maxCoeff() > 1e-12) {
    return "covariance asymmetric";
  }
  if ((view->covariance.diagonal().array() < 0.0).any()) return "covariance: negative variance";
  return "";
}

}  // namespace

void EstimateMessage::Assign(int robot, uint32_t seq, const TeamEstimate& estimate) {
  CORRAL_CHECK(estimate.neighbours.size() <= 64, "at most 64 neighbours in a TeamEstimate");
  neighbours_.clear();
  for (const NeighbourEstimate& n : estimate.neighbours) {
    corral_NeighbourPose p{};
    p.robot_id = static_cast<uint32_t>(n.estimate.robot.id);
    p.pose = Pose(n.estimate.robot.pose, n.estimate.covariance);
    p.stamp_ns = n.estimate.stamp.count();
    p.heading_observed = n.heading_observed;
    neighbours_.push_back(p);
  }
  sample_ = {};
  sample_.robot_id = static_cast<uint32_t>(robot);
  sample_.header.stamp_ns = estimate.stamp.count();
  sample_.header.robot_id = static_cast<uint32_t>(robot);
  sample_.header.seq = seq;
  sample_.neighbours._buffer = neighbours_.data();
  sample_.neighbours._length = static_cast<uint32_t>(neighbours_.size());
  sample_.neighbours._maximum = static_cast<uint32_t>(neighbours_.size());
  sample_.neighbours._release = false;
  sample_.has_object = estimate.object.has_value();
  if (estimate.object) {
    const ObjectEstimate& o = *estimate.object;
    sample_.object = Pose(Pose2(o.position, o.theta), estimate.object_covariance);
    sample_.object_stamp_ns = o.stamp.count();
    sample_.object_theta_stamp_ns = o.theta_stamp.count();
    sample_.object_fresh = estimate.object_fresh;
  }
}

std::optional<EstimateView> ReadEstimate(const corral_TeamEstimate& estimate,
                                         const std::vector<int>& team, std::string* error) {
  auto fail = [&](const std::string& why) {
    *error = "estimate of robot " + std::to_string(estimate.robot_id) + ": " + why;
    return std::nullopt;
  };
  auto known = [&](uint32_t id) {
    return team.empty() || std::find(team.begin(), team.end(), static_cast<int>(id)) != team.end();
  };
  if (estimate.robot_id != estimate.header.robot_id) {
    return fail("robot_id: differs from the header's");
  }
  if (!known(estimate.robot_id)) return fail("robot_id: not in the team");
  if (estimate.neighbours._length > 64 ||
      (estimate.neighbours._length > 0 && !estimate.neighbours._buffer)) {
    return fail("neighbours: malformed");
  }
  EstimateView v;
  v.robot = static_cast<int>(estimate.robot_id);
  v.stamp = Nanoseconds(estimate.header.stamp_ns);
  v.seq = estimate.header.seq;
  for (uint32_t i = 0; i < estimate.neighbours._length; ++i) {
    const corral_NeighbourPose& n = estimate.neighbours._buffer[i];
    const std::string name = "neighbours: robot " + std::to_string(n.robot_id);
    if (!known(n.robot_id)) return fail(name + " not in the team");
    if (n.robot_id == estimate.robot_id) return fail(name + " is the publisher");
    NeighbourView nv;
    nv.robot = static_cast<int>(n.robot_id);
    if (const std::string why = Check(n.pose, &nv.estimate); !why.empty()) {
      return fail(name + ": " + why);
    }
    nv.stamp = Nanoseconds(n.stamp_ns);
    nv.heading_observed = n.heading_observed;
    v.neighbours.push_back(nv);
  }
  if (estimate.has_object) {
    PoseView o;
    if (const std::string why = Check(estimate.object, &o); !why.empty()) {
      return fail("object: " + why);
    }
    v.object = o;
    v.object_stamp = Nanoseconds(estimate.object_stamp_ns);
    v.object_theta_stamp = Nanoseconds(estimate.object_theta_stamp_ns);
    v.object_fresh = estimate.object_fresh;
  }
  return v;
}

}  // namespace corral::net
