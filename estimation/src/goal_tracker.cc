// The goal tracker: a two-state Kalman filter in robot i's moving frame.
#include "corral/estimation/goal_tracker.h"

#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>

#include "corral/base/check.h"

namespace corral {
namespace {

// The pose, in the frame at the start, of a body that moved at constant body
// twist (vx, vy, omega) for dt [s] (SE(2) exponential).
Pose2 Integrate(const Eigen::Vector3d& twist, double dt) {
  const double th = twist.z() * dt;
  const Vec2 v = twist.head<2>() * dt;
  if (std::abs(th) < 1e-9) return Pose2(v, th);
  const double s = std::sin(th) / th, c = (1.0 - std::cos(th)) / th;
  return Pose2(Vec2(s * v.x() - c * v.y(), c * v.x() + s * v.y()), th);
}

Eigen::Matrix2d Rotation(double theta) { return Eigen::Rotation2Dd(theta).toRotationMatrix(); }

}  // namespace

bool GoalTrackerOptions::IsValid(std::string* error) const {
  auto fail = [&](const char* why) {
    if (error) *error = why;
    return false;
  };
  if (!(window > Nanoseconds(0))) return fail("goal tracker: window must be positive");
  if (!(motion_sigma >= 0.0)) return fail("goal tracker: motion_sigma must not be negative");
  if (!(min_sighting_sigma > 0.0)) return fail("goal tracker: min_sighting_sigma must be positive");
  if (!(outlier_chi2 > 0.0)) return fail("goal tracker: outlier_chi2 must be positive");
  return true;
}

std::optional<Vec2> GoalOnFloor(const Detection& goal, const Eigen::Isometry3d& robot_from_camera,
                                Eigen::Matrix2d* covariance) {
  if (goal.kind != Detection::Kind::kGoal || goal.bearings.empty()) return std::nullopt;
  const Eigen::Vector3d c = robot_from_camera.translation();
  // p(b) = c + r h / -r_z with r = R b: the floor point of bearing b.
  auto floor = [&](const Eigen::Vector3d& b, Vec2* p) {
    const Eigen::Vector3d r = robot_from_camera.linear() * b;
    if (!(r.z() < -1e-6)) return false;
    const Eigen::Vector3d q = c + r * (c.z() / -r.z());
    *p = Vec2(q.x(), q.y());
    return true;
  };
  Vec2 p;
  if (!floor(goal.bearings[0], &p)) return std::nullopt;
  if (covariance) {
    covariance->setZero();
    if (!goal.bearing_covariances.empty()) {
      // Central differences of p in b (the covariance lies in b's tangent
      // plane, so the radial derivative does not contribute).
      Eigen::Matrix<double, 2, 3> j;
      const double h = 1e-6;
      for (int k = 0; k < 3; ++k) {
        Vec2 plus, minus;
        if (!floor(goal.bearings[0] + h * Eigen::Vector3d::Unit(k), &plus) ||
            !floor(goal.bearings[0] - h * Eigen::Vector3d::Unit(k), &minus)) {
          return std::nullopt;
        }
        j.col(k) = (plus - minus) / (2 * h);
      }
      *covariance = j * goal.bearing_covariances[0] * j.transpose();
    }
  }
  return p;
}

GoalTracker::GoalTracker(int self_id, TeamModel model, GoalTrackerOptions options)
    : self_id_(self_id), model_(std::move(model)), options_(std::move(options)) {
  std::string error;
  CORRAL_CHECK(options_.IsValid(&error), error.c_str());
  CORRAL_CHECK(model_.IsValid(&error), error.c_str());
  CORRAL_CHECK(model_.robots.count(self_id_), "the goal tracker's robot is not in the team");
}

void GoalTracker::Add(const FrameDetections& frame) {
  if (!model_.robots.count(frame.observer)) return;
  for (const Detection& d : frame.detections) {
    if (d.kind != Detection::Kind::kGoal || d.bearings.empty()) continue;
    auto it = sightings_.find(frame.observer);
    if (it == sightings_.end() || it->second.first <= frame.stamp) {
      sightings_[frame.observer] = {frame.stamp, d};
    }
    return;
  }
}

void GoalTracker::Seed(Nanoseconds stamp, const Vec2& goal, const Eigen::Matrix2d& covariance) {
  if (goal_) return;
  goal_.emplace();
  goal_->position = goal;
  goal_->covariance = covariance;
  goal_->stamp = stamp;
  goal_->sighting_stamp = stamp;
}

void GoalTracker::Reset() {
  sightings_.clear();
  goal_.reset();
}

const std::optional<GoalEstimate>& GoalTracker::Update(const TeamEstimate& estimate,
                                                       const BodyVelocity* motion) {
  const Nanoseconds now = estimate.stamp;
  const double var_motion = options_.motion_sigma * options_.motion_sigma;
  // Predict: the goal is fixed in the world, robot i's frame moved by
  // `motion` since the previous update.
  if (goal_ && now > goal_->stamp) {
    const double dt = ToSeconds(now - goal_->stamp);
    const Eigen::Vector3d twist = motion ? motion->twist : Eigen::Vector3d::Zero();
    const Pose2 delta = Integrate(twist, dt);  // new frame in the old one
    const Eigen::Matrix2d r = Rotation(-delta.theta);
    goal_->position = delta.Inverse() * goal_->position;
    goal_->covariance =
        r * goal_->covariance * r.transpose() + dt * dt * var_motion * Eigen::Matrix2d::Identity();
    if (motion) goal_->covariance += dt * dt * motion->covariance.topLeftCorner<2, 2>();
    goal_->stamp = now;
    goal_->sightings = 0;
    goal_->rejected = 0;
  }
  // Every observer's newest sighting in the window, in robot i's frame now.
  struct Sighting {
    Vec2 z;
    Eigen::Matrix2d r;
    Nanoseconds stamp;
  };
  std::vector<Sighting> sightings;
  std::vector<int> used;  // each sighting is fused once
  for (auto it = sightings_.begin(); it != sightings_.end();) {
    const auto& [stamp, detection] = it->second;
    if (stamp < now - options_.window) {
      it = sightings_.erase(it);
      continue;
    }
    const int observer = it->first;
    ++it;
    if (stamp > now) continue;
    Eigen::Matrix2d cov;
    const std::optional<Vec2> in_observer =
        GoalOnFloor(detection, model_.robots.at(observer).robot_from_camera, &cov);
    if (!in_observer) continue;
    const double age = ToSeconds(now - stamp);
    Sighting s{*in_observer, cov, stamp};
    if (observer == self_id_) {
      // Robot i's own older sighting: carried through its motion since.
      const Pose2 delta =
          Integrate(motion ? motion->twist : Eigen::Vector3d::Zero(), age).Inverse();
      s.z = delta * s.z;
      s.r = Rotation(delta.theta) * s.r * Rotation(delta.theta).transpose();
    } else {
      const NeighbourEstimate* n = estimate.Find(observer);
      if (!n) continue;  // an observer robot i cannot place
      // The observer's frame at the sighting, in its frame now.
      const Pose2 then = n->velocity ? Integrate(n->velocity->twist, age).Inverse() : Pose2();
      const Pose2 i_from_then = n->estimate.robot.pose * then;
      const Vec2 in_now_frame = then * s.z;
      const Eigen::Matrix2d rot = Rotation(i_from_then.theta);
      // d z / d (x, y, theta) of robot i <- observer, and the sighting itself.
      Eigen::Matrix<double, 2, 3> j;
      j.leftCols<2>().setIdentity();
      j.col(2) = Rotation(n->estimate.robot.pose.theta) * Vec2(-in_now_frame.y(), in_now_frame.x());
      s.z = i_from_then * s.z;
      s.r = rot * s.r * rot.transpose() + j * n->estimate.covariance * j.transpose();
    }
    const double floor = options_.min_sighting_sigma;
    s.r += (floor * floor + age * age * var_motion) * Eigen::Matrix2d::Identity();
    sightings.push_back(s);
    used.push_back(observer);
  }
  for (int observer : used) sightings_.erase(observer);
  if (sightings.empty()) return goal_;
  // Sequential Kalman updates from `prior` (none: the first sighting starts
  // the estimate), each sighting gated against the estimate so far.
  auto fuse = [&](const std::optional<GoalEstimate>& prior) {
    GoalEstimate next;
    bool have_prior = false;
    if (prior) {
      next = *prior;
      have_prior = true;
    }
    next.stamp = now;
    next.sightings = 0;
    next.rejected = 0;
    for (const Sighting& s : sightings) {
      if (!have_prior) {
        next.position = s.z;
        next.covariance = s.r;
        have_prior = true;
      } else {
        const Eigen::Matrix2d innovation_cov = next.covariance + s.r;
        const Vec2 innovation = s.z - next.position;
        const Eigen::LDLT<Eigen::Matrix2d> ldlt(innovation_cov);
        if (innovation.dot(ldlt.solve(innovation)) > options_.outlier_chi2) {
          ++next.rejected;
          continue;
        }
        const Eigen::Matrix2d gain = next.covariance * innovation_cov.inverse();
        next.position += gain * innovation;
        next.covariance = (Eigen::Matrix2d::Identity() - gain) * next.covariance;
        next.covariance = 0.5 * (next.covariance + next.covariance.transpose()).eval();
      }
      ++next.sightings;
      next.sighting_stamp = std::max(next.sighting_stamp, s.stamp);
    }
    return next;
  };
  GoalEstimate next = fuse(goal_);
  // Every sighting disagrees with the carried goal: the carried one is what
  // drifted (a motion it was not told of), so start again from the sightings.
  if (next.sightings == 0 && goal_) {
    const int rejected = next.rejected;
    next = fuse(std::nullopt);
    next.rejected = rejected;
  }
  goal_ = next;
  return goal_;
}

}  // namespace corral
