// Benchmarks of the renderer on one core: a 1024 x 768 omnidirectional frame
// of a triangle with tags and four robots with 2 x 2 supersampling
// (BM_RenderFrame), the same frame with one ray per pixel
// (BM_RenderFrameNoSupersampling), and the peer baseline: the floor alone as
// one cv::remap of a top-down floor texture through a precomputed map
// (BM_RemapFloor), the least any per-pixel camera-model render can cost.
#include <benchmark/benchmark.h>

#include <cmath>
#include <numbers>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "corral/perception/mount.h"
#include "corral/sim/renderer.h"

namespace corral {
namespace {

constexpr int kWidth = 1024, kHeight = 768;

Camera OmniCamera() {
  UnifiedCamera<double>::Params p;
  p << 1.0, 380, 380, (kWidth - 1) / 2.0, (kHeight - 1) / 2.0, -0.02, 0.005, 0.0005, -0.0003;
  return {UnifiedCamera<double>(p), kWidth, kHeight};
}

RenderWorld BenchWorld() {
  RenderWorld world;
  RenderObject object;
  object.polygon = ConvexPolygon::Regular(3, 0.25);
  object.tag_ids = {0, 1, 2};
  world.object = object;
  for (int i = 0; i < 4; ++i) {
    const double a = std::numbers::pi / 2 * i + 0.3;
    RenderRobot r;
    r.id = i + 1;
    r.world_from_robot = Pose2(0.6 * std::cos(a), 0.6 * std::sin(a), a);
    r.footprint = i % 2 ? Footprint::Circle(0.08) : Footprint::Point();
    r.collar = {static_cast<uint8_t>(60 * i), 200, static_cast<uint8_t>(250 - 60 * i)};
    r.robot_from_camera = DownLookingMount(0.45, 0);
    world.robots.push_back(r);
  }
  world.goal = RenderGoal{Vec2(2, 0), 0.2};
  world.walls.push_back({Vec2(-3, 3), Vec2(3, 3), 0.5, 0.05, {170, 180, 190}});
  world.boxes.push_back({Pose2(-1.5, -1, 0.4), Vec2(0.3, 0.2), 0.25, {60, 110, 160}});
  return world;
}

void RenderBench(benchmark::State& state, int supersampling) {
  cv::setNumThreads(1);
  RenderOptions options;
  options.supersampling = supersampling;
  options.blur_sigma = 0.7;
  options.noise_sigma = 2;
  options.vignetting = 0.2;
  const Renderer renderer(MakeRenderCamera(OmniCamera()), options);
  const RenderWorld world = BenchWorld();
  uint64_t seed = 0;
  for (auto _ : state) {
    RenderedFrame frame = renderer.RenderRobotView(world, 1, ++seed);
    benchmark::DoNotOptimize(frame.image.data);
    state.counters["corners"] = static_cast<double>(frame.tag_corners.size());
    state.counters["collars"] = static_cast<double>(frame.collars.size());
  }
}

void BM_RenderFrame(benchmark::State& state) { RenderBench(state, 2); }
BENCHMARK(BM_RenderFrame)->Unit(benchmark::kMillisecond);

void BM_RenderFrameNoSupersampling(benchmark::State& state) { RenderBench(state, 1); }
BENCHMARK(BM_RenderFrameNoSupersampling)->Unit(benchmark::kMillisecond);

// A 12 m x 12 m checkerboard texture at 5 mm per texel, sampled bilinearly
// where each pixel's centre ray meets the floor.
void BM_RemapFloor(benchmark::State& state) {
  cv::setNumThreads(1);
  constexpr double kTexel = 0.005, kHalf = 6.0;
  const int n = static_cast<int>(2 * kHalf / kTexel);
  cv::Mat texture(n, n, CV_8UC3);
  for (int y = 0; y < n; ++y) {
    for (int x = 0; x < n; ++x) {
      const bool light = (x / 50 + y / 50) & 1;  // 0.25 m cells
      texture.at<cv::Vec3b>(y, x) = light ? cv::Vec3b(170, 180, 185) : cv::Vec3b(110, 115, 120);
    }
  }
  const Camera camera = OmniCamera();
  const Eigen::Isometry3d world_from_camera =
      Eigen::Isometry3d(Eigen::Translation3d(0.3, 0.2, 0)) * DownLookingMount(0.45, 0);
  cv::Mat map_x(kHeight, kWidth, CV_32F, cv::Scalar(-1)),
      map_y(kHeight, kWidth, CV_32F, cv::Scalar(-1));
  for (int y = 0; y < kHeight; ++y) {
    for (int x = 0; x < kWidth; ++x) {
      Eigen::Vector3d b;
      if (!camera.Unproject(Eigen::Vector2d(x, y), &b)) continue;
      const Eigen::Vector3d d = world_from_camera.linear() * b, o = world_from_camera.translation();
      if (!(d.z() < 0)) continue;
      const Eigen::Vector3d p = o - o.z() / d.z() * d;
      map_x.at<float>(y, x) = static_cast<float>((p.x() + kHalf) / kTexel);
      map_y.at<float>(y, x) = static_cast<float>((p.y() + kHalf) / kTexel);
    }
  }
  cv::Mat image;
  for (auto _ : state) {
    cv::remap(texture, image, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
    benchmark::DoNotOptimize(image.data);
  }
}
BENCHMARK(BM_RemapFloor)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace corral

BENCHMARK_MAIN();
