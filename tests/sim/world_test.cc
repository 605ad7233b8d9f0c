// The simulator's contracts: scenario defaults and refusals, determinism for
// a seed, the oracle's contact tolerance, the live sensing model.
#include "corral/sim/world.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <sstream>
#include <utility>

namespace corral {
namespace {

using ::testing::HasSubstr;

const char* kTriangle = R"(
name: tri
object: {polygon: [[0.3, 0.0], [-0.15, 0.26], [-0.15, -0.26]], pose: [0, 0, 0]}
robots:
  - {id: 1, pose: [0.6, 0.1], footprint: {circle: 0.05}}
  - {id: 2, pose: [-0.4, 0.5], footprint: {circle: 0.05}}
  - {id: 3, pose: [-0.3, -0.6], footprint: {circle: 0.05}}
goal: [1.0, 0.0]
)";

// One robot 1 cm off the middle of each face of kTriangle's object: caged
// (the faces' normals span the plane; a turning vertex meets a robot).
const char* kTight = R"(
name: tight
object: {polygon: [[0.3, 0.0], [-0.15, 0.26], [-0.15, -0.26]], pose: [0, 0, 0]}
robots:
  - {id: 1, pose: [0.105, 0.182], footprint: {circle: 0.05}}
  - {id: 2, pose: [-0.21, 0.0], footprint: {circle: 0.05}}
  - {id: 3, pose: [0.105, -0.182], footprint: {circle: 0.05}}
goal: [1.0, 0.0]
)";

Scenario Parse(const std::string& text) {
  const auto docs = ParseScenarios(text, "t.yaml");
  EXPECT_EQ(docs.size(), 1u);
  EXPECT_FALSE(docs[0].error) << docs[0].error->Message();
  return *docs[0].scenario;
}

SceneError Refusal(const std::string& text) {
  const auto docs = ParseScenarios(text, "bad.yaml");
  EXPECT_EQ(docs.size(), 1u);
  EXPECT_TRUE(docs[0].error.has_value());
  return docs[0].error.value_or(SceneError{});
}

TEST(Scenario, ASceneWithAGoalSimulatesWithDefaults) {
  const Scenario s = Parse(kTriangle);
  EXPECT_EQ(s.models.size(), 3u);
  EXPECT_EQ(s.models[0].kind, RobotModel::Kind::kHolonomic);
  EXPECT_TRUE(std::isinf(s.models[0].limits.max_speed));
  EXPECT_DOUBLE_EQ(s.controller.control_period, 1.0 / s.control_rate);
  EXPECT_FALSE(s.adversary);
  EXPECT_EQ(s.noise.position_sigma, 0.0);
  const SimResult r = Simulate(s, 1);
  EXPECT_TRUE(r.success);
  EXPECT_EQ(r.closure_lost_steps, 0);
  EXPECT_FALSE(r.escaped);
  EXPECT_GT(r.min_margin, 0.0);
}

