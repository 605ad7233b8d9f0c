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
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <string>
#include <utility>
#include <vector>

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
  state.counters["obj_cm_med"] = Quantile(object_cm, 0.5);
  state.counters["obj_cm_p95"] = Quantile(object_cm, 0.95);
  state.counters["obj_deg_med"] = Quantile(theta_deg, 0.5);
  state.counters["obj_deg_p95"] = Quantile(theta_deg, 0.95);
  state.counters["robot_cm_med"] = Quantile(robot_cm, 0.5);
  state.counters["robot_cm_p95"] = Quantile(robot_cm, 0.95);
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
      if (name.rfind("BM_Estimator", 0) != 0) continue;
      const bool moving = name.find("Moving") != std::string::npos ||
                          name.find("WithoutCovariance") != std::string::npos;
      pairs.push_back({name, moving ? "BM_LinearTriangulationMoving" : "BM_LinearTriangulation"});
    }
    return pairs;
  });
}
