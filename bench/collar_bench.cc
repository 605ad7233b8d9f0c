// Benchmarks of the colour-collar detector on one core: a 1024 x 768
// omnidirectional frame of five robots' collars, a goal disc and a tagged
// triangle (BM_CollarDetect), beside the peer baseline: cv::cvtColor to HSV,
// then cv::inRange and cv::connectedComponentsWithStats per colour (the five
// collars and the goal, a hue range through 0 as two inRange calls) on the
// same image (BM_InRangeComponentsBaseline), which finds blobs but neither
// rejects look-alikes nor gives bearings or ranges. Ratio = our time / the
// baseline's, both from one run.
#include <benchmark/benchmark.h>

#include <cmath>
#include <iterator>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "corral/perception/collar_detector.h"
#include "corral/perception/mount.h"
#include "corral/sim/renderer.h"
#include "ratio_reporter.h"

namespace corral {
namespace {

constexpr int kWidth = 1024, kHeight = 768;
const Rgb kCollars[5] = {
    {220, 40, 40}, {40, 90, 220}, {230, 180, 30}, {40, 170, 80}, {170, 60, 200}};
const Rgb kGoal{40, 170, 60};

// The test camera, as corral render's.
Camera OmniCamera() { return DownLookingOmniCamera(kWidth, kHeight); }

// Robot 1 observes robots 2..6 (five colours) around a triangle.
RenderWorld BenchWorld() {
  RenderWorld world;
  RenderObject object;
  object.polygon = ConvexPolygon::Regular(3, 0.25);
  object.tag_ids = {0, 1, 2};
  world.object = object;
  for (int i = 0; i < 6; ++i) {
    RenderRobot r;
    r.id = i + 1;
    const double a = 2 * std::numbers::pi / 6 * i + 0.2, d = i == 0 ? 0.7 : 0.7 + 0.45 * i;
    r.world_from_robot = Pose2(d * std::cos(a), d * std::sin(a), a);
    r.footprint = Footprint::Circle(0.09);
    r.collar = i == 0 ? Rgb{128, 128, 128} : kCollars[i - 1];
    r.robot_from_camera = DownLookingMount(0.45, 0);
    world.robots.push_back(r);
  }
  world.goal = RenderGoal{Vec2(-1.5, 1.0), 0.15, kGoal};
  return world;
}

cv::Mat BenchImage() {
  RenderOptions options;
  options.noise_sigma = 2;
  options.blur_sigma = 0.7;
  const Renderer renderer(MakeRenderCamera(OmniCamera()), options);
  return renderer.RenderRobotView(BenchWorld(), 1, 3).image;
}

void BM_CollarDetect(benchmark::State& state) {
  cv::setNumThreads(1);
  const cv::Mat image = BenchImage();
  std::vector<CollarSpec> specs;
  for (int i = 0; i < 5; ++i) {
    CollarSpec s;
    s.robot_id = i + 2;
    s.rgb = RgbColour{kCollars[i].r, kCollars[i].g, kCollars[i].b};
    specs.push_back(s);
  }
  GoalSpec goal;
  goal.rgb = RgbColour{kGoal.r, kGoal.g, kGoal.b};
  std::string error;
  auto detector =
      CollarDetector::Create(OmniCamera(), DownLookingMount(0.45, 0), specs, goal, {}, &error);
  if (!detector) {
    state.SkipWithError(error.c_str());
    return;
  }
  std::vector<Detection> detections;
  for (auto _ : state) {
    detector->Detect(image, &detections, &error);
    benchmark::DoNotOptimize(detections.data());
  }
  state.counters["detections"] = static_cast<double>(detections.size());
}
BENCHMARK(BM_CollarDetect)->Unit(benchmark::kMillisecond);

void BM_InRangeComponentsBaseline(benchmark::State& state) {
  cv::setNumThreads(1);
  const cv::Mat image = BenchImage();
  // OpenCV's 8-bit HSV: H in [0, 180), S and V in [0, 255]; the detector's
  // defaults: +-6 (12 deg) hue, S >= 0.75 of the reference's, V >= 15.
  struct Range {
    int h_lo, h_hi;  // h_lo > h_hi: through 0
    double s_min;
  };
  std::vector<Range> ranges;
  std::vector<Rgb> colours(std::begin(kCollars), std::end(kCollars));
  colours.push_back(kGoal);
  for (const Rgb& c : colours) {
    cv::Mat px(1, 1, CV_8UC3, cv::Scalar(c.b, c.g, c.r)), hsv;
    cv::cvtColor(px, hsv, cv::COLOR_BGR2HSV);
    const cv::Vec3b h = hsv.at<cv::Vec3b>(0, 0);
    ranges.push_back({(h[0] + 174) % 180, (h[0] + 6) % 180, 0.75 * h[1]});
  }
  cv::Mat hsv, mask, upper, labels, stats, centroids;
  int blobs = 0;
  for (auto _ : state) {
    cv::cvtColor(image, hsv, cv::COLOR_BGR2HSV);
    blobs = 0;
    for (const Range& r : ranges) {
      if (r.h_lo <= r.h_hi) {
        cv::inRange(hsv, cv::Scalar(r.h_lo, r.s_min, 15), cv::Scalar(r.h_hi, 255, 255), mask);
      } else {
        cv::inRange(hsv, cv::Scalar(0, r.s_min, 15), cv::Scalar(r.h_hi, 255, 255), mask);
        cv::inRange(hsv, cv::Scalar(r.h_lo, r.s_min, 15), cv::Scalar(179, 255, 255), upper);
        cv::bitwise_or(mask, upper, mask);
      }
      blobs += cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8, CV_32S) - 1;
    }
    benchmark::DoNotOptimize(blobs);
  }
  state.counters["blobs"] = blobs;
}
BENCHMARK(BM_InRangeComponentsBaseline)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace corral

int main(int argc, char** argv) {
  return corral::RunWithRatios(argc, argv, [](const std::vector<std::string>&) {
    return std::vector<std::pair<std::string, std::string>>{
        {"BM_CollarDetect", "BM_InRangeComponentsBaseline"}};
  });
}