TEST(Scenario, ReadsEveryScenarioField) {
  const Scenario s = Parse(std::string(R"(
object: {circle: 0.2, pose: [0, 0, 0]}
robots:
  - {id: 1, pose: [0.5, 0], footprint: point, model: unicycle, limits: {max_speed: 0.2, max_turn_rate: 1.5, max_accel: 0.5, lookahead: 0.05}}
  - {id: 2, pose: [-0.5, 0], footprint: point, limits: {max_speed: 0.25}}
goal: [1, 1]
controller: {k1: 0.2, k2: 0.8, delta1: -0.03, delta2: -0.1, k_sigma: 3, omega_max: 0.7, control_rate: 25, max_speed: 0.4, method: virtual, widen_with_age: false, obstacle_horizon: 1.5, obstacle_clearance: 0.05}
duration: 12
noise: {position_sigma: 0.01, theta_sigma: 0.03, latency: 0.1, orientation_rate: 2, range: 3}
adversary: {speed: 0.07, spin: 0.2, max_accel: 1.5, avoid_radius: 0.4}
object_mass: 3
friction: 0.4
physics_rate: 200
goal_tolerance: 0.05
start_jitter: 0.02
)"));
  EXPECT_EQ(s.models[0].kind, RobotModel::Kind::kUnicycle);
  EXPECT_EQ(s.models[0].limits.lookahead, 0.05);
  EXPECT_EQ(s.models[1].limits.max_speed, 0.25);
  EXPECT_EQ(s.controller.k1, 0.2);
  EXPECT_EQ(s.controller.closure.method, PolygonMethod::kVirtualPoints);
  EXPECT_FALSE(s.controller.widen_with_age);
  EXPECT_EQ(s.controller.obstacle_horizon, 1.5);
  EXPECT_EQ(s.controller.obstacle_clearance, 0.05);
  EXPECT_DOUBLE_EQ(s.controller.control_period, 0.04);
  EXPECT_EQ(s.noise.latency, 0.1);
  EXPECT_EQ(s.noise.range, 3.0);
  ASSERT_TRUE(s.adversary);
  EXPECT_EQ(s.adversary->spin, 0.2);
  EXPECT_EQ(s.object_mass, 3.0);
  EXPECT_EQ(s.physics_rate, 200.0);
  EXPECT_EQ(s.start_jitter, 0.02);
}

TEST(Scenario, BadValuesGetPreciseErrors) {
  const std::string robots = R"(
object: {polygon: [[0.3, 0.0], [-0.15, 0.26], [-0.15, -0.26]], pose: [0, 0, 0]}
robots: [{id: 1, pose: [0.6, 0], footprint: point}, {id: 2, pose: [-0.6, 0], footprint: point}]
)";
  struct Case {
    std::string extra, field, reason;
  };
  const Case cases[] = {
      {"", "goal", "a scenario needs a goal"},
      {"goal: [1, 0]\nduration: -1\n", "duration", "must be positive"},
      {"goal: [1, 0]\ncontroller: {delta1: -0.1, delta2: -0.05}\n", "controller",
       "delta2 < delta1"},
      {"goal: [1, 0]\ncontroller: {method: magic}\n", "controller.method", "exact or virtual"},
      {"goal: [1, 0]\ncontroller: {obstacle_clearance: -0.1}\n", "controller",
       "obstacle_clearance must not be negative"},
      {"goal: [1, 0]\ncontroller: {control_rate: 30}\n", "physics_rate", "whole multiple"},
      {"goal: [1, 0]\nnoise: {latency: -0.1}\n", "noise.latency", "must not be negative"},
      {"goal: [1, 0]\nnoise: {position_sigma: x}\n", "noise.position_sigma", "expected a number"},
      {"goal: [1, 0]\nadversary: {speed: .nan}\n", "adversary.speed", "finite"},
      {"goal: [1, 0]\nfriction: -0.2\n", "friction", "must not be negative"},
      {"goal: [1, 0]\nphysics_rate: 1e7\n", "physics_rate", "at most 10000 [Hz], got 1e+07"},
      {"goal: [1, 0]\nphysics_rate: 10000\nduration: 2000\n", "duration",
       "2e+07 physics steps, more than 1e+07"},
      {"goal: [1, 0]\nduration: 1e300\n", "duration", "more than 1e+07"},
      {"goal: [1, 0]\nnoise: {orientation_rate: 1e-300}\n", "noise.orientation_rate",
       "at least 1 / duration"},
  };
  for (const Case& c : cases) {
    const SceneError e = Refusal(robots + c.extra);
    EXPECT_EQ(e.file, "bad.yaml");
    EXPECT_EQ(e.document, 1);
    EXPECT_EQ(e.field, c.field) << c.extra;
    EXPECT_THAT(e.reason, HasSubstr(c.reason)) << c.extra;
  }
  const SceneError model = Refusal(R"(
object: {circle: 0.2, pose: [0, 0, 0]}
robots: [{id: 1, pose: [0.6, 0], footprint: point, model: tank}, {id: 2, pose: [-0.6, 0], footprint: point}]
goal: [1, 0]
)");
  EXPECT_EQ(model.field, "robots[0].model");
  EXPECT_EQ(model.line, 3);
  const SceneError limit = Refusal(R"(
object: {circle: 0.2, pose: [0, 0, 0]}
robots: [{id: 1, pose: [0.6, 0], footprint: point, limits: {lookahead: 0.1}}, {id: 2, pose: [-0.6, 0], footprint: point}]
goal: [1, 0]
)");
  EXPECT_EQ(limit.field, "robots[0].limits.lookahead");
  EXPECT_THAT(limit.reason, HasSubstr("unicycle robots only"));
}

