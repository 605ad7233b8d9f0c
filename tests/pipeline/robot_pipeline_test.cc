// One robot's loop: the goal carried through the robot's motion (against
// small-step integration and against the commands the robot gave), a goal
// only a neighbour sees, a robot
// without a goal holding closure, closure only on neighbours heard from,
// the lost-neighbour policy, the share
// delay, the teammates' modes, and options that refuse a bad team or
// sensor with the reason.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "corral/datasets/dataset.h"
#include "corral/datasets/frame_reader.h"
#include "corral/perception/camchain.h"
#include "corral/pipeline/robot_pipeline.h"

namespace corral {
namespace {

namespace fs = std::filesystem;
const fs::path kSample = fs::path(CORRAL_SOURCE_DIR) / "datasets" / "sample";

// The robot's pose after `dt` at `twist`, by many small steps (the oracle
// for the closed-form exponential).
Pose2 Integrate(const Eigen::Vector3d& twist, double dt) {
  const int n = 20000;
  const double h = dt / n;
  Pose2 pose;
  for (int k = 0; k < n; ++k) pose = pose * Pose2(twist.x() * h, twist.y() * h, twist.z() * h);
  return pose;
}

// The sample's robot `id` with the sample's cameras and mounts.
RobotPipelineOptions SampleOptions(const Dataset& dataset, int id) {
  RobotPipelineOptions o;
  std::vector<TeamDocument> docs = LoadTeams(kSample / "team.yaml");
  EXPECT_TRUE(!docs.empty() && docs[0].team);
  o.team = *docs[0].team;
  o.id = id;
  std::vector<NamedCamera> cameras;
  std::string error;
  EXPECT_TRUE(LoadCamchain(CameraFolder(kSample, id) / "sensor.yaml", &cameras, &error)) << error;
  o.camera = cameras.front().camera;
  for (int r : dataset.Robots()) o.mounts[r] = dataset.Sensor(r).RobotFromCamera();
  return o;
}

// A goal detection at `floor` (robot frame, on the floor) for a camera at `mount`.
Detection GoalAt(const Vec2& floor, const Eigen::Isometry3d& mount) {
  Detection d;
  d.kind = Detection::Kind::kGoal;
  const Eigen::Vector3d ray = Eigen::Vector3d(floor.x(), floor.y(), 0) - mount.translation();
  d.bearings = {mount.linear().transpose() * ray.normalized()};
  d.pixels = {Eigen::Vector2d(0, 0)};
  return d;
}

// Every robot's detections of the sample, frame by frame (robot -> frames),
// seen once for all the tests that step a robot on them.
class SamplePipeline : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    std::vector<DatasetProblem> problems;
    dataset_ = Dataset::Open(kSample, &problems);
    if (!dataset_) return;
    for (int id : dataset_->Robots()) {
      std::string error;
      std::optional<RobotPipeline> p = RobotPipeline::Create(SampleOptions(*dataset_, id), &error);
      if (!p) return;
      for (const CameraFrame& f : dataset_->Frames(id)) {
        const DecodedFrame d = DecodeFrame(f);
        FrameDetections own;
        if (!p->See(d.image, f.stamp, &own, &error)) return;
        // The robot never sees its goal here: the test's own sightings only.
        std::erase_if(own.detections,
                      [](const Detection& x) { return x.kind == Detection::Kind::kGoal; });
        seen_[id].push_back(std::move(own));
      }
    }
  }
  void SetUp() override {
    ASSERT_TRUE(dataset_);
    for (int id : dataset_->Robots()) {
      ASSERT_EQ(seen_[id].size(), dataset_->Frames(id).size()) << "robot " << id << " unseen";
    }
  }
  static const std::map<int, std::vector<FrameDetections>>& SeeAll() { return seen_; }
  static std::optional<Dataset> dataset_;
  static std::map<int, std::vector<FrameDetections>> seen_;
};
std::optional<Dataset> SamplePipeline::dataset_;
std::map<int, std::vector<FrameDetections>> SamplePipeline::seen_;

