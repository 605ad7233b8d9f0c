// One robot's loop: eyes, estimator, goal, controller, lost-neighbour policy.
#include "corral/pipeline/robot_pipeline.h"

#include <algorithm>
#include <chrono>
#include <cmath>

namespace corral {
namespace {

using Steady = std::chrono::steady_clock;

double MillisecondsSince(Steady::time_point since) {
  return std::chrono::duration<double, std::milli>(Steady::now() - since).count();
}

}  // namespace

const char* ToString(GoalSource source) {
  switch (source) {
    case GoalSource::kNone:
      return "none";
    case GoalSource::kSighted:
      return "sighted";
    case GoalSource::kShared:
      return "shared";
    case GoalSource::kTeamFile:
      return "team_file";
    case GoalSource::kCarried:
      return "carried";
  }
  return "?";
}

EstimatorOptions ForUnicycles(EstimatorOptions options, const UnicycleLimits& limits,
                              double control_period) {
  options.robot_turn_rate_sigma =
      std::max(options.robot_turn_rate_sigma, 0.5 * limits.max_turn_rate);
  options.angular_acceleration_sigma = std::max(options.angular_acceleration_sigma,
                                                limits.max_turn_accel * std::sqrt(control_period));
  return options;
}

bool RobotPipelineOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& why) {
    *error = why;
    return false;
  };
  if (!team.Robot(id)) return fail("id: robot " + std::to_string(id) + " is not in the team");
  if (!camera) return fail("camera: robot " + std::to_string(id) + " has no camera");
  if (!mounts.count(id)) return fail("mounts: no camera mount for robot " + std::to_string(id));
  for (const auto& [robot, mount] : mounts) {
    if (!team.Robot(robot)) {
      return fail("mounts: robot " + std::to_string(robot) + " is not in the team");
    }
  }
  if (eyes.tag_search_lag < 0) return fail("eyes.tag_search_lag: must be >= 0 [frames]");
  if (!(share_delay >= 0) || !std::isfinite(share_delay)) {
    return fail("share_delay: must be a finite delay >= 0 [s]");
  }
  std::string why;
  if (!MakeTeamModel(team, mounts).IsValid(&why)) return fail("team model: " + why);
  if (!estimator.IsValid(&why)) return fail("estimator: " + why);
  if (!controller.IsValid(&why)) return fail("controller: " + why);
  return true;
}

std::optional<RobotPipeline> RobotPipeline::Create(const RobotPipelineOptions& options,
                                                   std::string* error) {
  if (!options.IsValid(error)) return std::nullopt;
  const Eigen::Isometry3d& mount = options.mounts.at(options.id);
  std::optional<Eyes> eyes =
      Eyes::Create(*options.camera, mount, &options.team, options.id, options.eyes, error);
  if (!eyes) return std::nullopt;
  RobotPipeline robot(
      options.id, *std::move(eyes),
      TeamEstimator(options.id, MakeTeamModel(options.team, options.mounts), options.estimator),
      ObjectModel(options.team.scene.object), options.controller, mount,
      FromSeconds(options.share_delay));
  robot.unicycle_ = options.unicycle;
  robot.commanded_motion_ = options.commanded_motion;
  robot.commanded_motion_sigma_ = options.commanded_motion_sigma;
  robot.expect_tags_ = options.eyes.expect_tags;
  if (options.goal_from_team_file && options.team.scene.goal) {
    robot.goal_in_object_ = options.team.scene.object_pose.Inverse() * *options.team.scene.goal;
  }
  return robot;
}

RobotPipeline::RobotPipeline(int id, Eyes eyes, TeamEstimator estimator, ObjectModel object,
                             ControllerOptions controller_options,
                             const Eigen::Isometry3d& robot_from_camera, Nanoseconds share_delay)
    : id_(id),
      eyes_(std::move(eyes)),
      estimator_(std::move(estimator)),
      object_(object),
      controller_options_(controller_options),
      controller_(object_, controller_options_),
      robot_from_camera_(robot_from_camera),
      share_delay_(share_delay),
      goal_(id, estimator_.model()) {}

bool RobotPipeline::See(const cv::Mat& image, Nanoseconds stamp, FrameDetections* own,
                        std::string* error, Eyes::SeeTimes* times) {
  return eyes_.See(image, stamp, own, error, nullptr, times);
}

void RobotPipeline::Receive(const FrameDetections& shared) { held_.push_back(shared); }