TEST(Scenario, TheSceneReaderStillAcceptsScenarioKeysQuietly) {
  const auto docs =
      ParseScenes(std::string(kTriangle) + "noise: {latency: 0.1}\nfriction: 0.2\n", "t.yaml");
  ASSERT_TRUE(docs[0].scene);
  EXPECT_TRUE(docs[0].warnings.empty());
}

void ExpectSameRun(const SimResult& a, const SimResult& b) {
  EXPECT_EQ(a.steps, b.steps);
  EXPECT_EQ(a.success, b.success);
  EXPECT_EQ(a.time_to_goal, b.time_to_goal);
  EXPECT_EQ(a.closure_lost_steps, b.closure_lost_steps);
  EXPECT_EQ(a.min_margin, b.min_margin);
  ASSERT_EQ(a.robots.size(), b.robots.size());
  for (size_t i = 0; i < a.robots.size(); ++i) {
    EXPECT_EQ(a.robots[i].mode_share, b.robots[i].mode_share);
    EXPECT_EQ(a.robots[i].switches, b.robots[i].switches);
  }
  ASSERT_EQ(a.frames.size(), b.frames.size());
  for (size_t k = 0; k < a.frames.size(); ++k) {
    EXPECT_EQ(a.frames[k].object.t, b.frames[k].object.t);
    EXPECT_EQ(a.frames[k].object.theta, b.frames[k].object.theta);
  }
}

TEST(World, TheSameSeedGivesTheSameRun) {
  Scenario s = Parse(std::string(kTriangle) +
                     "noise: {position_sigma: 0.005, theta_sigma: 0.02, latency: 0.05, "
                     "orientation_rate: 5}\nstart_jitter: 0.05\n");
  SimOptions options;
  options.record = true;
  const SimResult a = Simulate(s, 7, options);
  const SimResult b = Simulate(s, 7, options);
  ExpectSameRun(a, b);
  const SimResult c = Simulate(s, 8, options);
  EXPECT_NE(a.frames.back().object.t, c.frames.back().object.t);
}

TEST(World, RecordsAFramePerControlStepAndStopsAtTheGoal) {
  const Scenario s = Parse(kTriangle);
  SimOptions options;
  options.record = true;
  const SimResult r = Simulate(s, 1, options);
  ASSERT_TRUE(r.success);
  const int every = static_cast<int>(s.physics_rate / s.control_rate);
  EXPECT_EQ(static_cast<int64_t>(r.frames.size()), (r.steps + every - 1) / every);
  EXPECT_LE((r.frames.back().object.t - *s.scene.goal).norm(), s.goal_tolerance + 0.01);
  for (const RobotStats& robot : r.robots) {
    EXPECT_NEAR(robot.mode_share[0] + robot.mode_share[1] + robot.mode_share[2], 1.0, 1e-12);
  }
}

// Steps the world for `seconds`, every robot commanded (u, mode) at each
// control step, as `corral world` does with the nodes' commands.
void RunCommanded(World& world, double seconds, const Vec2& u, Mode mode) {
  const double end = world.time() + seconds;
  while (!world.Done() && world.time() < end - 1e-9) {
    if (world.ControlDue()) {
      for (size_t i = 0; i < 3; ++i) world.Command(i, u, mode, false);
    }
    world.Step();
  }
}

