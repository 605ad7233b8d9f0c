// The switched decentralized controller of Section 4 (Figure 8): Enclose,
// MaintainClosure and GoToGoal, each robot from its own estimates only.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "corral/base/time.h"
#include "corral/control/closure.h"

namespace corral {

enum class Mode { kEnclose, kMaintainClosure, kGoToGoal };
const char* ToString(Mode mode);

// An estimate of the object as one robot sees it: position, orientation with
// its standard deviation, and the stamps of the newest measurements.
struct ObjectEstimate {
  Vec2 position = Vec2::Zero();                                   // world [m]
  Eigen::Matrix2d position_covariance = Eigen::Matrix2d::Zero();  // [m^2]
  double theta = 0.0;                                             // [rad]
  double sigma_theta = 0.0;                                       // [rad]
  Nanoseconds stamp{0};                                           // of the position
  Nanoseconds theta_stamp{0};  // of the newest orientation measurement
};

// A robot as another estimates it (or itself).
struct RobotEstimate {
  Robot robot;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // (x, y, theta)
  Nanoseconds stamp{0};
};

struct ControllerOptions {
  double k1 = 0.15;              // constraint speed of eqs. (4), (5) [m/s]
  double k2 = 1.0;               // gain on u_T, eqs. (5), (6)
  double delta1 = -0.02;         // a constraint is active at g >= delta1 [m]
  double delta2 = -0.08;         // ... and too deep (jamming) at g <= delta2 [m]
  double goal_speed = 0.1;       // |u_T| far from the goal [m/s]
  double goal_slowdown = 0.3;    // |u_T| falls linearly inside this radius [m]
  double k_sigma = 2.0;          // orientation bound b = k_sigma sigma + dT omega_max
  double omega_max = 0.5;        // the object's largest angular speed [rad/s]
  double control_period = 0.05;  // [s]; dT includes one period
  double max_speed = 0.3;        // |u_i| saturation [m/s]
  // Enclose's potential field (after Song and Kumar 2002): the robots are
  // drawn to a ring this far [m] outside the object's and their own reach,
  // and spread evenly in angle around it.
  double enclose_standoff = 0.02;
  double enclose_gain = 1.0;  // [1/s]
  // dT grows with the age of the newest orientation estimate (Section 3.3 as
  // docs/design.md, Closure geometry, extends it); false keeps dT = control_period, the fixed
  // interval that stale estimates defeat (a baseline for tests).
  bool widen_with_age = true;
  // Obstacles (a lost robot's body where it stopped): while carrying, the team
  // stops when the object or any robot, moved on along k2 u_T for this long
  // [s], would come nearer an obstacle than obstacle_clearance [m] plus
  // k_sigma sqrt(tr Sigma_xy) (Sigma_xy: the obstacle's position covariance).
  double obstacle_horizon = 2.0;
  double obstacle_clearance = 0.03;
  // For the closure claim a pair constraint counts as g + neighbour_k_sigma
  // sigma_g, sigma_g the standard deviation of g to first order in both
  // robots' position errors (PairConstraintSigma), so that uncertain
  // estimates can only under-claim closure. The modes and the motion (eq.
  // 4) keep g itself.
  double neighbour_k_sigma = 1.0;
  // A robot whose newest observation (RobotEstimate::stamp) is older than
  // this [s] holds no constraint: every pair it is in counts as open.
  double max_neighbour_age = 1.0;
  // A unicycle robot's delta1 is at most -unicycle_lead * lookahead, delta2
  // moved with it (ForUnicycle) [1]; 0: the thresholds as given.
  double unicycle_lead = 0.4;
  ClosureOptions closure;