TEST_F(SamplePipeline, WithoutAGoalTheRobotHoldsClosureAndSaysSo) {
  const auto& seen = SeeAll();
  std::string error;
  RobotPipelineOptions no_goal = SampleOptions(*dataset_, 1);
  no_goal.goal_from_team_file = false;  // no marker seen, no goal given
  std::optional<RobotPipeline> robot = RobotPipeline::Create(no_goal, &error);
  ASSERT_TRUE(robot) << error;
  // The same estimates through a bare controller given the object's own
  // position as its goal: it claims GoToGoal, which drives nowhere.
  ClosureController bare(ObjectModel(SampleOptions(*dataset_, 1).team.scene.object));
  int controlled = 0, bare_go_to_goal = 0;
  const std::vector<FrameDetections>& own = seen.at(1);
  for (size_t k = 0; k < own.size(); ++k) {
    for (int id : {2, 3}) robot->Receive(seen.at(id)[k]);
    const RobotStep step = robot->Step(own[k].stamp, own[k]);
    EXPECT_EQ(step.goal_source, GoalSource::kNone);
    EXPECT_FALSE(step.goal);
    if (!step.control) continue;
    ++controlled;
    EXPECT_NE(step.control->mode, Mode::kGoToGoal) << "frame " << k;
    EXPECT_EQ(step.control->u_T, Vec2::Zero());
    ControllerInput in;
    in.now = step.stamp;
    in.self.robot = {1, Pose2(), robot->estimator().model().robots.at(1).footprint};
    in.self.stamp = step.stamp;
    in.others = step.estimate.Others();
    in.object = *step.estimate.object;
    in.goal = in.object.position;
    const ControllerOutput u = bare.Step(in);
    bare_go_to_goal += u.mode == Mode::kGoToGoal;
    EXPECT_EQ(u.closure_achieved, step.control->closure_achieved) << "frame " << k;
  }
  EXPECT_GT(controlled, 50);
  EXPECT_GT(bare_go_to_goal, 0);  // the frames where the robot would have claimed to carry
}

TEST_F(SamplePipeline, TheGoalMovesWithTheCommandsTheRobotGave) {
  const auto& seen = SeeAll();
  RobotPipelineOptions options = SampleOptions(*dataset_, 1);
  std::string error;
  std::optional<RobotPipeline> robot = RobotPipeline::Create(options, &error);
  ASSERT_TRUE(robot) << error;
  const std::vector<FrameDetections>& own = seen.at(1);
  std::optional<Vec2> goal;  // the oracle: the sighting minus the commands' displacement
  Vec2 previous_u = Vec2::Zero();
  Nanoseconds previous_stamp{0};
  int carried = 0, moved = 0;
  for (size_t k = 0; k < own.size(); ++k) {
    for (int id : {2, 3}) robot->Receive(seen.at(id)[k]);
    FrameDetections frame = own[k];
    if (k == 5) frame.detections.push_back(GoalAt(Vec2(2.0, 0.5), options.mounts.at(1)));
    const RobotStep step = robot->Step(frame.stamp, frame);
    if (goal) goal = *goal - previous_u * ToSeconds(step.stamp - previous_stamp);
    if (k == 5) {
      ASSERT_EQ(step.goal_source, GoalSource::kSighted);
      goal = Vec2(2.0, 0.5);
      EXPECT_LT((*step.goal - *goal).norm(), 1e-9);
    } else if (k > 5) {
      ASSERT_EQ(step.goal_source, GoalSource::kCarried);
      EXPECT_LT((*step.goal - *goal).norm(), 1e-9) << "frame " << k;
      ++carried;
      moved += (*step.goal - Vec2(2.0, 0.5)).norm() > 1e-3;
    }
    previous_u = step.control ? step.control->u : Vec2::Zero();
    previous_stamp = step.stamp;
  }
  EXPECT_GT(carried, 50);
  EXPECT_GT(moved, 0);  // a fixed point would fail the comparison above
}