TEST(Scenario, ReadsTheLiveSensingKeys) {
  const Scenario s = Parse(std::string(kTriangle) +
                           "noise: {occlusion: true, dropout: 0.2, goal_range: 2.5, "
                           "bias_sigma: 0.004, goal_from_team_file: true, goal_shared: false}\n");
  EXPECT_TRUE(s.noise.occlusion);
  EXPECT_DOUBLE_EQ(s.noise.dropout, 0.2);
  EXPECT_DOUBLE_EQ(s.noise.goal_range, 2.5);
  EXPECT_DOUBLE_EQ(s.noise.bias_sigma, 0.004);
  EXPECT_TRUE(s.noise.goal_from_team_file);
  EXPECT_FALSE(s.noise.goal_shared);
  EXPECT_FALSE(Parse(kTriangle).noise.goal_from_team_file);
  EXPECT_TRUE(Parse(kTriangle).noise.goal_shared);
  EXPECT_THAT(Refusal(std::string(kTriangle) + "noise: {goal_shared: 0.5}\n").Message(),
              HasSubstr("noise.goal_shared"));
  EXPECT_THAT(Refusal(std::string(kTriangle) + "noise: {goal_from_team_file: 2}\n").Message(),
              HasSubstr("noise.goal_from_team_file"));
  EXPECT_THAT(Refusal(std::string(kTriangle) + "noise: {dropout: 1}\n").Message(),
              HasSubstr("noise.dropout"));
  EXPECT_THAT(Refusal(std::string(kTriangle) + "noise: {goal_range: -1}\n").Message(),
              HasSubstr("noise.goal_range"));
  EXPECT_THAT(Refusal(std::string(kTriangle) + "noise: {occlusion: 3}\n").Message(),
              HasSubstr("noise.occlusion"));
}

// A goal no robot can see: the team closes and holds (u_T = 0) without losing
// closure, fails to reach it, and the run says why; seen from afar, the same
// team carries the object there on sightings it shares.
TEST(World, ATeamThatNeverSeesTheGoalHoldsClosure) {
  Scenario s = Parse(std::string(kTriangle) + "duration: 20\n");
  s.noise.occlusion = true;
  s.noise.goal_range = 0.05;
  const SimResult blind = Simulate(s, 1);
  EXPECT_FALSE(blind.success);
  EXPECT_TRUE(blind.closure_achieved);
  EXPECT_EQ(blind.closure_lost_steps, 0);
  EXPECT_FALSE(blind.escaped);
  EXPECT_THAT(blind.risks, ::testing::ElementsAre("failed", "goal"));
  for (const RobotStats& r : blind.robots) EXPECT_EQ(r.goal_seen, 0.0);
  s.noise.goal_range = 5.0;
  const SimResult seen = Simulate(s, 1);
  EXPECT_TRUE(seen.success);
  EXPECT_TRUE(seen.risks.empty()) << seen.risks.front();
  for (const RobotStats& r : seen.robots) EXPECT_GT(r.goal_seen + r.goal_shared, 0.8);
}

// The live sensing model draws from a generator of its own: a scenario that
// does not use it runs as before, one that does is still one run per seed.
TEST(World, TheLiveSensingModelIsDeterministicAndApart) {
  const std::string noise =
      "noise: {position_sigma: 0.005, theta_sigma: 0.02, latency: 0.05}\nstart_jitter: 0.05\n";
  Scenario plain = Parse(std::string(kTriangle) + noise);
  Scenario live = plain;
  live.noise.occlusion = true;  // nothing hides anything in this open triangle
  SimOptions options;
  options.record = true;
  ExpectSameRun(Simulate(plain, 3, options), Simulate(live, 3, options));
  live.noise.dropout = 0.3;
  live.noise.bias_sigma = 0.003;
  const SimResult a = Simulate(live, 3, options), b = Simulate(live, 3, options);
  ExpectSameRun(a, b);
  EXPECT_NE(a.frames.back().object.t, Simulate(plain, 3, options).frames.back().object.t);
}

