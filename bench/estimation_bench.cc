// Multi-eyed stereo (TeamEstimator: Ceres, robust loss, gating, covariance)
// beside its peer baseline, linear triangulation, on the same noisy bearings
// (0.004 rad): four robots around a square object, about 40 bearings per
// update. Each benchmark also reports its errors over the same scenes (median
// and 95th percentile of the object's position [cm] and orientation [deg], and
// of the neighbours' positions [cm]), so the comparison is a ratio of time and
// of accuracy measured in one run.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "corral/estimation/estimator.h"
#include "corral/estimation/synthetic.h"

namespace corral {
namespace {

constexpr Nanoseconds kNow = std::chrono::seconds(1);

// Our datasets' geometry: calib's DownLookingMount(0.45, 0), collars at
// 0.185 m, a 0.2 m tall square of circumradius 0.3 m, one 0.12 m tag a face.
TeamModel Model() {
  TeamModel model;
  Eigen::Isometry3d mount = Eigen::Isometry3d::Identity();
  mount.linear() = Eigen::Vector3d(1, -1, -1).asDiagonal();
  mount.translation() = Eigen::Vector3d(0, 0, 0.45);
  for (int id = 1; id <= 4; ++id) model.robots[id] = {mount, 0.185, Footprint::Point()};
  model.object_tags = PrismTagCorners(ConvexPolygon::Regular(4, 0.3), 0.2, {10, 11, 12, 13}, 0.12);
  return model;
}

struct Scene {
  TeamTruth truth;
  std::vector<FrameDetections> frames;
  int bearings = 0;
};

const std::vector<Scene>& Scenes() {
  static const std::vector<Scene> scenes = [] {
    const TeamModel model = Model();
    std::mt19937_64 rng(1);
    std::uniform_real_distribution<double> u(0, 1);
    std::vector<Scene> s(256);
    for (Scene& scene : s) {
      scene.truth.world_from_object = Pose2(0, 0, 6 * u(rng) - 3);
      for (int id = 1; id <= 4; ++id) {
        const double a = M_PI / 2 * (id - 1) + 0.4 * (u(rng) - 0.5), r = 0.6 + 0.6 * u(rng);
        scene.truth.world_from_robot[id] = Pose2(r * std::cos(a), r * std::sin(a), 6 * u(rng) - 3);
      }
      scene.frames = SimulateDetections(model, scene.truth, kNow, {}, &rng);
      for (const auto& f : scene.frames) {
        for (const auto& d : f.detections) scene.bearings += static_cast<int>(d.bearings.size());
      }
    }
    return s;
  }();
  return scenes;
}

double Quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[static_cast<size_t>(q * (v.size() - 1))];
}

// Errors of robot 1's estimates against the truth over the scenes.
void ReportAccuracy(benchmark::State& state, const std::vector<TeamEstimate>& estimates) {
  std::vector<double> object_cm, theta_deg, robot_cm;
  double bearings = 0;
  for (size_t k = 0; k < estimates.size(); ++k) {
    const Scene& s = Scenes()[k];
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

void BM_EstimatorUpdate(benchmark::State& state) {
  const TeamModel model = Model();
  std::vector<TeamEstimate> estimates;
  for (const Scene& s : Scenes())
    estimates.push_back(TeamEstimator(1, model).Update(kNow, s.frames));
  size_t k = 0;
  for (auto _ : state) {
    // A fresh estimator per update: the from-scratch path (no warm start).
    TeamEstimator estimator(1, model);
    benchmark::DoNotOptimize(estimator.Update(kNow, Scenes()[k++ % Scenes().size()].frames));
  }
  ReportAccuracy(state, estimates);
}
BENCHMARK(BM_EstimatorUpdate)->Unit(benchmark::kMicrosecond);

void BM_EstimatorUpdateWithoutCovariance(benchmark::State& state) {
  const TeamModel model = Model();
  EstimatorOptions options;
  options.compute_covariance = false;
  size_t k = 0;
  for (auto _ : state) {
    TeamEstimator estimator(1, model, options);
    benchmark::DoNotOptimize(estimator.Update(kNow, Scenes()[k++ % Scenes().size()].frames));
  }
}
BENCHMARK(BM_EstimatorUpdateWithoutCovariance)->Unit(benchmark::kMicrosecond);

void BM_LinearTriangulation(benchmark::State& state) {
  const TeamModel model = Model();
  std::vector<TeamEstimate> estimates;
  for (const Scene& s : Scenes())
    estimates.push_back(LinearTriangulation(1, model, s.frames, kNow));
  size_t k = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        LinearTriangulation(1, model, Scenes()[k++ % Scenes().size()].frames, kNow));
  }
  ReportAccuracy(state, estimates);
}
BENCHMARK(BM_LinearTriangulation)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace corral

BENCHMARK_MAIN();
