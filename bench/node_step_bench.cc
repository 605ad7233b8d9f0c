// One robot's control step at team scale, stage by stage, as `corral node
// --camera sim:320x240` runs it: team-20-octagon's object and robots in a
// ring 1.7 m round it, carrying it at 0.1 m/s. Robot 1 renders its camera,
// detects tags and collars, takes every neighbour's frame of the step before
// (their cameras rendered and detected beforehand, untimed) and steps its
// estimator, goal tracker and controller. Argument: the team size, robots
// evenly spread over the 20-robot team's ids (4 beside 20: the growth with
// N). Counters: the thread's CPU per stage [ms] (render, tags, collars,
// estimate, control), and what the step saw.
#include <benchmark/benchmark.h>

#include <cmath>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "corral/base/check.h"
#include "corral/base/cpu_time.h"
#include "corral/pipeline/robot_pipeline.h"
#include "corral/pipeline/sim_camera.h"
#include "corral/scene/scenario.h"
#include "corral/scene/team.h"
#include "ratio_reporter.h"

namespace corral {
namespace {

constexpr int kSteps = 24;      // one run [steps]
constexpr int kWarmup = 8;      // untimed steps that fill the estimator's window
constexpr double kRate = 20.0;  // the scenario's control rate [Hz]
const char* const kScenario = CORRAL_SOURCE_DIR "/examples/scenarios/team-20-octagon.yaml";

// The scenario's team reduced to n robots spread over its ids.
Team TeamOf(int n) {
  std::vector<TeamDocument> docs = LoadTeams(kScenario);
  CORRAL_CHECK(!docs.empty() && docs[0].team, "team-20-octagon.yaml: no team");
  Team team = *docs[0].team;
  const int all = static_cast<int>(team.robots.size());
  Team out = team;
  out.robots.clear();
  out.scene.robots.clear();
  for (int k = 0; k < n; ++k) {
    const int index = k * all / n;
    out.robots.push_back(team.robots[index]);
    out.scene.robots.push_back(team.scene.robots[index]);
  }
  return out;
}

// The world at step k: the ring carried along +x.
struct Instant {
  Nanoseconds stamp{0};
  Pose2 object;
  std::map<int, Pose2> robots;
};

Instant At(const Team& team, int k) {
  const double t = k / kRate;
  const Vec2 shift(0.1 * t, 0.0);
  Instant i;
  i.stamp = FromSeconds(1.0 + t);
  i.object = Pose2(shift, 0.0);
  const int n = static_cast<int>(team.robots.size());
  for (int r = 0; r < n; ++r) {
    const double a = 2 * M_PI * r / n;
    i.robots[team.robots[r].id] = Pose2(shift + 1.7 * Vec2(std::cos(a), std::sin(a)), a + M_PI / 2);
  }
  return i;
}

struct Robot {
  std::optional<SimCamera> camera;
  std::optional<RobotPipeline> pipeline;
};

Robot MakeRobot(const Team& team, const Scenario& scenario, int id) {
  std::string error;
  Robot r;
  r.camera = SimCamera::Create(team, id, 320, 240, SimCameraOptions(team), &error);
  CORRAL_CHECK(r.camera, error.c_str());
  RobotPipelineOptions o;
  o.id = id;
  o.team = team;
  o.camera = r.camera->camera();
  o.mounts[id] = r.camera->robot_from_camera();
  o.controller = scenario.controller;
  o.controller.control_period = 1 / kRate;
  o.commanded_motion = true;
  r.pipeline = RobotPipeline::Create(o, &error);
  CORRAL_CHECK(r.pipeline, error.c_str());
  return r;
}

// Every robot's frame of every step, as its own eyes see it.
std::vector<std::map<int, FrameDetections>> TeamFrames(const Team& team, const Scenario& scenario) {
  std::vector<std::map<int, FrameDetections>> frames(kSteps);
  for (const RobotLook& look : team.robots) {
    Robot r = MakeRobot(team, scenario, look.id);
    cv::Mat image;
    std::string error;
    for (int k = 0; k < kSteps; ++k) {
      const Instant i = At(team, k);
      CORRAL_CHECK(r.camera->Render(i.stamp, i.object, i.robots, &image, &error), error.c_str());
      CORRAL_CHECK(r.pipeline->See(image, i.stamp, &frames[k][look.id], &error), error.c_str());
    }
  }
  return frames;
}

void BM_NodeStep(benchmark::State& state) {
  const Team team = TeamOf(static_cast<int>(state.range(0)));
  const std::vector<ScenarioDocument> scenarios = LoadScenarios(kScenario);
  CORRAL_CHECK(!scenarios.empty() && scenarios[0].scenario, "team-20-octagon.yaml: no scenario");
  const Scenario& scenario = *scenarios[0].scenario;
  const std::vector<std::map<int, FrameDetections>> frames = TeamFrames(team, scenario);
  const int self = team.robots.front().id;

  double render = 0, tags = 0, collars = 0, estimate = 0, control = 0;
  double bearings = 0, neighbours = 0, shared = 0, searched = 0, outliers = 0, steps = 0;
  std::optional<Robot> robot;
  cv::Mat image;
  std::string error;
  auto run_step = [&](int k, bool record) {
    const Instant i = At(team, k);
    const double t0 = ThreadCpuSeconds();
    CORRAL_CHECK(robot->camera->Render(i.stamp, i.object, i.robots, &image, &error), error.c_str());
    const double t1 = ThreadCpuSeconds();
    FrameDetections own;
    Eyes::SeeTimes see;
    CORRAL_CHECK(robot->pipeline->See(image, i.stamp, &own, &error, &see), error.c_str());
    const double t2 = ThreadCpuSeconds();
    if (k > 0) {
      for (const auto& [id, f] : frames[k - 1]) {
        if (id != self) robot->pipeline->Receive(f);
      }
    }
    const RobotStep step = robot->pipeline->Step(i.stamp, own);
    const double t3 = ThreadCpuSeconds();
    if (!record) return;
    // CPU per stage; See's and Step's split between their stages by the
    // stages' own (wall) times.
    render += t1 - t0;
    const double see_ms = see.tags_ms + see.collars_ms, see_cpu = t2 - t1;
    tags += see_ms > 0 ? see_cpu * see.tags_ms / see_ms : 0;
    collars += see_ms > 0 ? see_cpu * see.collars_ms / see_ms : 0;
    const double step_ms = step.times.estimate_ms + step.times.control_ms, step_cpu = t3 - t2;
    estimate += step_ms > 0 ? step_cpu * step.times.estimate_ms / step_ms : 0;
    control += step_ms > 0 ? step_cpu * step.times.control_ms / step_ms : 0;
    bearings += step.estimate.summary.used_bearings;
    neighbours += static_cast<double>(step.estimate.neighbours.size());
    shared += step.shared_frames;
    searched += step.estimate.summary.searched;
    outliers += step.estimate.summary.rejected_outliers;
    ++steps;
  };
  int k = kSteps;
  for (auto _ : state) {
    if (k == kSteps) {
      // A new run: the window fills untimed.
      state.PauseTiming();
      robot = MakeRobot(team, scenario, self);
      for (k = 0; k < kWarmup; ++k) run_step(k, false);
      state.ResumeTiming();
    }
    run_step(k++, true);
  }
  if (steps > 0) {
    state.counters["render_ms"] = 1e3 * render / steps;
    state.counters["tags_ms"] = 1e3 * tags / steps;
    state.counters["collars_ms"] = 1e3 * collars / steps;
    state.counters["estimate_ms"] = 1e3 * estimate / steps;
    state.counters["control_ms"] = 1e3 * control / steps;
    state.counters["bearings"] = bearings / steps;
    state.counters["neighbours"] = neighbours / steps;
    state.counters["shared"] = shared / steps;
    state.counters["searched"] = searched / steps;
    state.counters["outliers"] = outliers / steps;
  }
}
BENCHMARK(BM_NodeStep)
    ->Arg(4)
    ->Arg(20)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3 * (kSteps - kWarmup));

}  // namespace
}  // namespace corral

// The step at 20 robots over the step at 4.
int main(int argc, char** argv) {
  return corral::RunWithRatios(argc, argv, [](const std::vector<std::string>& /*measured*/) {
    std::vector<std::pair<std::string, std::string>> pairs;
    for (const char* twenty : {"BM_NodeStep/20/0", "BM_NodeStep/20/1"}) {
      pairs.push_back({std::string(twenty) + "/iterations:48", "BM_NodeStep/4/0/iterations:48"});
    }
    return pairs;
  });
}