  bool IsValid(std::string* error) const;
};

// What one robot knows at one control step: nothing global.
struct ControllerInput {
  Nanoseconds now{0};
  RobotEstimate self;
  std::vector<RobotEstimate> others;  // the robots it can see or hear of
  // Bodies that no longer act: the team must not carry the object into them.
  std::vector<RobotEstimate> obstacles;
  ObjectEstimate object;
  Vec2 goal = Vec2::Zero();  // the object's goal position [m]
  // Teammates whose newest status says Enclose: their own test of their
  // constraints failed, so no claim of closure stands while one does.
  std::vector<int> enclosing;
};

struct ControllerOutput {
  Vec2 u = Vec2::Zero();  // commanded planar velocity of the reference point [m/s]
  Mode mode = Mode::kEnclose;
  RotationInterval interval;  // [theta_o - b, theta_o + b] used this step
  int left_id = -1;           // the neighbours this robot tested against
  int right_id = -1;
  RobotClosure closure;  // the constraints on the estimates; eq. (4)'s a and b
  // The same as this robot can vouch for them (neighbour_k_sigma,
  // max_neighbour_age): what its claim (closure_achieved) uses.
  RobotClosure vouched;
  int a = 0;  // eq. (4)'s coefficient for the right neighbour: -1, 0 or 1
  int b = 0;  // ... for the left neighbour
  // Closure as this robot estimates it, this step: its own constraints and the
  // ring check (the switch into MaintainClosure), and every other consecutive
  // pair of its estimated ring.
  bool closure_achieved = false;
  // Carrying toward an obstacle (ControllerOptions::obstacle_horizon): u = 0.
  int blocked_by = -1;      // the obstacle's robot id
  Vec2 u_T = Vec2::Zero();  // eq. (3)
};

// u_T = -grad phi (eq. 3) for phi with its unique minimum at the goal: the
// object's estimated position is driven straight at it, slowing near it.
Vec2 GoalVelocity(const Vec2& position, const Vec2& goal, const ControllerOptions& options);

// sigma_g = sqrt(n^T (Sigma_a + Sigma_b) n) [m] for a pair constraint whose
// gradient w.r.t. robot a's position is n (w.r.t. b's it is -n, Lemma 2):
// the first-order standard deviation of g from the two estimates' position
// covariances (their top-left 2x2 blocks), assumed independent.
double PairConstraintSigma(const RobotEstimate& a, const RobotEstimate& b, const Vec2& n);

// The rotation interval a robot uses: b = k_sigma sigma_theta + dT omega_max,
// dT = (now - theta_stamp) + control_period (Section 3.3, widened by age;
// dT = control_period when !options.widen_with_age).
RotationInterval OrientationInterval(const ObjectEstimate& object, Nanoseconds now,
                                     const ControllerOptions& options);

// A body kept clear of obstacles: its footprint where it stands.
struct PlacedFootprint {
  Footprint footprint;
  Pose2 pose;
};

// The id of the first obstacle that one of `bodies`, moved on at `velocity`
// [m/s] for options.obstacle_horizon, approaches nearer than
// obstacle_clearance + k_sigma sqrt(tr Sigma_xy); -1 if none. A body moving
// away from an obstacle it already touches is not blocked.
int ObstacleAhead(const std::vector<PlacedFootprint>& bodies, const Vec2& velocity,
                  const std::vector<RobotEstimate>& obstacles, const ControllerOptions& options);

// One robot's controller. It knows the object's shape (Section 4); its only
// state is its mode.
class ClosureController {
 public:
  // Precondition: options.IsValid().
  ClosureController(ObjectModel object, ControllerOptions options = {});

  ControllerOutput Step(const ControllerInput& input);

  Mode mode() const { return mode_; }
  const ControllerOptions& options() const { return options_; }
  const ObjectModel& object() const { return object_; }

 private:
  // g as this robot can vouch for it between the estimates a and b: raised by
  // neighbour_k_sigma sigma_g, and to at least 0 (open) when either is older
  // than max_neighbour_age at `now`.
  void Vouch(const RobotEstimate& a, const RobotEstimate& b, Nanoseconds now,
             PairConstraint* g) const;
  // Enclose's potential field: hug the object, spread evenly in angle.
  Vec2 EnclosePotential(const ControllerInput& input, const RobotEstimate& left,
                        const RobotEstimate& right) const;

  ObjectModel object_;
  ControllerOptions options_;
  Mode mode_ = Mode::kEnclose;
};

// A unicycle tracking u as the velocity of a point `lookahead` [m] ahead of
// its axle (feedback linearization), within speed and acceleration limits.
struct UnicycleLimits {
  double lookahead = 0.1;       // [m]
  double max_speed = 0.3;       // [m/s]
  double max_turn_rate = 2.0;   // [rad/s]
  double max_accel = 1.0;       // [m/s^2]
  double max_turn_accel = 6.0;  // [rad/s^2]
};

struct UnicycleCommand {
  double v = 0.0;      // forward speed [m/s]
  double omega = 0.0;  // turn rate [rad/s]
};

// The point tracked: pose * (lookahead, 0).
Vec2 UnicycleReferencePoint(const Pose2& pose, const UnicycleLimits& limits);

// Converts u into (v, omega) for a unicycle at pose, starting from the
// previous command, over one period dt [s].
UnicycleCommand TrackVelocity(const Pose2& pose, const Vec2& u, const UnicycleCommand& previous,
                              double dt, const UnicycleLimits& limits);

// The controller of a unicycle robot: delta1 at most -unicycle_lead *
// lookahead. Its body moves at u only along its heading ((u . h) h), so while
// its heading turns toward u it slips sideways from where eqs. (5)-(6) send
// it, by up to lookahead * sin(heading error); the constraint term has to
// start acting that much before the boundary (g = 0). delta2 moves with it,
// so that the band [delta2, delta1] the constraint term holds g in keeps its
// width (a narrower one jams the object). Unchanged when delta1 is already
// that low.
ControllerOptions ForUnicycle(ControllerOptions options, const UnicycleLimits& limits);

}  // namespace corral
