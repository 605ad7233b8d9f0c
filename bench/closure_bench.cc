// Benchmarks of the decentralized closure test beside the exact oracle (the
// peer baseline in the same binary): one robot's test, and the team per robot.
#include <benchmark/benchmark.h>

#include <numbers>
#include <random>

#include "corral/control/closure.h"
#include "corral/control/oracle.h"

namespace corral {
namespace {

ConvexPolygon Box(double hx, double hy) {
  return *ConvexPolygon::Create({{-hx, -hy}, {hx, -hy}, {hx, hy}, {-hx, hy}}, nullptr);
}

// A regular m-gon object of circumradius 0.3 m with n robots on a ring that
// cages it: neighbours 0.9 of D's width apart.
struct Ring {
  ObjectModel object;
  std::vector<Robot> robots;
};

Ring MakeRing(int m, int n, const Footprint& footprint) {
  const ConvexPolygon body = ConvexPolygon::Regular(m, 0.3, 0.1);
  Ring ring{ObjectModel(Footprint::Polygon(body)), {}};
  // Half the smallest width of D over the chord between neighbours.
  const double h_min =
      *std::min_element(ring.object.Offsets().begin(), ring.object.Offsets().end());
  const double chord = 0.9 * h_min + 2.0 * footprint.Reach();
  const double radius = std::max(0.45, chord / (2.0 * std::sin(std::numbers::pi / n)));
  for (int i = 0; i < n; ++i) {
    const double a = 2.0 * std::numbers::pi * i / n;
    ring.robots.push_back({i + 1, Pose2(radius * std::cos(a), radius * std::sin(a), a), footprint});
  }
  return ring;
}

// One robot's test against both neighbours on a ring of four.
void RobotTest(benchmark::State& state, const Footprint& footprint, double half_width) {
  const Ring ring = MakeRing(static_cast<int>(state.range(0)), 4, footprint);
  const RoundedConvex self = ring.robots[0].footprint.At(ring.robots[0].pose);
  const RoundedConvex left = ring.robots[3].footprint.At(ring.robots[3].pose);
  const RoundedConvex right = ring.robots[1].footprint.At(ring.robots[1].pose);
  const RotationInterval interval = RotationInterval::Around(0.0, half_width);
  for (auto _ : state) {
    benchmark::DoNotOptimize(TestRobot(ring.object, self, left, right, interval));
  }
}

// Point robots, one slice (Proposition 2).
void BM_ClosureRobot(benchmark::State& state) { RobotTest(state, Footprint::Point(), 0.0); }
BENCHMARK(BM_ClosureRobot)->DenseRange(3, 16);

// Point robots over theta -+ 0.2 rad (J_i, Section 3.3).
void BM_ClosureRobotRotation(benchmark::State& state) { RobotTest(state, Footprint::Point(), 0.2); }
BENCHMARK(BM_ClosureRobotRotation)->DenseRange(3, 16);

// 0.2 x 0.12 m rectangles, the exact method, over theta -+ 0.2 rad.
void BM_ClosureRobotPolygonRotation(benchmark::State& state) {
  RobotTest(state, Footprint::Polygon(Box(0.1, 0.06)), 0.2);
}
BENCHMARK(BM_ClosureRobotPolygonRotation)->DenseRange(3, 16);

// The peer baseline: the same verdict from the Boost.Geometry oracle (one
// slice, point robots, the team of four).
void BM_ClosureOracle(benchmark::State& state) {
  const Ring ring = MakeRing(static_cast<int>(state.range(0)), 4, Footprint::Point());
  for (auto _ : state) {
    benchmark::DoNotOptimize(OracleCagedAt(ring.object, Pose2(), ring.robots));
  }
}
BENCHMARK(BM_ClosureOracle)->DenseRange(3, 16);

// The whole team's decentralized test (what n robots compute together),
// reported per robot: flat in n.
void BM_ClosureTeam(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const Ring ring = MakeRing(8, n, Footprint::Point());
  const RotationInterval fixed = RotationInterval::Fixed(0.0);
  for (auto _ : state) {
    benchmark::DoNotOptimize(TestTeam(ring.object, Pose2(), ring.robots, fixed));
  }
  state.SetItemsProcessed(state.iterations() * n);
  state.counters["per_robot"] =
      benchmark::Counter(static_cast<double>(n), benchmark::Counter::kIsIterationInvariantRate |
                                                     benchmark::Counter::kInvert);
}
BENCHMARK(BM_ClosureTeam)->Arg(3)->Arg(10)->Arg(30)->Arg(100)->Arg(300)->Arg(1000);

}  // namespace
}  // namespace corral

BENCHMARK_MAIN();
