// Multi-eyed stereo (TeamEstimator: Ceres, robust loss, gating, covariance)
// beside its peer baseline, linear triangulation, on the same noisy bearings
// (0.004 rad): four robots around a square object, about 40 bearings per
// update. Each benchmark also reports its errors over the same scenes (median
// and 95th percentile of the object's position [cm] and orientation [deg], and
// of the neighbours' positions [cm]), so the comparison is a ratio of time and
// of accuracy measured in one run, and the binary ends with each estimator
// benchmark's time over the baseline's on the same scenes. Argument: the
// motion model (0 ageing, 1 constant velocity). The Moving scenes drive every
// robot and the object at 0.2 m/s turning at 0.3 rad/s, each neighbour's
// frame 0.1-0.19 s older than robot 1's (one frame each).
//
// At team scale (BM_TeamEstimatorUpdate/N beside BM_TeamLinearTriangulation/N,
// N = 4, 8, 20): team-20-octagon's geometry, N circular robots in a ring
// 1.6-1.75 m round a 1.5 m octagon with a tag on each face, the collars the
// object hides not seen; the team carries the object at 0.1 m/s, and one
// estimator lives through a run of control steps at 20 Hz as in the node:
// each step brings robot 1's own frame and every neighbour's frame of the
// step before (one step late), over the 0.3 s window. BM_TeamEstimatorUpdate
// runs the default estimator (the seed search every update),
// BM_TeamEstimatorUpdateWarm the warm path (skip_search_when_warm_agrees).
// The binary keeps freed heap memory, as `corral` does (KeepFreedHeapMemory);
// BM_TeamEstimatorUpdateGlibcHeap is BM_TeamEstimatorUpdate with glibc's
// initial thresholds instead (128 KiB each, held fixed: glibc itself raises
// them as it frees large mapped blocks), its peer for what keeping saves.
#include <benchmark/benchmark.h>
#include <malloc.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "corral/base/heap.h"
#include "corral/estimation/estimator.h"
#include "corral/estimation/synthetic.h"
#include "corral/perception/mount.h"
#include "ratio_reporter.h"

