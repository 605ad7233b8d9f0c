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
std::string Stale(bool widen) {
  return std::string(R"(
name: stale-orientation
object: {polygon: [[0.3, 0.0], [-0.15, 0.26], [-0.15, -0.26]], pose: [0, 0, 0]}
robots:
  - {id: 1, pose: [0.7, 0.0], footprint: {circle: 0.05}}
  - {id: 2, pose: [0.216, 0.666], footprint: {circle: 0.05}}
  - {id: 3, pose: [-0.566, 0.411], footprint: {circle: 0.05}}
  - {id: 4, pose: [-0.566, -0.411], footprint: {circle: 0.05}}
  - {id: 5, pose: [0.216, -0.666], footprint: {circle: 0.05}}
goal: [2.5, 0.0]
duration: 90
adversary: {speed: 0.0, spin: 0.3}
noise: {position_sigma: 0.003, theta_sigma: 0.01, latency: 0.05, orientation_rate: 0.5}
controller: {omega_max: 0.35, widen_with_age: )") +
         (widen ? "true" : "false") + "}\n";
}

TEST(StaleOrientation, AFixedIntervalLosesClosureTheAgeWidenedOneKeeps) {
  const int seeds = 10;
  int fixed_lost = 0, widened_lost = 0;
  for (bool widen : {false, true}) {
    const auto docs = ParseScenarios(Stale(widen), "stale.yaml");
    ASSERT_TRUE(docs[0].scenario) << docs[0].error->Message();
    for (const SimResult& r : Trials(*docs[0].scenario, seeds, 100)) {
      EXPECT_TRUE(r.success) << "widen " << widen << " seed " << r.seed;
      EXPECT_FALSE(r.escaped);
      (widen ? widened_lost : fixed_lost) += r.closure_lost_steps > 0;
      if (widen) {
        EXPECT_EQ(r.closure_lost_steps, 0) << "seed " << r.seed;
      }
    }
  }
  std::printf("closure lost in %d/%d runs with a fixed interval, %d/%d age-widened\n", fixed_lost,
              seeds, widened_lost, seeds);
  EXPECT_GE(fixed_lost, seeds / 2);
  EXPECT_EQ(widened_lost, 0);
}

}  // namespace
}  // namespace corral