TEST(World, ExternallyCommandedRobotsFollowTheirCommands) {
  const Scenario s = Parse(kTriangle);
  SimOptions options;
  options.external_control = true;
  World world(s, 1, options);
  const std::vector<Pose2> start = world.RobotPoses();
  RunCommanded(world, 1.0, Vec2::Zero(), Mode::kEnclose);
  for (size_t i = 0; i < start.size(); ++i) EXPECT_EQ(world.RobotPoses()[i].t, start[i].t);

  // Past the acceleration ramp every robot moves at u (Box2D integrates in float).
  const Vec2 u(0.0, 0.05);
  RunCommanded(world, 1.0, u, Mode::kEnclose);
  const std::vector<Pose2> before = world.RobotPoses();
  RunCommanded(world, 0.5, u, Mode::kEnclose);
  for (size_t i = 0; i < before.size(); ++i) {
    EXPECT_NEAR((world.RobotPoses()[i].t - before[i].t - 0.5 * u).norm(), 0.0, 1e-4) << i;
    EXPECT_EQ(world.RobotPoses()[i].theta, before[i].theta);
  }
  for (const RobotStats& r : world.Result().robots) EXPECT_EQ(r.mode_share[0], 1.0);
}

TEST(Scenario, AStartWithOverlapsIsRefused) {
  const std::string object = R"(
object: {polygon: [[0.3, 0.0], [-0.15, 0.26], [-0.15, -0.26]], pose: [0, 0, 0]}
goal: [1, 0]
)";
  const SceneError inside = Refusal(object + R"(robots:
  - {id: 1, pose: [0.6, 0], footprint: point}
  - {id: 2, pose: [0.05, 0.02], footprint: point}
  - {id: 3, pose: [-0.3, -0.6], footprint: point}
)");
  EXPECT_EQ(inside.field, "robots[1].pose");
  EXPECT_THAT(inside.reason, HasSubstr("robot 2 starts inside the object"));
  EXPECT_EQ(inside.line, 6);
  const SceneError same = Refusal(object + R"(robots:
  - {id: 1, pose: [0.6, 0], footprint: point}
  - {id: 2, pose: [-0.4, 0.5], footprint: point}
  - {id: 3, pose: [0.6, 0, 1.0], footprint: point}
)");
  EXPECT_EQ(same.field, "robots[2].pose");
  EXPECT_THAT(same.reason, HasSubstr("robot 3 starts on robot 1 (robots[0]"));
  const SceneError overlapping = Refusal(object + R"(robots:
  - {id: 1, pose: [0.6, 0], footprint: {circle: 0.1}}
  - {id: 2, pose: [0.75, 0], footprint: {circle: 0.1}}
)");
  EXPECT_EQ(overlapping.field, "robots[1].pose");
  EXPECT_THAT(overlapping.reason, HasSubstr("overlapping by 0.05 m"));
  // Touching is no overlap: circles of 0.1 m, 0.2 m apart.
  Parse(object + R"(robots:
  - {id: 1, pose: [0.6, 0], footprint: {circle: 0.1}}
  - {id: 2, pose: [0.8, 0], footprint: {circle: 0.1}}
)");
}

// The start and rate checks refuse none of the shipped scenarios.
TEST(Scenario, EveryShippedScenarioIsAccepted) {
  int scenarios = 0;
  for (const auto& entry : std::filesystem::directory_iterator(std::string(CORRAL_SOURCE_DIR) +
                                                               "/examples/scenarios")) {
    for (const ScenarioDocument& doc : LoadScenarios(entry.path())) {
      EXPECT_FALSE(doc.error) << doc.error->Message();
      ++scenarios;
    }
  }
  EXPECT_GE(scenarios, 6);
}

