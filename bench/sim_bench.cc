// Benchmarks of the closed loop: one robot's control step (BM_ControlStep/<m>,
// m object vertices), whole simulation steps for n robots (BM_SimStep/<n>,
// with the cost per robot as a counter), and the exact oracle over the same
// team (BM_OracleStep/<n>), the peer baseline a step would pay to judge it.
#include <benchmark/benchmark.h>

#include <numbers>

#include "corral/control/controller.h"
#include "corral/control/oracle.h"
#include "corral/sim/world.h"

namespace corral {
namespace {

// Six point robots caging a regular m-gon (circumradius 0.3 m), as one
// robot's inputs: the steady MaintainClosure / GoToGoal step.
void BM_ControlStep(benchmark::State& state) {
  const int m = static_cast<int>(state.range(0));
  const ObjectModel object(Footprint::Polygon(ConvexPolygon::Regular(m, 0.3, 0.1)));
  ControllerOptions options;
  ClosureController controller(object, options);
  ControllerInput in;
  std::vector<Robot> team;
  for (int i = 0; i < 6; ++i) {
    const double a = std::numbers::pi / 3 * i + 0.05;
    team.push_back({i + 1, Pose2(0.34 * std::cos(a), 0.34 * std::sin(a), 0), Footprint::Point()});
  }
  in.self.robot = team[0];
  for (int i = 1; i < 6; ++i) in.others.push_back({team[i], Eigen::Matrix3d::Zero(), {}});
  in.object.sigma_theta = 0.01;
  in.goal = Vec2(3, 0);
  ControllerOutput out = controller.Step(in);  // leaves Enclose
  for (auto _ : state) {
    out = controller.Step(in);
    benchmark::DoNotOptimize(out);
  }
  state.SetLabel(ToString(out.mode));
}
BENCHMARK(BM_ControlStep)->DenseRange(3, 16)->Unit(benchmark::kMicrosecond);

// n circular robots (radius 0.1 m) 0.25 m apart around an octagon sized to
// match, each seeing only robots within 1 m (so its controller's cost does not
// grow with n); Box2D physics at 100 Hz, control at 20 Hz, oracle off.
Scenario Team(int n) {
  const double ring = n * 0.25 / (2 * std::numbers::pi) + 0.3;
  Scenario s;
  s.scene.name = "bench";
  s.scene.object = Footprint::Polygon(ConvexPolygon::Regular(8, ring - 0.3, 0.2));
  for (int i = 0; i < n; ++i) {
    const double a = 2 * std::numbers::pi * i / n;
    s.scene.robots.push_back(
        {i + 1, Pose2(ring * std::cos(a), ring * std::sin(a), 0), Footprint::Circle(0.1)});
    s.models.emplace_back();
  }
  s.scene.goal = Vec2(1e4, 0.0);  // never reached: every step is a carrying step
  s.duration = 1e9;
  s.noise.position_sigma = 0.005;
  s.noise.range = 1.0;
  s.object_mass = static_cast<double>(n);
  s.controller.delta2 = -1e3;  // a large team: no jamming guard (see team-20-octagon)
  s.controller.control_period = 1.0 / s.control_rate;
  return s;
}

void BM_SimStep(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  SimOptions options;
  options.oracle = false;
  World world(Team(n), 1, options);
  for (auto _ : state) world.Step();
  if (world.Done()) state.SkipWithError("the run ended (goal, escape or duration)");
  state.counters["robots"] = n;
  state.counters["per_robot"] = benchmark::Counter(
      n, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_SimStep)->Arg(3)->Arg(10)->Arg(100)->Arg(1000)->Unit(benchmark::kMicrosecond);

void BM_OracleStep(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const Scenario s = Team(n);
  const ObjectModel object(s.scene.object);
  for (auto _ : state) {
    benchmark::DoNotOptimize(OracleCagedAt(object, s.scene.object_pose, s.scene.robots));
  }
  state.counters["per_robot"] = benchmark::Counter(
      n, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_OracleStep)->Arg(3)->Arg(10)->Arg(100)->Arg(1000)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace corral

BENCHMARK_MAIN();
