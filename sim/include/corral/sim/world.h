// The closed-loop simulator: a Box2D world in which velocity-driven robots,
// each running its own ClosureController on noisy, delayed estimates, cage a
// frictional object through contact and carry it to the goal, judged every
// physics step by the exact oracle on ground truth.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "corral/control/controller.h"
#include "corral/control/oracle.h"
#include "corral/scene/scenario.h"

namespace corral {

struct SimOptions {
  bool oracle = true;  // evaluate the exact oracle every physics step (off: benchmarks)
  // Box2D keeps touching shapes overlapping by up to b2_linearSlop (5 mm) for
  // circles, and a robot whose velocity is set every step (a base that holds
  // its speed against any load) sinks further into an object that pushes
  // back: the adversary's 1 m/s^2 push, or a unicycle pressing sideways while
  // carrying, reach 1.0-1.6 cm. So a pushed object's position can sit inside
  // a C_OBJ_i. Robots reaching into the object by at most this much [m] are
  // touching it: the oracle shrinks them by their depth
  // (OracleCagedInContact), which can only cage less than the true shapes.
  double contact_tolerance = 0.03;
  // escaped: after the oracle has caged the object at least once, the object
  // outside the ring of robots and the oracle not caged for this long
  // without a break [s].
  double escape_hold = 0.5;
  bool record = false;  // keep a Frame per control step (for plots and video)
  // The robots follow World::Command (robot nodes over DDS, `corral world`)
  // instead of their own controllers on simulated estimates.
  bool external_control = false;
  // Every robot hears its teammates' statuses of the previous control step
  // (ControllerInput::enclosing), as `corral node` reads corral/status.
  bool teammate_statuses = true;
  // SimResult::risks' "margin": a closed run whose smallest truth clearance
  // fell below this [m].
  double risk_margin = 0.005;
  OracleOptions oracle_options;
};

// Ground truth at one control step.
struct Frame {
  double t = 0.0;  // [s]
  Pose2 object;
  std::vector<Pose2> robots;  // as Scenario::scene.robots
  std::vector<Mode> modes;
  bool caged = false;  // the oracle's verdict (true when the oracle is off)
};

struct RobotStats {
  int id = 0;
  RobotModel::Kind model = RobotModel::Kind::kHolonomic;
  std::array<double, 3> mode_share{};  // of control steps, indexed by Mode
  int switches = 0;                    // mode changes
  // With a finite SensingNoise::goal_range: the shares of control steps in
  // which the robot saw the goal itself, and knew it only from its group's
  // sightings; -1 when the goal is always known.
  double goal_seen = -1.0;
  double goal_shared = -1.0;
};

struct SimResult {
  std::string name;
  uint64_t seed = 0;
  bool success = false;            // the object within goal_tolerance of the goal before duration
  double time_to_goal = -1;        // [s]; -1 without success
  double time = 0.0;               // simulated [s]
  int64_t steps = 0;               // physics steps
  int64_t closure_lost_steps = 0;  // oracle not caged while no robot is in Enclose
  // Oracle not caged while a robot claims closure: its status's closure
  // (ControllerOutput::closure_achieved, the constraints it can vouch for),
  // which may only under-claim.
  int64_t false_claim_steps = 0;
  bool escaped = false;           // see SimOptions::escape_hold
  bool closure_achieved = false;  // every robot left Enclose at least once together
  double time_to_closure = -1;    // [s]
  // The smallest clearance seen, on ground truth at the true orientation,
  // over the steps when no robot was in Enclose: min over those steps of
  // -max_i g_i [m] (g the pair constraints of every robot with its
  // neighbours, as `corral closure` reports margins but negated). Positive:
  // every constraint held with that much room; NaN when never closed.
  double min_margin = 0.0;
  // The deepest any robot reached into the object, over every physics step
  // [m] (0: never overlapping). Beyond SimOptions::contact_tolerance the
  // oracle counts the step as not caged.
  double max_contact_depth = 0.0;
  // What makes the run fragile on live sensing, worst first: "failed" (no
  // goal, closure lost, a false claim or escaped), "margin" (min_margin
  // below SimOptions::risk_margin), "goal" (a robot saw the goal itself in
  // under half the control steps: it carries on its team's sightings, so
  // Proposition 5's common u_T is only as good as their sharing). `corral
  // simulate` adds "collars" (robots whose collars
  // the live collar detector cannot tell apart, LookAlikeCollars). Empty:
  // not risky.
  std::vector<std::string> risks;
  std::vector<RobotStats> robots;
  double steps_per_s = 0.0;   // wall clock: the one non-deterministic number
  std::vector<Frame> frames;  // with SimOptions::record
};

// The same fields over several seeds.
struct TrialsSummary {
  std::string name;
  int trials = 0;
  uint64_t first_seed = 0;
  int successes = 0;
  double success_rate = 0.0;
  double time_to_goal_mean = -1;  // over successful trials [s]; -1 with none
  double time_to_goal_max = -1;
  int64_t closure_lost_steps_worst = 0;
  int64_t false_claim_steps_worst = 0;
  int false_claim_trials = 0;
  int closure_lost_trials = 0;
  int escapes = 0;
  double min_margin = 0.0;         // the smallest over trials [m]
  double max_contact_depth = 0.0;  // the deepest over trials [m]
  std::vector<RobotStats> robots;  // mean shares and mean switches (rounded down)
  double steps_per_s = 0.0;        // mean
};

TrialsSummary Summarize(const std::vector<SimResult>& results, uint64_t first_seed);

class World {
 public:
  // Precondition: the scenario came from ParseScenarios (validated, with a
  // goal). The same scenario and seed give the same run.
  World(const Scenario& scenario, uint64_t seed, const SimOptions& options = {});
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  // One physics step (and a control step when one is due).
  void Step();
  // Whether the next Step begins with a control step (one per
  // 1 / scenario.control_rate).
  bool ControlDue() const;
  // With SimOptions::external_control: what robot `index` (in scene order)
  // does from the next control step on. u is the velocity of its body origin
  // in the world frame [m/s] (a unicycle tracks it as the point `lookahead`
  // ahead of its axle); mode is what its controller reports, which decides
  // whether a step not caged counts as closure lost, and closure what its
  // status claims (SimResult::false_claim_steps). Until commanded, a robot
  // stands still in Enclose, claiming nothing.
  void Command(size_t index, const Vec2& u, Mode mode, bool closure);
  // Success, escape or the end of the scenario's duration.
  bool Done() const;
  double time() const;  // [s]
  // The result so far (steps_per_s excluded).
  SimResult Result() const;
  // Current ground truth.
  Pose2 ObjectPose() const;
  std::vector<Pose2> RobotPoses() const;
  const std::vector<Mode>& Modes() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Runs the scenario to completion. `progress`, when set, is called now and
// then with the simulated time [s].
SimResult Simulate(const Scenario& scenario, uint64_t seed, const SimOptions& options = {},
                   const std::function<void(double)>& progress = {});

}  // namespace corral
