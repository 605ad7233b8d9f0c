// Closed loop (label slow): every shipped scenario reaches its goal with zero
// closure-lost steps over 20 seeds at its stated noise, the adversary never
// escapes, stale orientation estimates defeat a fixed rotation interval
// but not the age-widened one, and the live battery's scenarios under the
// live sensing model.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <string>

#include "corral/sim/world.h"

namespace corral {
namespace {

Scenario Load(const std::string& path) {
  const auto docs = LoadScenarios(path);
  EXPECT_EQ(docs.size(), 1u);
  EXPECT_FALSE(docs[0].error) << docs[0].error->Message();
  return *docs[0].scenario;
}

std::vector<SimResult> Trials(const Scenario& s, int seeds, uint64_t first) {
  std::vector<SimResult> results;
  for (int k = 0; k < seeds; ++k) results.push_back(Simulate(s, first + k));
  return results;
}

class ShippedScenario : public ::testing::TestWithParam<const char*> {};

TEST_P(ShippedScenario, ReachesTheGoalWithoutLosingClosureOverTwentySeeds) {
  const Scenario s =
      Load(std::string(CORRAL_SOURCE_DIR) + "/examples/scenarios/" + GetParam() + ".yaml");
  const auto results = Trials(s, 20, 1);
  for (const SimResult& r : results) {
    EXPECT_TRUE(r.success) << GetParam() << " seed " << r.seed;
    EXPECT_EQ(r.closure_lost_steps, 0) << GetParam() << " seed " << r.seed;
    EXPECT_FALSE(r.escaped) << GetParam() << " seed " << r.seed;
    EXPECT_GT(r.min_margin, 0.0) << GetParam() << " seed " << r.seed;
  }
  const TrialsSummary t = Summarize(results, 1);
  std::printf(
      "%s: %d/%d, time to goal mean %.2f s max %.2f s, worst closure lost %lld, min "
      "margin %.4f m\n",
      GetParam(), t.successes, t.trials, t.time_to_goal_mean, t.time_to_goal_max,
      static_cast<long long>(t.closure_lost_steps_worst), t.min_margin);
}

INSTANTIATE_TEST_SUITE_P(Examples, ShippedScenario,
                         ::testing::Values("triangle-3-rect", "rectangle-4-circles",
                                           "pentagon-5-points", "adversary-4-nomad",
                                           "team-20-octagon", "unicycle-4-square"));

// A triangle spun by its own drive at 0.3 rad/s (omega_max 0.35) while its
// orientation is measured only every 2 s: with dT fixed at one control period
// the robots hold constraints at an orientation the object left long ago.
// A triangle spinning at `spin` [rad/s] inside five robots whose orientation
// estimate arrives every 1 / orientation_rate s; with `adversary_speed` > 0 it
// also drives itself toward the widest gap. Neighbour positions are taken as
// exact (neighbour_k_sigma 0), so that the orientation interval alone decides.
std::string Stale(bool widen, double orientation_rate, double spin, double omega_max,
                  double adversary_speed) {
  char text[1024];
  std::snprintf(text, sizeof(text), R"(
name: stale-orientation
object: {polygon: [[0.3, 0.0], [-0.15, 0.26], [-0.15, -0.26]], pose: [0, 0, 0]}
robots:
  - {id: 1, pose: [0.7, 0.0], footprint: {circle: 0.05}}
  - {id: 2, pose: [0.216, 0.666], footprint: {circle: 0.05}}
  - {id: 3, pose: [-0.566, 0.411], footprint: {circle: 0.05}}
  - {id: 4, pose: [-0.566, -0.411], footprint: {circle: 0.05}}
  - {id: 5, pose: [0.216, -0.666], footprint: {circle: 0.05}}
goal: [2.5, 0.0]
duration: 60
adversary: {speed: %g, spin: %g}
noise: {position_sigma: 0.003, theta_sigma: 0.01, latency: 0.05, orientation_rate: %g}
controller: {omega_max: %g, widen_with_age: %s, neighbour_k_sigma: 0}
)",
                adversary_speed, spin, orientation_rate, omega_max, widen ? "true" : "false");
  return text;
}

struct StaleTally {
  int lost = 0;
  int escaped = 0;
};

StaleTally RunStale(bool widen, int seeds, double orientation_rate, double spin, double omega_max,
                    double adversary_speed) {
  const auto docs = ParseScenarios(Stale(widen, orientation_rate, spin, omega_max, adversary_speed),
                                   "stale.yaml");
  EXPECT_TRUE(docs[0].scenario) << docs[0].error->Message();
  StaleTally t;
  for (const SimResult& r : Trials(*docs[0].scenario, seeds, 100)) {
    t.lost += r.closure_lost_steps > 0;
    t.escaped += r.escaped;
    if (widen) {
      EXPECT_TRUE(r.success) << "seed " << r.seed;
      EXPECT_EQ(r.closure_lost_steps, 0) << "seed " << r.seed;
      EXPECT_FALSE(r.escaped) << "seed " << r.seed;
    }
  }
  return t;
}

TEST(StaleOrientation, AFixedIntervalLosesClosureTheAgeWidenedOneKeeps) {
  const int seeds = 10;
  const StaleTally fixed = RunStale(false, seeds, 0.5, 0.3, 0.35, 0.0);
  const StaleTally widened = RunStale(true, seeds, 0.5, 0.3, 0.35, 0.0);
  std::printf("closure lost in %d/%d runs with a fixed interval, %d/%d age-widened\n", fixed.lost,
              seeds, widened.lost, seeds);
  EXPECT_GE(fixed.lost, seeds / 2);
  EXPECT_EQ(widened.lost, 0);
}

// With estimates up to 20 s old and an object that drives itself out, the fixed
// interval's open cage is used: the adversary escapes. The age-widened interval
// keeps it caged.
TEST(StaleOrientation, AFixedIntervalLetsTheAdversaryEscapeTheAgeWidenedOneDoesNot) {
  const int seeds = 12;
  const StaleTally fixed = RunStale(false, seeds, 0.05, 0.5, 0.6, 0.15);
  const StaleTally widened = RunStale(true, seeds, 0.05, 0.5, 0.6, 0.15);
  std::printf("escapes in %d/%d runs with a fixed interval, %d/%d age-widened\n", fixed.escaped,
              seeds, widened.escaped, seeds);
  EXPECT_GE(fixed.escaped, 3);
  EXPECT_EQ(widened.escaped, 0);
}

}  // namespace
}  // namespace corral