// Where the commands drive the robot, the velocity the previous step
// commanded is the estimator's measurement of the robot's own: with a tight
// sigma the solved velocity is that command; without, the solve has none.
TEST_F(SamplePipeline, TheCommandsAreTheEstimatorsMeasurementOfTheRobotsVelocity) {
  const auto& seen = SeeAll();
  for (const bool commanded : {false, true}) {
    RobotPipelineOptions options = SampleOptions(*dataset_, 1);
    options.commanded_motion = commanded;
    options.commanded_motion_sigma = Eigen::Vector3d(1e-4, 1e-4, 1e-4);
    std::string error;
    std::optional<RobotPipeline> robot = RobotPipeline::Create(options, &error);
    ASSERT_TRUE(robot) << error;
    const std::vector<FrameDetections>& own = seen.at(1);
    Vec2 previous_u = Vec2::Zero();
    int measured = 0, moving = 0;
    for (size_t k = 0; k < own.size(); ++k) {
      for (int id : {2, 3}) robot->Receive(seen.at(id)[k]);
      const RobotStep step = robot->Step(own[k].stamp, own[k]);
      SCOPED_TRACE("frame " + std::to_string(k));
      if (k > 0 && step.estimate.summary.motion == MotionModel::kConstantVelocity) {
        EXPECT_EQ(step.estimate.summary.odometry, commanded);
        if (commanded && step.estimate.self_velocity) {
          const Eigen::Vector3d& v = step.estimate.self_velocity->twist;
          EXPECT_LT((v - Eigen::Vector3d(previous_u.x(), previous_u.y(), 0)).norm(), 1e-3);
          ++measured;
          moving += previous_u.norm() > 0.01;
        }
      }
      previous_u = step.control ? step.control->u : Vec2::Zero();
    }
    if (commanded) {
      EXPECT_GT(measured, 50);
      EXPECT_GT(moving, 10);  // commands that are not zero were measured
    }
  }
}

TEST(RobotPipelineUnicycles, TheEstimatorExpectsAUnicycleToTurnFast) {
  UnicycleLimits limits;
  limits.max_turn_rate = 2.0;
  limits.max_turn_accel = 6.0;
  const EstimatorOptions defaults;
  const EstimatorOptions e = ForUnicycles(defaults, limits, 0.05);
  EXPECT_DOUBLE_EQ(e.robot_turn_rate_sigma, 1.0);
  EXPECT_DOUBLE_EQ(e.angular_acceleration_sigma, 6.0 * std::sqrt(0.05));
  EXPECT_DOUBLE_EQ(e.robot_speed_sigma, defaults.robot_speed_sigma);
  std::string error;
  EXPECT_TRUE(e.IsValid(&error)) << error;
  limits.max_turn_rate = 0.2;  // slower than the defaults assume: they stay
  limits.max_turn_accel = 0.1;
  const EstimatorOptions slow = ForUnicycles(defaults, limits, 0.05);
  EXPECT_DOUBLE_EQ(slow.robot_turn_rate_sigma, defaults.robot_turn_rate_sigma);
  EXPECT_DOUBLE_EQ(slow.angular_acceleration_sigma, defaults.angular_acceleration_sigma);
}

TEST(RobotPipelineGoal, OdometryCarriesTheGoalWithoutAnyDetection) {
  std::vector<DatasetProblem> problems;
  const std::optional<Dataset> dataset = Dataset::Open(kSample, &problems);
  ASSERT_TRUE(dataset);
  const RobotPipelineOptions options = SampleOptions(*dataset, 2);
  std::string error;
  std::optional<RobotPipeline> robot = RobotPipeline::Create(options, &error);
  ASSERT_TRUE(robot) << error;
  FrameDetections sighting;
  sighting.observer = 2;
  sighting.stamp = FromSeconds(1);
  sighting.detections = {GoalAt(Vec2(1.5, -0.4), options.mounts.at(2))};
  RobotStep step = robot->Step(sighting.stamp, sighting);
  ASSERT_TRUE(step.goal);
  EXPECT_LT((*step.goal - Vec2(1.5, -0.4)).norm(), 1e-9);
  EXPECT_EQ(step.goal_source, GoalSource::kSighted);
  EXPECT_FALSE(step.control);  // no object: no command
  BodyVelocity odometry;
  odometry.twist = Eigen::Vector3d(0.2, 0.05, 0.3);
  odometry.covariance = 1e-4 * Eigen::Matrix3d::Identity();
  FrameDetections nothing;
  nothing.observer = 2;
  nothing.stamp = FromSeconds(1.5);
  step = robot->Step(nothing.stamp, nothing, odometry);
  EXPECT_EQ(step.goal_source, GoalSource::kCarried);
  const Vec2 expected = Integrate(odometry.twist, 0.5).Inverse() * Vec2(1.5, -0.4);
  EXPECT_LT((*step.goal - expected).norm(), 1e-4);
  EXPECT_GT((*step.goal - Vec2(1.5, -0.4)).norm(), 0.05);
}