// An escape follows a cage: robots that start on one side of the object never
// caged it, so however long it sits outside their ring it has not escaped;
// the same object caged and then left behind by its robots has.
TEST(World, OnlyACagedObjectCanEscape) {
  Scenario one_side = Parse(R"(
object: {polygon: [[0.3, 0.0], [-0.15, 0.26], [-0.15, -0.26]], pose: [0, 0, 0]}
robots:
  - {id: 1, pose: [0.6, 0.3], footprint: {circle: 0.05}}
  - {id: 2, pose: [0.6, 0.0], footprint: {circle: 0.05}}
  - {id: 3, pose: [0.6, -0.3], footprint: {circle: 0.05}}
goal: [-3.0, 0.0]
duration: 2
)");
  const SimResult never = Simulate(one_side, 1);
  EXPECT_FALSE(never.escaped);
  EXPECT_FALSE(never.success);

  const Scenario tight = Parse(kTight);
  SimOptions options;
  options.external_control = true;
  World world(tight, 1, options);
  // Robots 1 and 3 leave to the right; robot 2 goes round the object's top
  // and follows: from t = 2 s every robot is right of the object.
  while (!world.Done() && world.time() < 4.0) {
    if (world.ControlDue()) {
      const bool up = world.time() < 1.0;
      world.Command(0, Vec2(0.5, 0.5), Mode::kMaintainClosure, true);
      world.Command(1, up ? Vec2(0.0, 0.5) : Vec2(0.5, 0.0), Mode::kMaintainClosure, true);
      world.Command(2, Vec2(0.5, -0.5), Mode::kMaintainClosure, true);
    }
    world.Step();
  }
  EXPECT_TRUE(world.Result().escaped);
}

// Where the scenario is in the world changes nothing that matters: kTriangle
// written at map-like coordinates (object, robots and goal moved alike) is
// read, closed and carried to the goal as at the origin.
TEST(World, AMovedScenarioRunsAsAtTheOrigin) {
  const SimResult here = Simulate(Parse(kTriangle), 1);
  ASSERT_TRUE(here.success);
  for (const auto& [dx, dy] : {std::pair{1e4, 0.0}, std::pair{5e5, 4.5e6}, std::pair{-1e7, 1e7}}) {
    std::ostringstream text;
    text.precision(17);
    const auto at = [&](double x, double y) {
      std::ostringstream p;
      p.precision(17);
      p << "[" << x + dx << ", " << y + dy;
      return p.str();
    };
    text << "object: {polygon: [[0.3, 0.0], [-0.15, 0.26], [-0.15, -0.26]], pose: " << at(0, 0)
         << ", 0]}\nrobots:\n"
         << "  - {id: 1, pose: " << at(0.6, 0.1) << "], footprint: {circle: 0.05}}\n"
         << "  - {id: 2, pose: " << at(-0.4, 0.5) << "], footprint: {circle: 0.05}}\n"
         << "  - {id: 3, pose: " << at(-0.3, -0.6) << "], footprint: {circle: 0.05}}\n"
         << "goal: " << at(1.0, 0.0) << "]\n";
    const SimResult there = Simulate(Parse(text.str()), 1);
    SCOPED_TRACE("moved by (" + std::to_string(dx) + ", " + std::to_string(dy) + ") m");
    EXPECT_TRUE(there.success);
    EXPECT_FALSE(there.escaped);
    EXPECT_EQ(there.closure_lost_steps, 0);
    EXPECT_NEAR(there.time_to_goal, here.time_to_goal, 0.05);
    EXPECT_NEAR(there.time_to_closure, here.time_to_closure, 0.05);
    EXPECT_NEAR(there.min_margin, here.min_margin, 1e-3);
  }
}

