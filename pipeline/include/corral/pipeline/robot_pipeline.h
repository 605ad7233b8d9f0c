// One robot's on-board loop, as `corral node` runs it live and `corral
// replay` runs it for every robot of a recording: its own frames through its
// eyes, its own and its neighbours' detections into its estimator, the goal
// carried through its own motion, the controller (Section 4, Figure 8) and
// the lost-neighbour policy. It knows nothing of the network or of ground
// truth: callers route detections and score the results.
#pragma once

#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core/mat.hpp>

#include "corral/control/controller.h"
#include "corral/estimation/estimator.h"
#include "corral/estimation/goal_tracker.h"
#include "corral/perception/camera_model.h"
#include "corral/perception/detection.h"
#include "corral/pipeline/eyes.h"
#include "corral/scene/team.h"

namespace corral {

// Where a step's goal came from.
enum class GoalSource {
  kNone,      // never seen: the robot holds closure (MaintainClosure) instead of carrying
  kSighted,   // the marker in this step's own frame
  kShared,    // neighbours' sightings, brought in through the robot's estimates of them
  kTeamFile,  // the team file's goal, placed through the robot's first object estimate
  kCarried,   // earlier sightings carried through the robot's motion
};
const char* ToString(GoalSource source);

struct RobotPipelineOptions {
  int id = 0;  // the robot this pipeline runs on
  Team team;   // the team file: looks, footprints, the object and its tags
  // This robot's camera (its sensor.yaml's calibration).
  std::optional<Camera> camera;
  // T_BS (robot_from_camera) per robot; robots missing here get the team
  // file's down-looking mount. Must hold `id`.
  std::map<int, Eigen::Isometry3d> mounts;
  EyesOptions eyes;
  EstimatorOptions estimator;
  ControllerOptions controller;
  // A neighbour's detections are used from this long after their stamp (the
  // network as modelled); they wait in the pipeline until then [s].
  double share_delay = 0.0;
  // The team file's goal (scene.goal, world frame) read relative to the
  // object's pose there (scene.object_pose): at the first fresh estimate of
  // the object the goal starts at robot_from_object * object_from_world *
  // goal, so a team that sees no marker still shares one goal (it must then
  // see the object before it moves). False: sightings alone.
  bool goal_from_team_file = true;
  // A unicycle robot tracks u at a point limits.lookahead ahead of its axle
  // (TrackVelocity, as corral world drives it): its own motion between steps,
  // through which the goal is carried, is then the (v, omega) that gives.
  // Absent: holonomic, the body moves at u.
  std::optional<UnicycleLimits> unicycle;
  // Without odometry, the body velocity the previous step's command gives
  // (TrackVelocity's (v, omega) for a unicycle, u for a holonomic robot)
  // enters the estimator as the measurement of robot i's own velocity
  // (TeamEstimator::Solve(now, odometry)), with these standard deviations
  // of (vx, vy, omega) for how well the body follows it [m/s, m/s, rad/s].
  // Only where the commands drive the robot (`corral node` on a simulated
  // or live camera): a recording's robots moved by commands of their own.
  // Without it the estimator's zero-mean velocity prior (robot_turn_rate_sigma)
  // drags a robot turning fast toward standing still.
  bool commanded_motion = false;
  Eigen::Vector3d commanded_motion_sigma{0.05, 0.05, 0.3};

  // Whether the pipeline can be built: the robot is in the team and has a
  // mount and a camera, the team model the estimator starts from is valid
  // (rigid mounts, finite collar heights, tags), and the estimator's and the
  // controller's options are. The reason names the field.
  bool IsValid(std::string* error) const;
};

// The estimator of a team with unicycles of these limits, controlled every
// control_period [s]: robot_turn_rate_sigma at least max_turn_rate / 2 and
// angular_acceleration_sigma at least max_turn_accel sqrt(control_period).
// A unicycle's turn rate changes by up to max_turn_accel control_period in
// one step, where the defaults assume a slow random walk (eq. M2); with them
// a robot turning hard is placed where constant velocity puts it, degrees
// off, under a sigma ten times too small.
EstimatorOptions ForUnicycles(EstimatorOptions options, const UnicycleLimits& limits,
                              double control_period);

// Time spent by a step's stages [ms] (steady clock).
struct StageTimes {
  double tags_ms = 0, collars_ms = 0;  // from See
  double estimate_ms = 0, control_ms = 0;
};

// One step of the loop.
struct RobotStep {
  Nanoseconds stamp{0};
  TeamEstimate estimate;
  // Absent until the object is estimated, and while the lost-neighbour
  // policy stops the robot (a lost neighbour and no closure without it):
  // then the command is zero.
  std::optional<ControllerOutput> control;
  std::optional<Vec2> goal;  // in the robot's frame at `stamp`, as the controller used it
  GoalSource goal_source = GoalSource::kNone;
  bool stopped_for_lost = false;  // the policy withheld the command
  // Closure is never claimed on a neighbour this robot has not heard from
  // (no frame of its detections received), however well its own camera
  // shows it: seeing a body does not say that it runs the controller and
  // holds its place in the cage. A step whose controller found closure, or
  // holds or carries (MaintainClosure, GoToGoal), with such neighbours among
  // the robots it estimates withholds the command (control absent, zero
  // velocity); they are named here, in ascending id order, at every step.
  std::vector<int> unheard;
  bool stopped_for_unheard = false;
  std::vector<int> enclosing;  // what SetEnclosing gave this step, in id order
  int shared_frames = 0;       // neighbours' frames that joined the estimator this step
  StageTimes times;
};

// What a robot knows of its teammates' own closure tests, from their
// statuses (corral/status live, the previous instant's steps in a replay):
// a teammate in Enclose found its own constraints open.
class TeammateModes {
 public:
  void Observe(int robot, Nanoseconds stamp, bool enclosing);
  // The teammates other than `self` whose newest status stamped before `now`
  // says Enclose, in id order. Only earlier steps count, so that a live robot
  // decides on the same statuses whichever teammate answers a step first.
  std::vector<int> Enclosing(Nanoseconds now, int self) const;