// Robot 1 never sees the goal; robot 2's shared frame does. Once robot 1's
// estimator places robot 2, its goal is robot 2's sighting brought into its
// own frame (kShared), and it carries on that.
TEST_F(SamplePipeline, AGoalOnlyANeighbourSeesIsUsed) {
  const auto& seen = SeeAll();
  RobotPipelineOptions options = SampleOptions(*dataset_, 1);
  std::string error;
  std::optional<RobotPipeline> robot = RobotPipeline::Create(options, &error);
  ASSERT_TRUE(robot) << error;
  int shared = 0;
  for (size_t k = 0; k < 30; ++k) {
    // The sample's own goal sightings left out: robot 2's alone is shared.
    auto without_goal = [](FrameDetections f) {
      std::erase_if(f.detections,
                    [](const Detection& d) { return d.kind == Detection::Kind::kGoal; });
      return f;
    };
    FrameDetections from2 = without_goal(seen.at(2)[k]);
    from2.detections.push_back(GoalAt(Vec2(1.5, 0.3), options.mounts.at(2)));
    robot->Receive(from2);
    robot->Receive(without_goal(seen.at(3)[k]));
    const FrameDetections own = without_goal(seen.at(1)[k]);
    const RobotStep step = robot->Step(own.stamp, own);
    const NeighbourEstimate* two = step.estimate.Find(2);
    if (!two) continue;
    ASSERT_TRUE(step.goal) << "frame " << k;
    EXPECT_EQ(step.goal_source, GoalSource::kShared);
    // Robot 2's sighting through robot 1's estimate of robot 2 (within the
    // estimate's few millimetres and milliradians over 1.5 m).
    EXPECT_LT((*step.goal - two->estimate.robot.pose * Vec2(1.5, 0.3)).norm(), 0.03);
    ++shared;
  }
  EXPECT_GT(shared, 20);
}

// No robot sees the marker: the team file's goal, read relative to the
// object's start pose, is placed through the robot's first object estimate,
// where the ground truth puts the goal in the robot's frame.
TEST_F(SamplePipeline, TheTeamFilesGoalIsPlacedThroughTheObject) {
  const auto& seen = SeeAll();
  const RobotPipelineOptions options = SampleOptions(*dataset_, 2);
  ASSERT_TRUE(options.team.scene.goal);
  std::string error;
  std::optional<RobotPipeline> robot = RobotPipeline::Create(options, &error);
  ASSERT_TRUE(robot) << error;
  const std::vector<CameraFrame> frames = dataset_->Frames(2);
  for (size_t k = 0; k < seen.at(2).size(); ++k) {
    for (int id : {1, 3}) robot->Receive(seen.at(id)[k]);
    const RobotStep step = robot->Step(seen.at(2)[k].stamp, seen.at(2)[k]);
    if (!step.goal) {
      EXPECT_FALSE(step.estimate.object && step.estimate.object_fresh) << "frame " << k;
      continue;
    }
    EXPECT_EQ(step.goal_source, GoalSource::kTeamFile);
    const std::optional<Pose2> world_from_robot = dataset_->GroundTruthAt("robot2", step.stamp);
    ASSERT_TRUE(world_from_robot);
    const Vec2 truth = world_from_robot->Inverse() * *options.team.scene.goal;
    EXPECT_LT((*step.goal - truth).norm(), 0.03) << "frame " << k;
    return;
  }
  FAIL() << "the object was never estimated";
}

