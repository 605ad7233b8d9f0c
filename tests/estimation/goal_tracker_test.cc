// Tests of the goal tracker: the floor point of a goal bearing and its
// covariance against sampling, a goal only a neighbour sees brought into a
// robot's frame, the goal carried through the robot's own motion, a team that
// agrees on the goal from shared sightings, and a wrong sighting gated out.
#include "corral/estimation/goal_tracker.h"

#include <random>

#include <gtest/gtest.h>

#include "team_model.h"

namespace corral {
namespace {

using estimation_test::MakeModel;

const Eigen::Isometry3d kMount = DownLookingMount(0.45, 0);

// The goal detection robot `observer` at world_from_robot makes of a goal at
// `goal` (world), its bearing blurred by `sigma` [rad] with that covariance.
FrameDetections Sighting(int observer, const Pose2& world_from_robot, const Vec2& goal,
                         Nanoseconds stamp, double sigma = 0.0, std::mt19937* rng = nullptr) {
  const Vec2 in_robot = world_from_robot.Inverse() * goal;
  Eigen::Vector3d b =
      (kMount.inverse() * Eigen::Vector3d(in_robot.x(), in_robot.y(), 0.0)).normalized();
  // An orthonormal basis of b's tangent plane.
  const Eigen::Vector3d e1 = b.unitOrthogonal(), e2 = b.cross(e1);
  if (rng) {
    std::normal_distribution<double> g(0.0, sigma);
    b = (b + g(*rng) * e1 + g(*rng) * e2).normalized();
  }
  Detection d;
  d.kind = Detection::Kind::kGoal;
  d.pixels = {Eigen::Vector2d(0, 0)};
  d.bearings = {b};
  d.bearing_covariances = {sigma * sigma * (e1 * e1.transpose() + e2 * e2.transpose())};
  return {stamp, observer, {d}};
}

// Robot `self`'s estimate at `stamp` with every other robot of `world` placed
// exactly (covariance `cov` each).
TeamEstimate EstimateOf(int self, const std::map<int, Pose2>& world, Nanoseconds stamp,
                        const Eigen::Matrix3d& cov = Eigen::Matrix3d::Zero()) {
  TeamEstimate e;
  e.stamp = stamp;
  for (const auto& [id, pose] : world) {
    if (id == self) continue;
    NeighbourEstimate n;
    n.estimate.robot = {id, world.at(self).Inverse() * pose, Footprint::Point()};
    n.estimate.covariance = cov;
    n.estimate.stamp = stamp;
    e.neighbours.push_back(n);
  }
  return e;
}

TEST(GoalOnFloor, RecoversTheFloorPointAndItsSpread) {
  const Vec2 goal(1.7, -0.6);
  const FrameDetections f = Sighting(1, Pose2(), goal, Nanoseconds(0), 0.004);
  Eigen::Matrix2d cov;
  const std::optional<Vec2> p = GoalOnFloor(f.detections[0], kMount, &cov);
  ASSERT_TRUE(p);
  EXPECT_LT((*p - goal).norm(), 1e-9);
  // The oracle: the spread of the floor points of sampled bearings.
  std::mt19937 rng(3);
  Eigen::Matrix2d sampled = Eigen::Matrix2d::Zero();
  const int n = 4000;
  for (int k = 0; k < n; ++k) {
    const FrameDetections s = Sighting(1, Pose2(), goal, Nanoseconds(0), 0.004, &rng);
    const Vec2 e = *GoalOnFloor(s.detections[0], kMount) - goal;
    sampled += e * e.transpose() / n;
  }
  EXPECT_NEAR(cov(0, 0), sampled(0, 0), 0.1 * sampled.trace());
  EXPECT_NEAR(cov(1, 1), sampled(1, 1), 0.1 * sampled.trace());
  EXPECT_NEAR(cov(0, 1), sampled(0, 1), 0.1 * sampled.trace());
  // A ray at or above the horizon meets no floor.
  Detection up = f.detections[0];
  up.bearings[0] = kMount.inverse().linear() * Eigen::Vector3d(1, 0, 0.01).normalized();
  EXPECT_FALSE(GoalOnFloor(up, kMount));
}

// Robot 2 never sees the goal (the object hides it); robot 1 does and shares
// it: robot 2's goal is robot 1's sighting brought through its estimate of
// robot 1. Without robot 1's frame robot 2 has no goal at all.
TEST(GoalTracker, AGoalOnlyANeighbourSeesIsShared) {
  const std::map<int, Pose2> world = {{1, Pose2(0.6, 0.1, 0.4)}, {2, Pose2(-0.5, 0.2, 2.5)}};
  const Vec2 goal(2.5, -1.0);
  GoalTracker tracker(2, MakeModel(2, 4));
  const Nanoseconds t(1'000'000'000);
  EXPECT_FALSE(tracker.Update(EstimateOf(2, world, t)));
  tracker.Add(Sighting(1, world.at(1), goal, t));
  const std::optional<GoalEstimate>& g = tracker.Update(EstimateOf(2, world, t));
  ASSERT_TRUE(g);
  EXPECT_LT((g->position - world.at(2).Inverse() * goal).norm(), 1e-9);
  EXPECT_EQ(g->sightings, 1);
  // A neighbour it cannot place brings nothing.
  GoalTracker alone(2, MakeModel(2, 4));
  alone.Add(Sighting(1, world.at(1), goal, t));
  EXPECT_FALSE(alone.Update(EstimateOf(2, {{2, world.at(2)}}, t)));
}

// Between sightings the goal is carried through the robot's own body twist:
// with the twist the robot really drove, it stays on the true goal.
TEST(GoalTracker, TheGoalMovesWithTheRobotBetweenSightings) {
  const Vec2 goal(2.0, 1.0);
  for (const Eigen::Vector3d& twist :
       {Eigen::Vector3d(0.1, 0.0, 0.0), Eigen::Vector3d(0.08, -0.03, 0.3)}) {
    Pose2 pose(0.2, -0.3, 0.5);
    GoalTracker tracker(1, MakeModel(1, 4));
    Nanoseconds t(0);
    tracker.Add(Sighting(1, pose, goal, t));
    ASSERT_TRUE(tracker.Update(EstimateOf(1, {{1, pose}}, t)));
    BodyVelocity v;
    v.twist = twist;
    const double dt = 0.1;
    for (int k = 0; k < 50; ++k) {
      // The exact SE(2) motion, integrated finely.
      for (int s = 0; s < 100; ++s) {
        pose = pose * Pose2(twist.head<2>() * dt / 100, twist.z() * dt / 100);
      }
      t += FromSeconds(dt);
      tracker.Update(EstimateOf(1, {{1, pose}}, t), &v);
    }
    const GoalEstimate& g = *tracker.goal();
    EXPECT_LT((g.position - pose.Inverse() * goal).norm(), 2e-4) << twist.transpose();
    EXPECT_EQ(g.sightings, 0);  // carried: the one sighting was long ago
    EXPECT_EQ(g.sighting_stamp, Nanoseconds(0));
    EXPECT_GT(g.covariance.trace(), 0.0);
    // Without the motion the goal would have stayed where it was seen.
    GoalTracker still(1, MakeModel(1, 4));
    still.Add(Sighting(1, Pose2(0.2, -0.3, 0.5), goal, Nanoseconds(0)));
    still.Update(EstimateOf(1, {{1, Pose2(0.2, -0.3, 0.5)}}, Nanoseconds(0)));
    still.Update(EstimateOf(1, {{1, pose}}, t));
    EXPECT_GT((still.goal()->position - pose.Inverse() * goal).norm(), 0.3);
  }
}

// The closed-form SE(2) motion against many small steps, over random twists,
// durations and goals.
TEST(GoalTracker, CarriedAsSmallStepIntegrationCarriesIt) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> speed(-0.3, 0.3), turn(-1.5, 1.5), dt(0.01, 2.0),
      where(-3, 3);
  for (int trial = 0; trial < 50; ++trial) {
    const Vec2 goal(where(rng), where(rng));
    const Eigen::Vector3d twist(speed(rng), speed(rng), turn(rng));
    const double t = dt(rng);
    GoalTracker tracker(1, MakeModel(1, 4));
    tracker.Add(Sighting(1, Pose2(), goal, FromSeconds(1)));
    ASSERT_TRUE(tracker.Update(EstimateOf(1, {{1, Pose2()}}, FromSeconds(1))));
    BodyVelocity v;
    v.twist = twist;
    tracker.Update(EstimateOf(1, {{1, Pose2()}}, FromSeconds(1 + t)), &v);
    Pose2 pose;
    const int n = 20000;
    for (int k = 0; k < n; ++k) pose = pose * Pose2(twist.head<2>() * t / n, twist.z() * t / n);
    EXPECT_LT((tracker.goal()->position - pose.Inverse() * goal).norm(), 1e-4) << "trial " << trial;
  }
}

// Four robots around the object, two of which see the goal through bearings
// blurred by 2 mrad, every neighbour estimate off by 5 mm and 3 mrad (one
// sigma, as its covariance says): every robot's goal, taken to the world, lies
// within its own 99.9 % ellipse of the truth and within 6 cm of the others'
// (each weighs the two sightings through its own estimates; 2 mrad at 2.6 m
// is 3 cm on the floor).
TEST(GoalTracker, TheTeamAgreesOnTheGoal) {
  std::mt19937 rng(11);
  std::normal_distribution<double> g(0.0, 1.0);
  const std::map<int, Pose2> world = {{1, Pose2(0.6, 0.0, 3.1)},
                                      {2, Pose2(0.0, 0.6, 4.7)},
                                      {3, Pose2(-0.6, 0.0, 0.0)},
                                      {4, Pose2(0.0, -0.6, 1.6)}};
  const Vec2 goal(2.6, -0.8);
  std::vector<Vec2> in_world;
  for (int self = 1; self <= 4; ++self) {
    GoalTracker tracker(self, MakeModel(4, 4));
    const Nanoseconds t(0);
    for (int observer : {1, 4})
      tracker.Add(Sighting(observer, world.at(observer), goal, t, 0.002, &rng));
    const Eigen::Matrix3d cov = Eigen::Vector3d(2.5e-5, 2.5e-5, 9e-6).asDiagonal();
    TeamEstimate e = EstimateOf(self, world, t, cov);
    for (NeighbourEstimate& n : e.neighbours) {
      n.estimate.robot.pose.t += 0.005 * Vec2(g(rng), g(rng));
      n.estimate.robot.pose.theta += 0.003 * g(rng);
    }
    const std::optional<GoalEstimate>& est = tracker.Update(e);
    ASSERT_TRUE(est) << "robot " << self;
    EXPECT_EQ(est->sightings, 2);
    in_world.push_back(world.at(self) * est->position);
    const Vec2 err = est->position - world.at(self).Inverse() * goal;
    EXPECT_LT(err.dot(est->covariance.inverse() * err), 13.8) << "robot " << self;
  }
  for (const Vec2& a : in_world) {
    for (const Vec2& b : in_world) EXPECT_LT((a - b).norm(), 0.06);
  }
}

// A sighting 1 m off the carried goal is gated out while others agree; when
// every sighting disagrees for good, the tracker starts again from them.
TEST(GoalTracker, AWrongSightingIsRejected) {
  const std::map<int, Pose2> world = {
      {1, Pose2()}, {2, Pose2(0.0, 1.0, 0.0)}, {3, Pose2(1.0, 0.0, 0.0)}};
  const Vec2 goal(2.0, 0.5);
  GoalTracker tracker(1, MakeModel(3, 4));
  Nanoseconds t(0);
  tracker.Add(Sighting(1, world.at(1), goal, t, 0.002));
  tracker.Add(Sighting(2, world.at(2), goal, t, 0.002));
  ASSERT_TRUE(tracker.Update(EstimateOf(1, world, t)));
  t += FromSeconds(0.1);
  tracker.Add(Sighting(1, world.at(1), goal, t, 0.002));
  tracker.Add(Sighting(3, world.at(3), goal + Vec2(1.0, 0.0), t, 0.002));
  const GoalEstimate g = *tracker.Update(EstimateOf(1, world, t));
  EXPECT_EQ(g.rejected, 1);
  EXPECT_LT((g.position - goal).norm(), 0.01);
  // The goal moved (a user put the marker elsewhere): every observer now sees
  // it 1 m away, and the tracker follows.
  t += FromSeconds(0.5);
  for (int id : {1, 2, 3}) tracker.Add(Sighting(id, world.at(id), goal + Vec2(1.0, 0.0), t, 0.002));
  EXPECT_LT((tracker.Update(EstimateOf(1, world, t))->position - goal - Vec2(1.0, 0.0)).norm(),
            0.01);
}

// A sighting is one measurement: fused once, however long it stays in the
// window, so updates without a new one only grow the covariance.
TEST(GoalTracker, ASightingIsFusedOnce) {
  GoalTracker tracker(1, MakeModel(1, 4));
  tracker.Add(Sighting(1, Pose2(), Vec2(2.0, 0.5), Nanoseconds(0), 0.002));
  const GoalEstimate first = *tracker.Update(EstimateOf(1, {{1, Pose2()}}, Nanoseconds(0)));
  EXPECT_EQ(first.sightings, 1);
  double trace = first.covariance.trace();
  for (int k = 1; k <= 4; ++k) {
    const GoalEstimate g = *tracker.Update(EstimateOf(1, {{1, Pose2()}}, FromSeconds(0.05 * k)));
    EXPECT_EQ(g.sightings, 0);
    EXPECT_GT(g.covariance.trace(), trace);
    trace = g.covariance.trace();
  }
}

TEST(GoalTracker, OptionsValidate) {
  std::string error;
  GoalTrackerOptions o;
  EXPECT_TRUE(o.IsValid(&error));
  o.window = Nanoseconds(0);
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("window"), std::string::npos);
  o = GoalTrackerOptions();
  o.min_sighting_sigma = 0.0;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("min_sighting_sigma"), std::string::npos);
}

}  // namespace
}  // namespace corral