 private:
  static constexpr size_t kKept = 8;  // statuses kept per teammate
  std::map<int, std::map<Nanoseconds, bool>> statuses_;
};

class RobotPipeline {
 public:
  // Nothing, with the reason in *error, when !options.IsValid() or a
  // detector refuses the camera, mount or settings.
  static std::optional<RobotPipeline> Create(const RobotPipelineOptions& options,
                                             std::string* error);

  // The robot's own frame at `stamp` through its eyes (Eyes::See): the
  // detections it shares and later passes to Step. Frames in order.
  bool See(const cv::Mat& image, Nanoseconds stamp, FrameDetections* own, std::string* error,
           Eyes::SeeTimes* times = nullptr);

  // A neighbour's frame of detections, held until its stamp + share_delay.
  void Receive(const FrameDetections& shared);

  // The neighbours whose nodes are gone: their bodies become obstacles, and
  // when the set changes the controller restarts in Enclose, whose ring
  // check decides afresh whether the robots left still cage the object.
  void SetLost(std::set<int> lost) { lost_ = std::move(lost); }
  const std::set<int>& lost() const { return lost_; }
  // The teammates whose newest status says Enclose (ControllerInput::
  // enclosing): while one does, this robot claims no closure.
  void SetEnclosing(std::vector<int> ids) { enclosing_ = std::move(ids); }
  // The neighbours at least one of whose frames has joined the estimator.
  const std::set<int>& heard() const { return heard_; }

  // One control step at `now` on the robot's own detections of that
  // instant: the own frame, then every held neighbour frame now due, into
  // the estimator; the solve (with the measured odometry when given, the
  // robot's own body velocity at `now`); the goal carried through the
  // motion since the previous step (odometry when given, else the velocity
  // commanded at the previous step) and replaced by a sighting in `own`;
  // the controller, the rule on unheard neighbours (RobotStep::unheard) and
  // the lost-neighbour policy.
  RobotStep Step(Nanoseconds now, const FrameDetections& own,
                 const std::optional<BodyVelocity>& odometry = std::nullopt);

  int id() const { return id_; }
  const Eyes& eyes() const { return eyes_; }
  const TeamEstimator& estimator() const { return estimator_; }
  const Eigen::Isometry3d& robot_from_camera() const { return robot_from_camera_; }
  const GoalTracker& goal_tracker() const { return goal_; }

 private:
  RobotPipeline(int id, Eyes eyes, TeamEstimator estimator, ObjectModel object,
                ControllerOptions controller_options, const Eigen::Isometry3d& robot_from_camera,
                Nanoseconds share_delay);

  int id_;
  Eyes eyes_;
  TeamEstimator estimator_;
  ObjectModel object_;
  ControllerOptions controller_options_;
  ClosureController controller_;
  Eigen::Isometry3d robot_from_camera_;
  Nanoseconds share_delay_;
  std::vector<FrameDetections> held_;  // neighbours' frames not yet due, in arrival order
  std::set<int> lost_, controller_lost_;
  std::vector<int> enclosing_;
  std::set<int> heard_;
  GoalTracker goal_;
  Vec2 commanded_ = Vec2::Zero();  // the last command [m/s], the motion until the next step
  bool expect_tags_ = true;
  std::optional<UnicycleLimits> unicycle_;
  std::optional<Vec2> goal_in_object_;  // the team file's goal in the object's start frame
  UnicycleCommand tracked_;             // a unicycle's (v, omega) at the previous step
  std::optional<Nanoseconds> stepped_;  // the previous step's stamp
  bool commanded_motion_ = false;
  Eigen::Vector3d commanded_motion_sigma_ = Eigen::Vector3d::Zero();
};

}  // namespace corral