TEST_F(SamplePipeline, ALostNeighbourIsAnObstacleAndWithoutClosureTheRobotStops) {
  const auto& seen = SeeAll();
  std::string error;
  std::optional<RobotPipeline> robot = RobotPipeline::Create(SampleOptions(*dataset_, 1), &error);
  ASSERT_TRUE(robot) << error;
  robot->SetLost({3});
  int stopped = 0, controlled = 0;
  const std::vector<FrameDetections>& own = seen.at(1);
  for (size_t k = 0; k < own.size(); ++k) {
    for (int id : {2, 3}) robot->Receive(seen.at(id)[k]);
    const RobotStep step = robot->Step(own[k].stamp, own[k]);
    if (step.stopped_for_lost) {
      ++stopped;
      EXPECT_FALSE(step.control);
    }
    if (!step.control) continue;
    ++controlled;
    EXPECT_TRUE(step.control->closure_achieved);  // carried on only while closure holds
    EXPECT_NE(step.control->left_id, 3);
    EXPECT_NE(step.control->right_id, 3);
  }
  // Two robots cannot cage the triangle: the robot stops.
  EXPECT_GT(stopped, 50);
}

TEST_F(SamplePipeline, ClosureIsClaimedOnlyOnNeighboursHeardFrom) {
  const auto& seen = SeeAll();
  std::string error;
  std::optional<RobotPipeline> robot = RobotPipeline::Create(SampleOptions(*dataset_, 1), &error);
  ASSERT_TRUE(robot) << error;
  // Robot 3 heard from frame 50 on only; robot 1's camera shows it throughout.
  const std::vector<FrameDetections>& own = seen.at(1);
  int stopped = 0, caged_unheard = 0, caged_heard = 0;
  for (size_t k = 0; k < own.size(); ++k) {
    robot->Receive(seen.at(2)[k]);
    if (k >= 50) robot->Receive(seen.at(3)[k]);
    const RobotStep step = robot->Step(own[k].stamp, own[k]);
    const bool caged = step.control && step.control->closure_achieved;
    if (k < 50) {
      EXPECT_EQ(robot->heard(), std::set<int>({2})) << "frame " << k;
      caged_unheard += caged;
      if (step.control) {
        EXPECT_EQ(step.control->mode, Mode::kEnclose) << "frame " << k;
      }
      if (step.stopped_for_unheard) {
        ++stopped;
        EXPECT_FALSE(step.control);
        EXPECT_EQ(step.unheard, std::vector<int>({3}));
      }
    } else {
      EXPECT_EQ(robot->heard(), std::set<int>({2, 3})) << "frame " << k;
      EXPECT_FALSE(step.stopped_for_unheard) << "frame " << k;
      EXPECT_TRUE(step.unheard.empty());
      caged_heard += caged;
    }
  }
  EXPECT_EQ(caged_unheard, 0);
  EXPECT_GT(stopped, 0);       // closure found with robot 3 unheard, and withheld
  EXPECT_GT(caged_heard, 40);  // claimed once robot 3 is heard
}

TEST(RobotPipelineShare, NeighboursFramesWaitForTheShareDelay) {
  std::vector<DatasetProblem> problems;
  const std::optional<Dataset> dataset = Dataset::Open(kSample, &problems);
  ASSERT_TRUE(dataset);
  RobotPipelineOptions options = SampleOptions(*dataset, 1);
  options.share_delay = 0.25;
  std::string error;
  std::optional<RobotPipeline> robot = RobotPipeline::Create(options, &error);
  ASSERT_TRUE(robot) << error;
  for (int k = 0; k < 4; ++k) {
    FrameDetections f;
    f.observer = 2;
    f.stamp = FromSeconds(0.1 * k);
    robot->Receive(f);
  }
  FrameDetections own;
  own.observer = 1;
  // Due at 0.25 s: the frames of 0 s only; at 0.45 s those of 0.1 and 0.2 s.
  own.stamp = FromSeconds(0.25);
  EXPECT_EQ(robot->Step(own.stamp, own).shared_frames, 1);
  own.stamp = FromSeconds(0.45);
  EXPECT_EQ(robot->Step(own.stamp, own).shared_frames, 2);
  own.stamp = FromSeconds(0.5);
  EXPECT_EQ(robot->Step(own.stamp, own).shared_frames, 0);
  own.stamp = FromSeconds(0.55);
  EXPECT_EQ(robot->Step(own.stamp, own).shared_frames, 1);
}

