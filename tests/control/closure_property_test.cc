// Property tests over random scenes: the decentralized test is sound against
// the exact oracle (zero exceptions), and the exact polygonal method accepts
// whatever the virtual-point method accepts.
#include <gtest/gtest.h>

#include "corral/control/closure.h"
#include "corral/control/oracle.h"
#include "test_util.h"

namespace corral {
namespace {

struct Tally {
  int scenes = 0;
  int caged = 0;
  int oracle_caged = 0;
  int unsound = 0;
};

// Runs `scenes` random scenes with rotation half-widths up to max_half_width
// [rad]; with a width of zero the oracle is asked about one slice.
Tally Sweep(unsigned seed, int scenes, double max_half_width, PolygonMethod method) {
  std::mt19937 rng(seed);
  ClosureOptions options;
  options.method = method;
  OracleOptions oracle;
  oracle.slices_per_radian = 60.0;
  Tally t;
  for (int k = 0; k < scenes; ++k) {
    const testing::RandomScene s = testing::MakeRandomScene(rng, max_half_width);
    const TeamClosure team = TestTeam(s.object, s.object_pose, s.robots, s.interval, options);
    const bool exact = s.interval.Width() > 0.0
                           ? OracleCagedOver(s.object, s.object_pose, s.robots, s.interval, oracle)
                           : OracleCagedAt(s.object, s.object_pose, s.robots, oracle).caged;
    ++t.scenes;
    t.caged += team.caged;
    t.oracle_caged += exact;
    if (team.caged && !exact) {
      ++t.unsound;
      ADD_FAILURE() << "scene " << k << " (seed " << seed << "): decentralized caged, oracle not";
    }
  }
  return t;
}

void ExpectInformative(const Tally& t) {
  // A sweep where nothing is caged (or everything) would prove nothing.
  EXPECT_GT(t.caged, t.scenes / 10) << "caged " << t.caged << " of " << t.scenes;
  EXPECT_GT(t.oracle_caged - t.caged, 0) << "the decentralized test is conservative somewhere";
  EXPECT_LT(t.oracle_caged, t.scenes);
  EXPECT_EQ(t.unsound, 0);
  std::printf("scenes %d, decentralized caged %d, oracle caged %d\n", t.scenes, t.caged,
              t.oracle_caged);
}

TEST(ClosureProperty, SoundAtFixedThetaExact) {
  ExpectInformative(Sweep(101, 3000, 0.0, PolygonMethod::kExact));
}

TEST(ClosureProperty, SoundAtFixedThetaVirtualPoints) {
  ExpectInformative(Sweep(102, 2000, 0.0, PolygonMethod::kVirtualPoints));
}

TEST(ClosureProperty, SoundOverRotationIntervalsExact) {
  ExpectInformative(Sweep(103, 3500, 0.35, PolygonMethod::kExact));
}

TEST(ClosureProperty, SoundOverRotationIntervalsVirtualPoints) {
  ExpectInformative(Sweep(104, 1500, 0.35, PolygonMethod::kVirtualPoints));
}

TEST(ClosureProperty, ExactAcceptsWhatVirtualPointsAccept) {
  std::mt19937 rng(105);
  ClosureOptions exact;
  ClosureOptions virtual_points;
  virtual_points.method = PolygonMethod::kVirtualPoints;
  int exact_wider = 0;
  for (int k = 0; k < 3000; ++k) {
    const testing::RandomScene s = testing::MakeRandomScene(rng, k % 2 ? 0.35 : 0.0);
    const TeamClosure e = TestTeam(s.object, s.object_pose, s.robots, s.interval, exact);
    const TeamClosure v = TestTeam(s.object, s.object_pose, s.robots, s.interval, virtual_points);
    if (v.caged) {
      EXPECT_TRUE(e.caged) << "scene " << k;
    }
    for (size_t i = 0; i < e.robots.size(); ++i) {
      const RobotClosure& re = e.robots[i].closure;
      const RobotClosure& rv = v.robots[i].closure;
      EXPECT_LE(re.left.value, rv.left.value + 1e-12);
      EXPECT_LE(re.right.value, rv.right.value + 1e-12);
    }
    exact_wider += e.caged && !v.caged;
  }
  EXPECT_GT(exact_wider, 0);
}

}  // namespace
}  // namespace corral