TEST(World, ClosureLostCountsOnlyTheStepsTheRobotsClaimClosure) {
  const Scenario s = Parse(kTight);  // caged
  SimOptions options;
  options.external_control = true;
  // Robots spreading away open the cage: in Enclose that is no fault, in
  // MaintainClosure every step not caged is closure lost; a status claiming
  // closure (robot 0's, `claim`) is false on every such step, in any mode.
  const auto run = [&](double speed, Mode mode, bool claim) {
    World world(s, 1, options);
    while (!world.Done() && world.time() < 2.0) {
      if (world.ControlDue()) {
        const std::vector<Pose2> poses = world.RobotPoses();
        for (size_t i = 0; i < poses.size(); ++i) {
          world.Command(i, speed * poses[i].t.normalized(), mode, claim && i == 0);
        }
      }
      world.Step();
    }
    return world.Result();
  };
  const SimResult holding = run(0.0, Mode::kMaintainClosure, true);
  const SimResult enclosing = run(0.2, Mode::kEnclose, false);
  const SimResult claiming = run(0.2, Mode::kMaintainClosure, false);
  const SimResult vouching = run(0.2, Mode::kEnclose, true);
  EXPECT_EQ(holding.closure_lost_steps, 0);
  EXPECT_EQ(holding.false_claim_steps, 0);
  EXPECT_EQ(enclosing.closure_lost_steps, 0);
  EXPECT_EQ(enclosing.false_claim_steps, 0);
  EXPECT_GT(claiming.closure_lost_steps, 100);
  EXPECT_LT(claiming.closure_lost_steps, claiming.steps);
  EXPECT_EQ(claiming.false_claim_steps, 0);
  EXPECT_EQ(claiming.robots[0].mode_share[1], 1.0);
  EXPECT_EQ(vouching.closure_lost_steps, 0);
  EXPECT_EQ(vouching.false_claim_steps, claiming.closure_lost_steps);
  EXPECT_THAT(vouching.risks, ::testing::Contains("failed"));
}

}  // namespace
}  // namespace corral

namespace corral {
namespace {

// Four robots press slowly inward on the paper's Nomad (Extension 5) while it
// pushes toward a gap too narrow for it (0.57 m between centres; it needs
// 0.7): every pair constraint holds by 13 cm on the true shapes, so the
// object is caged. The simulator sets each robot's velocity every step, and
// Box2D lets robots that squeeze the object sink into it by more than its
// 5 mm slop (the live adversary runs showed 1.0 cm, between two robots in
// MaintainClosure): within the world's contact tolerance those are contacts,
// not a lost cage. Squeezed harder, the robots pass into the object, and that
// is still a cage lost.
TEST(World, RobotsSqueezingTheAdversaryKeepItCagedUntilTheyPassIntoIt) {
  const Scenario s = Parse(R"(
name: pressed
object: {circle: 0.25, pose: [0, 0, 0]}
robots:
  - {id: 1, pose: [0.4, 0.0], footprint: {circle: 0.1}}
  - {id: 2, pose: [0.0, 0.4], footprint: {circle: 0.1}}
  - {id: 3, pose: [-0.4, 0.0], footprint: {circle: 0.1}}
  - {id: 4, pose: [0.0, -0.4], footprint: {circle: 0.1}}
goal: [3.0, 0.0]
object_mass: 20
adversary: {speed: 0.05, max_accel: 1.0, avoid_radius: 0.3}
)");
  const auto run = [&](double contact_tolerance, double squeeze) {
    SimOptions options;
    options.external_control = true;
    options.contact_tolerance = contact_tolerance;
    World world(s, 1, options);
    while (!world.Done() && world.time() < 4.0) {
      if (world.ControlDue()) {
        const std::vector<Pose2> at = world.RobotPoses();
        for (size_t i = 0; i < 4; ++i) {
          world.Command(i, -squeeze * at[i].t.normalized(), Mode::kMaintainClosure, true);
        }
      }
      world.Step();
    }
    return world.Result();
  };
  const SimResult held = run(SimOptions().contact_tolerance, 0.015);
  std::printf("squeezed at 1.5 cm/s: deepest contact %.4f m, closure lost %lld steps\n",
              held.max_contact_depth, static_cast<long long>(held.closure_lost_steps));
  EXPECT_GT(held.max_contact_depth, 0.005);  // beyond Box2D's slop
  EXPECT_LT(held.max_contact_depth, SimOptions().contact_tolerance);
  EXPECT_EQ(held.closure_lost_steps, 0);
  EXPECT_FALSE(held.escaped);
  // An oracle that takes only the slop for contact calls the cage lost.
  EXPECT_GT(run(0.005, 0.015).closure_lost_steps, 0);
  const SimResult crushed = run(SimOptions().contact_tolerance, 0.05);
  EXPECT_GT(crushed.max_contact_depth, SimOptions().contact_tolerance);
  EXPECT_GT(crushed.closure_lost_steps, 0);
}

}  // namespace
}  // namespace corral
