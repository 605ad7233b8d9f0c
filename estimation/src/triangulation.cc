// The linear baseline: ray/plane placement of the neighbours, linear
// least-squares ray intersection of every tag corner, a Procrustes fit.
#include <cmath>
#include <map>

#include <Eigen/Cholesky>

#include "corral/estimation/estimator.h"
#include "observations.h"

namespace corral {
namespace {

namespace ei = estimation_internal;
using ei::Bearing;
using ei::PoseVec;

// argmin_x sum_k |(I - d_k d_k^T)(x - o_k)|^2 + (x.z - height)^2: the rays'
// perpendicular distances plus the point's known height (DLT-like, linear).
std::optional<Eigen::Vector3d> Intersect(const std::vector<ei::Ray>& rays, double height) {
  if (rays.empty()) return std::nullopt;
  Eigen::Matrix3d a = Eigen::Vector3d::UnitZ() * Eigen::Vector3d::UnitZ().transpose();
  Eigen::Vector3d rhs = height * Eigen::Vector3d::UnitZ();
  for (const ei::Ray& r : rays) {
    const Eigen::Matrix3d p = Eigen::Matrix3d::Identity() - r.direction * r.direction.transpose();
    a += p;
    rhs += p * r.origin;
  }
  const Eigen::LDLT<Eigen::Matrix3d> ldlt(a);
  if (ldlt.info() != Eigen::Success) return std::nullopt;
  return ldlt.solve(rhs);
}

}  // namespace

TeamEstimate LinearTriangulation(int self_id, const TeamModel& model,
                                 const std::vector<FrameDetections>& frames, Nanoseconds now,
                                 const EstimatorOptions& options) {
  TeamEstimate out;
  out.stamp = now;
  out.self.robot = {self_id, Pose2(), model.robots.at(self_id).footprint};
  out.self.stamp = now;
  // No motion model: the newest detection per (observer, target) only.
  EstimatorOptions newest_only = options;
  newest_only.motion = MotionModel::kAgeing;
  const std::vector<Bearing> bearings =
      ei::SelectBearings(model, frames, now, newest_only, &out.summary);

  std::map<int, PoseVec> pose{{self_id, PoseVec::Zero()}};
  std::map<int, Eigen::Vector2d> position{{self_id, Eigen::Vector2d::Zero()}};
  // Neighbours: rays of already placed robots toward each collar, then the
  // heading from the robot's own collar bearings toward placed robots.
  for (size_t pass = 0; pass < model.robots.size(); ++pass) {
    bool changed = false;
    for (const auto& [k, robot] : model.robots) {
      if (position.count(k)) continue;
      std::vector<ei::Ray> rays;
      for (const Bearing& b : bearings) {
        if (b.kind == Detection::Kind::kCollar && b.target == k && pose.count(b.observer)) {
          rays.push_back(ei::RayInFrame(model, b, pose.at(b.observer)));
        }
      }
      if (const auto p = Intersect(rays, robot.collar_height)) {
        position[k] = p->head<2>();
        changed = true;
      }
    }
    for (const auto& [k, p] : position) {
      if (pose.count(k)) continue;
      Eigen::Vector2d sum = Eigen::Vector2d::Zero();
      for (const Bearing& b : bearings) {
        if (b.observer != k || b.kind != Detection::Kind::kCollar || !position.count(b.target)) {
          continue;
        }
        const Eigen::Vector3d in_robot = model.robots.at(k).robot_from_camera.linear() * b.bearing;
        const Eigen::Vector2d to = position.at(b.target) - p;
        const double theta = std::atan2(to.y(), to.x()) - std::atan2(in_robot.y(), in_robot.x());
        sum += Eigen::Vector2d(std::cos(theta), std::sin(theta));
      }
      if (sum.norm() > 1e-9) {
        pose[k] = PoseVec(p.x(), p.y(), std::atan2(sum.y(), sum.x()));
        changed = true;
      }
    }
    if (!changed) break;
  }
  for (const auto& [k, p] : position) {
    if (k == self_id) continue;
    NeighbourEstimate n;
    n.heading_observed = pose.count(k) > 0;
    n.estimate.robot = {k, Pose2(p.x(), p.y(), n.heading_observed ? pose.at(k).z() : 0.0),
                        model.robots.at(k).footprint};
    n.estimate.stamp = now;
    out.neighbours.push_back(n);
  }

  // The object: each corner triangulated from every placed robot's ray.
  std::map<std::pair<int, int>, std::vector<ei::Ray>> corner_rays;
  Nanoseconds newest{0};
  for (const Bearing& b : bearings) {
    if (b.kind != Detection::Kind::kTag || !pose.count(b.observer)) continue;
    corner_rays[{b.target, b.corner}].push_back(ei::RayInFrame(model, b, pose.at(b.observer)));
    newest = std::max(newest, b.stamp);
    ++out.summary.used_bearings;
  }
  std::vector<Eigen::Vector2d> in_object, in_i;
  for (const auto& [key, rays] : corner_rays) {
    const Eigen::Vector3d c = model.object_tags.at(key.first)[key.second];
    if (const auto p = Intersect(rays, c.z())) {
      in_object.push_back(c.head<2>());
      in_i.push_back(p->head<2>());
    }
  }
  if (const auto fit = ei::Procrustes(in_object, in_i)) {
    ObjectEstimate e;
    e.position = fit->head<2>();
    e.theta = WrapAngle(fit->z());
    e.stamp = e.theta_stamp = newest;
    out.object = e;
    out.object_fresh = true;
  }
  return out;
}

}  // namespace corral