TEST(RobotPipelineOptions, BadTeamsAndSensorsAreRefusedWithTheReason) {
  std::vector<DatasetProblem> problems;
  const std::optional<Dataset> dataset = Dataset::Open(kSample, &problems);
  ASSERT_TRUE(dataset);
  const RobotPipelineOptions good = SampleOptions(*dataset, 1);
  std::string error;
  ASSERT_TRUE(good.IsValid(&error)) << error;
  auto refused = [&](const RobotPipelineOptions& o, const std::string& reason) {
    std::string why;
    EXPECT_FALSE(o.IsValid(&why));
    EXPECT_NE(why.find(reason), std::string::npos) << why;
    // Create refuses the same way instead of aborting on a precondition.
    std::string create_why;
    EXPECT_FALSE(RobotPipeline::Create(o, &create_why));
    EXPECT_EQ(create_why, why);
  };
  RobotPipelineOptions o = good;
  o.id = 9;
  refused(o, "id: robot 9 is not in the team");
  o = good;
  o.camera.reset();
  refused(o, "camera");
  o = good;
  o.mounts.erase(1);
  refused(o, "mounts: no camera mount for robot 1");
  o = good;
  o.mounts[2].linear() *= 2.0;  // a sensor.yaml whose T_BS is not rigid
  refused(o, "team model: robots[2].robot_from_camera: not a rigid transform");
  o = good;
  o.team.robots[2].collar.z0 = std::nan("");  // a team file's collar without a height
  refused(o, "team model: robots[3].collar_height: not finite");
  o = good;
  o.share_delay = -1;
  refused(o, "share_delay");
  o = good;
  o.controller.k2 = -1;
  refused(o, "controller:");
  o = good;
  o.estimator.window = Nanoseconds(-1);
  refused(o, "estimator:");
}

// A teammate's newest status before the step decides; one stamped at the
// step itself or later (a teammate that answered it first) does not, nor
// does an older one that arrives late, nor the robot's own.
TEST(TeammateModes, TheNewestEarlierStatusOfEachTeammateSaysWhoEncloses) {
  const auto at = [](int k) { return Nanoseconds(int64_t{100'000'000} * k); };
  TeammateModes modes;
  EXPECT_TRUE(modes.Enclosing(at(5), 9).empty());
  modes.Observe(3, at(1), true);
  modes.Observe(2, at(1), false);
  modes.Observe(4, at(2), true);
  EXPECT_EQ(modes.Enclosing(at(2), 9), (std::vector<int>{3}));
  EXPECT_EQ(modes.Enclosing(at(3), 9), (std::vector<int>{3, 4}));
  modes.Observe(3, at(3), false);  // step 3's, before robot 5 decides step 3
  modes.Observe(2, at(2), true);
  EXPECT_EQ(modes.Enclosing(at(3), 9), (std::vector<int>{2, 3, 4}));
  EXPECT_EQ(modes.Enclosing(at(4), 9), (std::vector<int>{2, 4}));
  modes.Observe(4, at(1), false);  // late and older than step 2's
  EXPECT_EQ(modes.Enclosing(at(4), 9), (std::vector<int>{2, 4}));
  for (int k = 4; k < 20; ++k) modes.Observe(2, at(k), false);
  EXPECT_EQ(modes.Enclosing(at(30), 9), (std::vector<int>{4}));
  modes.Observe(9, at(20), true);  // the robot's own status: never its teammate
  EXPECT_EQ(modes.Enclosing(at(30), 9), (std::vector<int>{4}));
  EXPECT_EQ(modes.Enclosing(at(30), 4), (std::vector<int>{9}));
}

}  // namespace
}  // namespace corral