RobotStep RobotPipeline::Step(Nanoseconds now, const FrameDetections& own,
                              const std::optional<BodyVelocity>& odometry) {
  RobotStep step;
  step.stamp = now;
  const Steady::time_point t0 = Steady::now();
  estimator_.Add(own);
  goal_.Add(own);
  std::erase_if(held_, [&](const FrameDetections& f) {
    if (f.stamp + share_delay_ > now) return false;
    estimator_.Add(f);
    goal_.Add(f);
    heard_.insert(f.observer);
    ++step.shared_frames;
    return true;
  });
  // The motion since the previous step: measured, or the command that was
  // in force (the controller's u is the body's planar velocity, no turn).
  BodyVelocity motion;
  if (odometry) {
    motion = *odometry;
  } else if (unicycle_) {
    const double dt = stepped_ ? std::max(0.0, ToSeconds(now - *stepped_)) : 0.0;
    tracked_ = TrackVelocity(Pose2(), commanded_, tracked_, dt, *unicycle_);
    motion.twist << tracked_.v, 0.0, tracked_.omega;
  } else {
    motion.twist << commanded_.x(), commanded_.y(), 0.0;
  }
  if (odometry) {
    step.estimate = estimator_.Solve(now, *odometry);
  } else if (commanded_motion_ && stepped_) {
    BodyVelocity commanded = motion;
    commanded.covariance = commanded_motion_sigma_.cwiseAbs2().asDiagonal();
    step.estimate = estimator_.Solve(now, commanded);
  } else {
    step.estimate = estimator_.Solve(now);
  }
  stepped_ = now;
  if (expect_tags_) {
    if (auto tags = ExpectedTags(step.estimate, estimator_.model(), robot_from_camera_)) {
      eyes_.Expect(*std::move(tags), now);
    }
  }
  step.times.estimate_ms = MillisecondsSince(t0);

  const Steady::time_point t1 = Steady::now();
  bool seeded = false;
  if (goal_in_object_ && !goal_.goal() && step.estimate.object && step.estimate.object_fresh) {
    // g = t + R(theta) g_o: its covariance from the object's (x, y, theta).
    const ObjectEstimate& o = *step.estimate.object;
    const Pose2 robot_from_object(o.position, o.theta);
    const Vec2 arm = Rotate(*goal_in_object_, o.theta);
    Eigen::Matrix<double, 2, 3> j;
    j << 1.0, 0.0, -arm.y(), 0.0, 1.0, arm.x();
    goal_.Seed(now, robot_from_object * *goal_in_object_,
               j * step.estimate.object_covariance * j.transpose());
    seeded = true;
  }
  const std::optional<GoalEstimate>& goal = goal_.Update(step.estimate, &motion);
  if (goal) {
    step.goal = goal->position;
    if (GoalInRobotFrame(own, robot_from_camera_)) {
      step.goal_source = GoalSource::kSighted;
    } else if (seeded && goal->sightings == 0) {
      step.goal_source = GoalSource::kTeamFile;
    } else {
      step.goal_source =
          goal->sightings > 0 && goal->stamp == now ? GoalSource::kShared : GoalSource::kCarried;
    }
  }
  commanded_ = Vec2::Zero();
  if (step.estimate.object) {
    ControllerInput in;
    in.now = now;
    in.self.robot = {id_, Pose2(), estimator_.model().robots.at(id_).footprint};
    in.self.stamp = now;
    // A lost robot's body stays where it stopped (its neighbours still see
    // it): no longer part of the cage, an obstacle in its way.
    for (const RobotEstimate& other : step.estimate.Others()) {
      (lost_.count(other.robot.id) ? in.obstacles : in.others).push_back(other);
    }
    in.object = *step.estimate.object;
    in.enclosing = enclosing_;
    step.enclosing = enclosing_;
    // No goal: u_T = 0 (eq. 3 at its minimum), so eq. (5) holds closure and
    // nothing carries the object toward a goal the robot does not know.
    in.goal = step.goal.value_or(in.object.position);
    if (lost_ != controller_lost_) {
      controller_ = ClosureController(object_, controller_options_);
      controller_lost_ = lost_;
    }
    ControllerOutput u = controller_.Step(in);
    if (!step.goal && u.mode == Mode::kGoToGoal) u.mode = Mode::kMaintainClosure;
    for (const RobotEstimate& other : in.others) {
      if (!heard_.count(other.robot.id)) step.unheard.push_back(other.robot.id);
    }
    std::sort(step.unheard.begin(), step.unheard.end());
    // Holding or carrying is acting on closure too, whatever this step's check.
    if (!step.unheard.empty() && (u.closure_achieved || u.mode != Mode::kEnclose)) {
      step.stopped_for_unheard = true;
    } else if (!lost_.empty() && !u.closure_achieved) {
      step.stopped_for_lost = true;  // stop: the cage needs the lost
    } else {
      commanded_ = u.u;
      step.control = u;
    }
  }
  step.times.control_ms = MillisecondsSince(t1);
  return step;
}

void TeammateModes::Observe(int robot, Nanoseconds stamp, bool enclosing) {
  std::map<Nanoseconds, bool>& kept = statuses_[robot];
  kept[stamp] = enclosing;
  if (kept.size() > kKept) kept.erase(kept.begin());
}

std::vector<int> TeammateModes::Enclosing(Nanoseconds now, int self) const {
  std::vector<int> ids;
  for (const auto& [id, kept] : statuses_) {
    if (id == self) continue;
    const auto after = kept.lower_bound(now);
    if (after != kept.begin() && std::prev(after)->second) ids.push_back(id);
  }
  return ids;
}

}  // namespace corral
