// Closed loop (label slow): every shipped scenario reaches its goal with zero
// closure-lost steps over 20 seeds at its stated noise, the adversary never
// escapes, and stale orientation estimates defeat a fixed rotation interval
// but not the age-widened one.
#include <gtest/gtest.h>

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
// also drives itself toward the widest gap.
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
controller: {omega_max: %g, widen_with_age: %s}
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