namespace corral {
namespace {

constexpr Nanoseconds kNow = std::chrono::seconds(1);

// Our datasets' geometry: DownLookingMount(0.45, 0), collars at
// 0.185 m, a 0.2 m tall square of circumradius 0.3 m, one 0.12 m tag a face.
TeamModel Model() {
  TeamModel model;
  const Eigen::Isometry3d mount = DownLookingMount(0.45, 0);
  for (int id = 1; id <= 4; ++id) model.robots[id] = {mount, 0.185, Footprint::Point()};
  model.object_tags = PrismTagCorners(ConvexPolygon::Regular(4, 0.3), 0.2, {10, 11, 12, 13}, 0.12);
  return model;
}

struct Scene {
  TeamTruth truth;
  std::vector<FrameDetections> frames;
  int bearings = 0;
};

std::vector<Scene> MakeScenes(bool moving) {
  const TeamModel model = Model();
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<Scene> s(256);
  for (Scene& scene : s) {
    scene.truth.world_from_object = Pose2(0, 0, 6 * u(rng) - 3);
    std::map<int, double> age;
    for (int id = 1; id <= 4; ++id) {
      const double a = M_PI / 2 * (id - 1) + 0.4 * (u(rng) - 0.5), r = 0.6 + 0.6 * u(rng);
      scene.truth.world_from_robot[id] = Pose2(r * std::cos(a), r * std::sin(a), 6 * u(rng) - 3);
    }
    if (moving) {
      auto velocity = [&] {
        const double heading = 2 * M_PI * u(rng);
        return Eigen::Vector3d(0.2 * std::cos(heading), 0.2 * std::sin(heading),
                               u(rng) < 0.5 ? 0.3 : -0.3);
      };
      for (int id = 1; id <= 4; ++id) {
        scene.truth.robot_velocity[id] = velocity();
        age[id] = id == 1 ? 0.0 : 0.1 + 0.09 * u(rng);
      }
      scene.truth.object_velocity = velocity();
    }
    scene.frames = SimulateDetections(model, scene.truth, kNow, age, {}, &rng);
    for (const auto& f : scene.frames) {
      for (const auto& d : f.detections) scene.bearings += static_cast<int>(d.bearings.size());
    }
  }
  return s;
}

const std::vector<Scene>& Scenes(bool moving) {
  static const std::vector<Scene> still = MakeScenes(false), driving = MakeScenes(true);
  return moving ? driving : still;
}

EstimatorOptions Options(int64_t motion) {
  EstimatorOptions o;
  o.motion = motion == 1 ? MotionModel::kConstantVelocity : MotionModel::kAgeing;
  o.object_speed_sigma = 0.2;  // the Moving scenes' speed
  return o;
}

double Quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[static_cast<size_t>(q * (v.size() - 1))];
}

// The median and 95th percentile of the object's position [cm] and
// orientation [deg] errors and of the neighbours' positions [cm].
void ReportErrors(benchmark::State& state, const std::vector<double>& object_cm,
                  const std::vector<double>& theta_deg, const std::vector<double>& robot_cm) {
  state.counters["obj_cm_med"] = Quantile(object_cm, 0.5);
  state.counters["obj_cm_p95"] = Quantile(object_cm, 0.95);
  state.counters["obj_deg_med"] = Quantile(theta_deg, 0.5);
  state.counters["obj_deg_p95"] = Quantile(theta_deg, 0.95);
  state.counters["robot_cm_med"] = Quantile(robot_cm, 0.5);
  state.counters["robot_cm_p95"] = Quantile(robot_cm, 0.95);
}

// Errors of robot 1's estimates against the truth over the scenes.
void ReportAccuracy(benchmark::State& state, const std::vector<Scene>& scenes,
                    const std::vector<TeamEstimate>& estimates) {
  std::vector<double> object_cm, theta_deg, robot_cm;
  double bearings = 0;
  for (size_t k = 0; k < estimates.size(); ++k) {
    const Scene& s = scenes[k];
    const Pose2 self_inv = s.truth.world_from_robot.at(1).Inverse();
    const Pose2 o = self_inv * *s.truth.world_from_object;
    object_cm.push_back(100 * (estimates[k].object->position - o.t).norm());
    theta_deg.push_back(180 / M_PI * std::abs(WrapAngle(estimates[k].object->theta - o.theta)));
    for (const NeighbourEstimate& n : estimates[k].neighbours) {
      robot_cm.push_back(100 * (n.estimate.robot.pose.t -
                                (self_inv * s.truth.world_from_robot.at(n.estimate.robot.id)).t)
                                   .norm());
    }
    bearings += s.bearings;
  }
  state.counters["bearings"] = bearings / estimates.size();
  ReportErrors(state, object_cm, theta_deg, robot_cm);
}

void EstimatorUpdate(benchmark::State& state, bool moving) {
  const TeamModel model = Model();
  const EstimatorOptions options = Options(state.range(0));
  const std::vector<Scene>& scenes = Scenes(moving);
  std::vector<TeamEstimate> estimates;
  for (const Scene& s : scenes)
    estimates.push_back(TeamEstimator(1, model, options).Update(kNow, s.frames));
  size_t k = 0;
  for (auto _ : state) {
    // A fresh estimator per update: the from-scratch path (no warm start).
    TeamEstimator estimator(1, model, options);
    benchmark::DoNotOptimize(estimator.Update(kNow, scenes[k++ % scenes.size()].frames));
  }
  ReportAccuracy(state, scenes, estimates);
}

void BM_EstimatorUpdate(benchmark::State& state) { EstimatorUpdate(state, false); }
BENCHMARK(BM_EstimatorUpdate)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

void BM_EstimatorUpdateMoving(benchmark::State& state) { EstimatorUpdate(state, true); }
BENCHMARK(BM_EstimatorUpdateMoving)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

void BM_EstimatorUpdateWithoutCovariance(benchmark::State& state) {
  const TeamModel model = Model();
  EstimatorOptions options = Options(state.range(0));
  options.compute_covariance = false;
  const std::vector<Scene>& scenes = Scenes(true);
  size_t k = 0;
  for (auto _ : state) {
    TeamEstimator estimator(1, model, options);
    benchmark::DoNotOptimize(estimator.Update(kNow, scenes[k++ % scenes.size()].frames));
  }
}
BENCHMARK(BM_EstimatorUpdateWithoutCovariance)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

// Team scale: the node's control period [s] and the run's length [steps];
// errors and times are over the steps after the window has filled.
constexpr double kTeamStep = 0.05;
constexpr int kTeamSteps = 64;
constexpr int kTeamWarmup = 8;

TeamModel RingModel(int n) {
  TeamModel model;
  const Eigen::Isometry3d mount = DownLookingMount(0.45, 0);
  for (int id = 1; id <= n; ++id) model.robots[id] = {mount, 0.185, Footprint::Circle(0.1)};
  std::vector<int> tags(8);
  for (int f = 0; f < 8; ++f) tags[f] = f;
  model.object_tags = PrismTagCorners(ConvexPolygon::Regular(8, 1.5, 0.2), 0.2, tags, 0.2 / 1.4);
  return model;
}

struct TeamRun {
  TeamModel model;
  std::vector<TeamTruth> truth;                      // per step
  std::vector<std::vector<FrameDetections>> frames;  // what joins the estimator per step
  std::vector<std::vector<FrameDetections>> window;  // the frames of the last 0.3 s
  double bearings = 0;                               // in the window, per step
};

Nanoseconds TeamStamp(int step) { return kNow + FromSeconds(kTeamStep * step); }

TeamRun MakeTeamRun(int n) {
  TeamRun run;
  run.model = RingModel(n);
  std::mt19937_64 rng(static_cast<uint64_t>(n));
  std::uniform_real_distribution<double> u(0, 1);
  const Eigen::Vector2d carry(0.1, 0.0);  // world velocity of the team [m/s]
  TeamTruth start;
  start.world_from_object = Pose2(0, 0, 0.05 * (u(rng) - 0.5));
  start.object_footprint = ConvexPolygon::Regular(8, 1.5, 0.2);
  start.object_height = 0.2;
  auto body = [&](double theta, double jitter, double turn) {
    const Vec2 v =
        Rotate(Vec2(carry + jitter * Eigen::Vector2d(u(rng) - 0.5, u(rng) - 0.5)), -theta);
    return Eigen::Vector3d(v.x(), v.y(), turn * (u(rng) - 0.5));
  };
  start.object_velocity = body(start.world_from_object->theta, 0.0, 0.02);
  for (int id = 1; id <= n; ++id) {
    const double a = 2 * M_PI * (id - 1) / n + 0.3 / n * (u(rng) - 0.5);
    const double r = 1.6 + 0.15 * u(rng);
    const double theta = 6 * u(rng) - 3;
    start.world_from_robot[id] = Pose2(r * std::cos(a), r * std::sin(a), theta);
    start.robot_velocity[id] = body(theta, 0.05, 0.2);
  }
  std::map<int, double> late;
  for (int id = 2; id <= n; ++id) late[id] = kTeamStep;
  SyntheticNoise noise;
  noise.max_range = 5.0;  // the collar detector's
  std::vector<FrameDetections> all;
  for (int k = 0; k < kTeamSteps; ++k) {
    run.truth.push_back(Moved(start, kTeamStep * k));
    std::vector<FrameDetections> step;
    for (FrameDetections& f :
         SimulateDetections(run.model, run.truth.back(), TeamStamp(k), late, noise, &rng)) {
      // A neighbour's frame of the first step arrives only with the second.
      if (f.observer == 1 || k > 0) step.push_back(std::move(f));
    }
    all.insert(all.end(), step.begin(), step.end());
    std::vector<FrameDetections> window;
    for (const FrameDetections& f : all) {
      if (f.stamp >= TeamStamp(k) - EstimatorOptions().window) window.push_back(f);
    }
    if (k >= kTeamWarmup) {
      for (const FrameDetections& f : window) {
        for (const Detection& d : f.detections) run.bearings += d.bearings.size();
      }
    }
    run.frames.push_back(std::move(step));
    run.window.push_back(std::move(window));
  }
  run.bearings /= kTeamSteps - kTeamWarmup;
  return run;
}

const TeamRun& TeamRunOf(int n) {
  static std::map<int, TeamRun> runs;
  auto it = runs.find(n);
  if (it == runs.end()) it = runs.emplace(n, MakeTeamRun(n)).first;
  return it->second;
}

// Robot 1's errors over the run's steps after the warm-up: the object, every
// neighbour, and its two ring neighbours (ids 2 and n).
void ReportTeamAccuracy(benchmark::State& state, const TeamRun& run,
                        const std::vector<TeamEstimate>& estimates) {
  std::vector<double> object_cm, theta_deg, robot_cm, ring_cm;
  double estimated = 0, iterations = 0, searched = 0;
  const int n = static_cast<int>(run.model.robots.size());
  for (int k = kTeamWarmup; k < kTeamSteps; ++k) {
    const TeamTruth& truth = run.truth[k];
    const Pose2 self_inv = truth.world_from_robot.at(1).Inverse();
    const TeamEstimate& e = estimates[k];
    if (e.object) {
      const Pose2 o = self_inv * *truth.world_from_object;
      object_cm.push_back(100 * (e.object->position - o.t).norm());
      theta_deg.push_back(180 / M_PI * std::abs(WrapAngle(e.object->theta - o.theta)));
    } else {
      object_cm.push_back(1e3);
      theta_deg.push_back(180);
    }
    for (const NeighbourEstimate& nb : e.neighbours) {
      const int id = nb.estimate.robot.id;
      const double cm =
          100 * (nb.estimate.robot.pose.t - (self_inv * truth.world_from_robot.at(id)).t).norm();
      robot_cm.push_back(cm);
      if (id == 2 || id == n) ring_cm.push_back(cm);
    }
    estimated += e.neighbours.size();
    iterations += e.summary.iterations;
    searched += e.summary.searched;
  }
  const int steps = kTeamSteps - kTeamWarmup;
  state.counters["bearings"] = run.bearings;
  state.counters["neighbours"] = estimated / steps;
  state.counters["iterations"] = iterations / steps;
  state.counters["searched"] = searched / steps;
  ReportErrors(state, object_cm, theta_deg, robot_cm);
  state.counters["ring_cm_med"] = Quantile(ring_cm, 0.5);
  state.counters["ring_cm_p95"] = Quantile(ring_cm, 0.95);
}

// Robot 1's estimator through the run, as the node feeds it.
std::vector<TeamEstimate> RunTeam(const TeamRun& run, const EstimatorOptions& options) {
  TeamEstimator estimator(1, run.model, options);
  std::vector<TeamEstimate> estimates;
  for (int k = 0; k < kTeamSteps; ++k)
    estimates.push_back(estimator.Update(TeamStamp(k), run.frames[k]));
  return estimates;
}

// The default estimator (the search every update), or the warm path a team
// may opt into (skip_search_when_warm_agrees).
EstimatorOptions TeamOptions(bool warm) {
  EstimatorOptions o;
  o.object_speed_sigma = 0.2;
  o.skip_search_when_warm_agrees = warm;
  return o;
}

void TeamEstimatorUpdate(benchmark::State& state, bool warm) {
  const TeamRun& run = TeamRunOf(static_cast<int>(state.range(0)));
  const EstimatorOptions options = TeamOptions(warm);
  const std::vector<TeamEstimate> estimates = RunTeam(run, options);
  std::optional<TeamEstimator> estimator;
  int k = kTeamSteps;
  for (auto _ : state) {
    if (k == kTeamSteps) {
      // A new run: the window fills untimed.
      state.PauseTiming();
      estimator.emplace(1, run.model, options);
      for (k = 0; k < kTeamWarmup; ++k) estimator->Update(TeamStamp(k), run.frames[k]);
      state.ResumeTiming();
    }
    benchmark::DoNotOptimize(estimator->Update(TeamStamp(k), run.frames[k]));
    ++k;
  }
  ReportTeamAccuracy(state, run, estimates);
}

void BM_TeamEstimatorUpdate(benchmark::State& state) { TeamEstimatorUpdate(state, false); }
BENCHMARK(BM_TeamEstimatorUpdate)->Arg(4)->Arg(8)->Arg(20)->Unit(benchmark::kMillisecond);

void BM_TeamEstimatorUpdateGlibcHeap(benchmark::State& state) {
  mallopt(M_MMAP_THRESHOLD, 128 << 10);
  mallopt(M_TRIM_THRESHOLD, 128 << 10);
  TeamEstimatorUpdate(state, false);
  KeepFreedHeapMemory();
}
BENCHMARK(BM_TeamEstimatorUpdateGlibcHeap)->Arg(4)->Arg(8)->Arg(20)->Unit(benchmark::kMillisecond);

void BM_TeamEstimatorUpdateWarm(benchmark::State& state) { TeamEstimatorUpdate(state, true); }
BENCHMARK(BM_TeamEstimatorUpdateWarm)->Arg(4)->Arg(8)->Arg(20)->Unit(benchmark::kMillisecond);

void BM_TeamLinearTriangulation(benchmark::State& state) {
  const TeamRun& run = TeamRunOf(static_cast<int>(state.range(0)));
  std::vector<TeamEstimate> estimates;
  for (int k = 0; k < kTeamSteps; ++k) {
    estimates.push_back(LinearTriangulation(1, run.model, run.window[k], TeamStamp(k)));
  }
  int k = kTeamWarmup;
  for (auto _ : state) {
    benchmark::DoNotOptimize(LinearTriangulation(1, run.model, run.window[k], TeamStamp(k)));
    k = k + 1 == kTeamSteps ? kTeamWarmup : k + 1;
  }
  ReportTeamAccuracy(state, run, estimates);
}
BENCHMARK(BM_TeamLinearTriangulation)->Arg(4)->Arg(8)->Arg(20)->Unit(benchmark::kMillisecond);

void LinearTriangulationOn(benchmark::State& state, bool moving) {
  const TeamModel model = Model();
  const std::vector<Scene>& scenes = Scenes(moving);
  std::vector<TeamEstimate> estimates;
  for (const Scene& s : scenes) estimates.push_back(LinearTriangulation(1, model, s.frames, kNow));
  size_t k = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        LinearTriangulation(1, model, scenes[k++ % scenes.size()].frames, kNow));
  }
  ReportAccuracy(state, scenes, estimates);
}