namespace corral {
namespace {

// The live sensing model as the real pipeline shows it on renders: robots
// behind the object or others are seen only through shared detections, one
// sight line in ten is missed, the goal marker is found out to 2.7 m (seen at
// 2.33 and 2.36 m, missed at 3.18 and 3.30 m on the first frame of
// hexagon-4-shuffled), neighbour estimates 3 mm off for a whole run.
void LiveNoise(Scenario* s) {
  s->noise.occlusion = true;
  s->noise.dropout = 0.1;
  s->noise.goal_range = 2.7;
  s->noise.bias_sigma = 0.003;
  s->noise.position_sigma = 0.003;
  s->noise.theta_sigma = 0.01;
  s->noise.latency = 0.05;
  s->noise.goal_from_team_file = true;  // as `corral node` by default
}

// The shipped unicycle team's goal is 3.2 m from the object, 2.7-3.9 m from
// its robots: live, none of them saw the marker, and holding for want of a
// sighting the team never got there (before the node read the team file's
// goal). Sightings within 2 m reproduce that; placing the team file's goal
// through the first object estimate, the team gets there.
TEST(LiveSensing, AGoalNeverSeenIsTakenFromTheTeamFile) {
  Scenario s = Load(std::string(CORRAL_SOURCE_DIR) + "/examples/scenarios/unicycle-4-square.yaml");
  LiveNoise(&s);
  s.noise.goal_range = 2.0;
  s.noise.goal_from_team_file = false;
  const SimResult held = Simulate(s, 1);
  EXPECT_FALSE(held.success);
  EXPECT_EQ(held.closure_lost_steps, 0);
  for (const RobotStats& r : held.robots) EXPECT_EQ(r.goal_seen, 0.0);
  s.noise.goal_from_team_file = true;
  const SimResult carried = Simulate(s, 1);
  EXPECT_TRUE(carried.success);
  EXPECT_EQ(carried.closure_lost_steps, 0);
  std::printf("held: success %d; from the team file: goal at %.2f s\n", held.success,
              carried.time_to_goal);
}

// The unicycle team with its orientation as the live pipeline estimates it
// (`corral node --trace` against the truth: 0.15-0.25 deg median, every
// frame), five times sharper than the scenario's noise model. The rotation
// interval then holds the cage loose, and while the team carries, a body 40
// deg off its heading slips sideways out of it (it moves only along its
// heading); with delta1 = -2 cm, 11 of 40 seeds escape, as the live runs did.
// The unicycle's earlier constraint term (ForUnicycle) keeps every seed.
TEST(LiveSensing, AUnicycleTeamSharplyEstimatedKeepsItsCage) {
  Scenario s = Load(std::string(CORRAL_SOURCE_DIR) + "/examples/scenarios/unicycle-4-square.yaml");
  s.noise.position_sigma = 0.003;
  s.noise.theta_sigma = 0.004;
  s.noise.orientation_rate = 0.0;  // every control step
  int escapes = 0, escapes_unled = 0;
  for (uint64_t seed = 1; seed <= 12; ++seed) {
    const SimResult r = Simulate(s, seed);
    SCOPED_TRACE("seed " + std::to_string(seed));
    EXPECT_TRUE(r.success);
    EXPECT_EQ(r.closure_lost_steps, 0);
    escapes += r.escaped;
  }
  EXPECT_EQ(escapes, 0);
  s.controller.unicycle_lead = 0.0;  // delta1 as given: the escapes come back
  for (uint64_t seed = 1; seed <= 12; ++seed) escapes_unled += Simulate(s, seed).escaped;
  EXPECT_GT(escapes_unled, 0);
  std::printf("12 seeds: %d escapes led, %d without the lead\n", escapes, escapes_unled);
}

// The Nomad pushes the square while robots re-enclose: a robot whose
// estimates of the ring all hold still claims closure while a teammate's own
// test has failed and it moves to re-enclose, and the gap opens within the
// estimates' 50 ms and the claim's control period. Told its teammates'
// statuses, no robot claims closure the truth does not have; modes and
// motion are the same either way.
TEST(LiveSensing, ClaimsHeedTheTeammatesStatuses) {
  Scenario s = Load(std::string(CORRAL_SOURCE_DIR) + "/examples/scenarios/adversary-4-nomad.yaml");
  LiveNoise(&s);
  SimOptions deaf;
  deaf.teammate_statuses = false;
  int false_claims = 0, false_claims_deaf = 0;
  for (uint64_t seed = 1; seed <= 10; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const SimResult heard = Simulate(s, seed);
    const SimResult not_heard = Simulate(s, seed, deaf);
    EXPECT_TRUE(heard.success);
    EXPECT_EQ(heard.closure_lost_steps, 0);
    EXPECT_EQ(heard.time_to_goal, not_heard.time_to_goal);
    EXPECT_EQ(heard.min_margin, not_heard.min_margin);
    false_claims += heard.false_claim_steps > 0;
    false_claims_deaf += not_heard.false_claim_steps > 0;
  }
  EXPECT_EQ(false_claims, 0);
  EXPECT_GT(false_claims_deaf, 0);
  std::printf("10 seeds: %d with a false claim, %d without the statuses\n", false_claims,
              false_claims_deaf);
}

// The live battery's scenarios (tests/apps/CMakeLists.txt) over two seeds:
// each reaches the goal without losing closure, and the runs that failed live
// before robots shared their goal sightings (rectangle-4-circles, seeds 1 and
// 2: two robots never saw the marker past the object) are called risky for
// that reason.
TEST(LiveSensing, TheLiveBatteryCompletesAndItsFragileRunsAreFlagged) {
  const std::string dir = std::string(CORRAL_SOURCE_DIR);
  for (const std::string& file : {dir + "/examples/scenarios/rectangle-4-circles.yaml",
                                  dir + "/examples/scenarios/adversary-4-nomad.yaml",
                                  dir + "/examples/scenarios/unicycle-4-square.yaml",
                                  dir + "/examples/scenarios/pentagon-5-points.yaml",
                                  dir + "/examples/scenarios/triangle-3-rect.yaml",
                                  dir + "/examples/scenarios/team-20-octagon.yaml",
                                  dir + "/tests/apps/data/live/bar-8-mixed.yaml",
                                  dir + "/tests/apps/data/live/hexagon-4-shuffled.yaml",
                                  dir + "/tests/apps/data/live/octagon-6-hidden.yaml"}) {
    Scenario s = Load(file);
    LiveNoise(&s);
    for (uint64_t seed : {1, 2}) {
      const SimResult r = Simulate(s, seed);
      SCOPED_TRACE(s.scene.name + " seed " + std::to_string(seed));
      EXPECT_TRUE(r.success);
      EXPECT_EQ(r.closure_lost_steps, 0);
      EXPECT_EQ(r.false_claim_steps, 0);
      EXPECT_FALSE(r.escaped);
      std::string risks;
      for (const std::string& k : r.risks) risks += " " + k;
      std::printf("%s seed %d: goal at %.2f s, min margin %.4f m, risks:%s\n", s.scene.name.c_str(),
                  static_cast<int>(seed), r.time_to_goal, r.min_margin,
                  risks.empty() ? " none" : risks.c_str());
      if (s.scene.name == "rectangle-4-circles") {
        EXPECT_NE(std::find(r.risks.begin(), r.risks.end(), "goal"), r.risks.end());
      }
    }
  }
}

// Before the robots shared their goal sightings and read the team file's
// goal, each knew the goal from its own sightings alone. With that goal
// knowledge the sensing model calls risky every battery run that failed
// live then: the rectangle (escaped), the held-out hexagon (closure lost
// in 1151 of 4696 steps), the bar (escaped) and the unicycles (150 s without
// moving); the bar escapes here too.
TEST(LiveSensing, WithoutSharedGoalSightingsTheRunsThatFailedLiveAreRisky) {
  const std::string dir = std::string(CORRAL_SOURCE_DIR);
  for (const std::string& file : {dir + "/examples/scenarios/rectangle-4-circles.yaml",
                                  dir + "/examples/scenarios/unicycle-4-square.yaml",
                                  dir + "/tests/apps/data/live/bar-8-mixed.yaml",
                                  dir + "/tests/apps/data/live/hexagon-4-shuffled.yaml"}) {
    Scenario s = Load(file);
    LiveNoise(&s);
    s.noise.goal_from_team_file = false;
    s.noise.goal_shared = false;
    for (uint64_t seed : {1, 2}) {
      const SimResult r = Simulate(s, seed);
      SCOPED_TRACE(s.scene.name + " seed " + std::to_string(seed));
      std::string risks;
      for (const std::string& k : r.risks) risks += " " + k;
      std::printf("%s seed %d, own sightings only: goal at %.2f s, closure lost %lld,%s risks:%s\n",
                  s.scene.name.c_str(), static_cast<int>(seed), r.time_to_goal,
                  static_cast<long long>(r.closure_lost_steps), r.escaped ? " ESCAPED," : "",
                  risks.empty() ? " none" : risks.c_str());
      EXPECT_FALSE(r.risks.empty());
      if (s.scene.name == "bar-8-mixed") {
        EXPECT_TRUE(r.escaped);
      }
    }
  }
}

}  // namespace
}  // namespace corral
