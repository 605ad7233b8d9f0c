// Camera models per point: BM_Project/<model>, BM_Unproject/<model>, beside
// cv::omnidir::projectPoints and cv::omnidir::undistortPoints on the same
// points (the peer baseline; compare the items_per_second of one run).
#include <benchmark/benchmark.h>

#include <opencv2/ccalib/omnidir.hpp>
#include <random>
#include <vector>

#include "corral/perception/camera_model.h"

namespace corral {
namespace {

constexpr int kPoints = 1024;

UnifiedCamera<double>::Params Catadioptric() {
  UnifiedCamera<double>::Params p;  // omnidir-catadioptric-checkerboard/SOURCE.md fixture
  p << 1.05343, 408.9113574019831, 410.4878218607378, 630.2804046001243, 431.9173219995887,
      -0.008287863437777166, 0.01177892568193207, 0.02282460697780795, -0.004184916118489851;
  return p;
}

DoubleSphereCamera<double>::Params Tumvi() {
  DoubleSphereCamera<double>::Params p;  // basalt-camera-calib/SOURCE.md, TUM-VI cam0
  p << -0.17213, 0.59312, 158.286, 158.274, 254.961, 256.889;
  return p;
}

PinholeRadtanCamera<double>::Params Euroc() {
  PinholeRadtanCamera<double>::Params p;
  p << 458.654, 457.296, 367.215, 248.375, -0.28340811, 0.07395907, 0.00019359, 1.76187114e-05;
  return p;
}

// Points in front of every model (within 60 degrees of the axis).
std::vector<Eigen::Vector3d> Points() {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Eigen::Vector3d> points;
  while (points.size() < kPoints) {
    const Eigen::Vector3d p(u(rng), u(rng), 1.0);
    if (p.head<2>().norm() < 1.7) points.push_back(2.0 * p);
  }
  return points;
}

template <typename Model>
void BM_Project(benchmark::State& state, typename Model::Params params) {
  const Model model(params);
  const auto points = Points();
  Eigen::Vector2d px;
  for (auto _ : state) {
    for (const auto& p : points) {
      benchmark::DoNotOptimize(model.Project(p, &px));
      benchmark::DoNotOptimize(px);
    }
  }
  state.SetItemsProcessed(state.iterations() * kPoints);
}

template <typename Model>
void BM_ProjectJacobians(benchmark::State& state, typename Model::Params params) {
  const Model model(params);
  const auto points = Points();
  Eigen::Vector2d px;
  Eigen::Matrix<double, 2, 3> d_px_d_p;
  Eigen::Matrix<double, 2, Model::kNumParams> d_px_d_params;
  for (auto _ : state) {
    for (const auto& p : points) {
      benchmark::DoNotOptimize(model.Project(p, &px, &d_px_d_p, &d_px_d_params));
      benchmark::DoNotOptimize(d_px_d_params);
    }
  }
  state.SetItemsProcessed(state.iterations() * kPoints);
}

template <typename Model>
void BM_Unproject(benchmark::State& state, typename Model::Params params) {
  const Model model(params);
  std::vector<Eigen::Vector2d> pixels;
  for (const auto& p : Points()) {
    Eigen::Vector2d px;
    if (model.Project(p, &px)) pixels.push_back(px);
  }
  Eigen::Vector3d b;
  for (auto _ : state) {
    for (const auto& px : pixels) {
      benchmark::DoNotOptimize(model.Unproject(px, &b));
      benchmark::DoNotOptimize(b);
    }
  }
  state.SetItemsProcessed(state.iterations() * pixels.size());
}

void BM_OpencvOmnidirProjectPoints(benchmark::State& state) {
  const auto q = Catadioptric();
  std::vector<cv::Vec3d> points;
  for (const auto& p : Points()) points.emplace_back(p[0], p[1], p[2]);
  const cv::Matx33d K(q[1], 0, q[3], 0, q[2], q[4], 0, 0, 1);
  const cv::Vec4d D(q[5], q[6], q[7], q[8]);
  std::vector<cv::Vec2d> pixels;
  for (auto _ : state) {
    cv::omnidir::projectPoints(points, pixels, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, q[0], D);
    benchmark::DoNotOptimize(pixels.data());
  }
  state.SetItemsProcessed(state.iterations() * kPoints);
}

void BM_OpencvOmnidirUndistortPoints(benchmark::State& state) {
  const auto q = Catadioptric();
  const UnifiedCamera<double> model(q);
  std::vector<cv::Vec2d> pixels;
  for (const auto& p : Points()) {
    Eigen::Vector2d px;
    if (model.Project(p, &px)) pixels.emplace_back(px[0], px[1]);
  }
  const cv::Matx33d K(q[1], 0, q[3], 0, q[2], q[4], 0, 0, 1);
  const cv::Vec4d D(q[5], q[6], q[7], q[8]);
  const cv::Mat xi = (cv::Mat_<double>(1, 1) << q[0]);
  std::vector<cv::Vec2d> out;
  for (auto _ : state) {
    cv::omnidir::undistortPoints(pixels, out, K, D, xi, cv::Matx33d::eye());
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations() * pixels.size());
}

}  // namespace

// BM_<name>/<model>, in the order of the output.
void Register() {
  using U = UnifiedCamera<double>;
  using D = DoubleSphereCamera<double>;
  using P = PinholeRadtanCamera<double>;
  benchmark::RegisterBenchmark("BM_Project/omni", BM_Project<U>, Catadioptric());
  benchmark::RegisterBenchmark("BM_Project/ds", BM_Project<D>, Tumvi());
  benchmark::RegisterBenchmark("BM_Project/pinhole", BM_Project<P>, Euroc());
  benchmark::RegisterBenchmark("BM_OpencvOmnidirProjectPoints", BM_OpencvOmnidirProjectPoints);
  benchmark::RegisterBenchmark("BM_ProjectJacobians/omni", BM_ProjectJacobians<U>, Catadioptric());
  benchmark::RegisterBenchmark("BM_ProjectJacobians/ds", BM_ProjectJacobians<D>, Tumvi());
  benchmark::RegisterBenchmark("BM_ProjectJacobians/pinhole", BM_ProjectJacobians<P>, Euroc());
  benchmark::RegisterBenchmark("BM_Unproject/omni", BM_Unproject<U>, Catadioptric());
  benchmark::RegisterBenchmark("BM_Unproject/ds", BM_Unproject<D>, Tumvi());
  benchmark::RegisterBenchmark("BM_Unproject/pinhole", BM_Unproject<P>, Euroc());
  benchmark::RegisterBenchmark("BM_OpencvOmnidirUndistortPoints", BM_OpencvOmnidirUndistortPoints);
}

}  // namespace corral

int main(int argc, char** argv) {
  corral::Register();
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
}