void BM_LinearTriangulation(benchmark::State& state) { LinearTriangulationOn(state, false); }
BENCHMARK(BM_LinearTriangulation)->Unit(benchmark::kMicrosecond);

void BM_LinearTriangulationMoving(benchmark::State& state) { LinearTriangulationOn(state, true); }
BENCHMARK(BM_LinearTriangulationMoving)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace corral

// Ratios of each estimator benchmark over the baseline on the same scenes.
int main(int argc, char** argv) {
  return corral::RunWithRatios(argc, argv, [](const std::vector<std::string>& measured) {
    std::vector<std::pair<std::string, std::string>> pairs;
    for (const std::string& name : measured) {
      if (name.rfind("BM_TeamEstimatorUpdateGlibcHeap", 0) == 0) {
        pairs.push_back({"BM_TeamEstimatorUpdate/" + name.substr(name.find('/') + 1), name});
      } else if (name.rfind("BM_TeamEstimatorUpdate", 0) == 0) {
        pairs.push_back({name, "BM_TeamLinearTriangulation/" + name.substr(name.find('/') + 1)});
      }
      if (name.rfind("BM_Estimator", 0) != 0) continue;
      const bool moving = name.find("Moving") != std::string::npos ||
                          name.find("WithoutCovariance") != std::string::npos;
      pairs.push_back({name, moving ? "BM_LinearTriangulationMoving" : "BM_LinearTriangulation"});
    }
    return pairs;
  });
}
