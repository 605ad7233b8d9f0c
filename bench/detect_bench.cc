// Benchmarks of one robot's frame detection on a rendered 1024 x 768
// omnidirectional frame (a square object with four tag36h11 tags, five
// collared robots): BM_DetectFrame runs the tag and collar detectors as
// `corral detect` does; BM_DetectTags the tag detector alone; beside them the
// peer baseline BM_LibraryOnViews runs the AprilTag library's own
// apriltag_detector_detect on the same rectified views (TagDetector::Rectify,
// made once outside the loop) with the same settings, the frame's
// min_white_black_diff too; BM_DetectFrameFixedLevel is BM_DetectFrame at
// the library's fixed level (relative_white_black_diff 0), and its ratio
// the frame's level's saving. BM_DetectFrameTracked is BM_DetectFrame with
// tracking on (as `corral replay` runs it), over and over on the frame: 9
// frames in 10 search windows around the last frame's tags and collars, the
// 10th every view and the whole collar mask; its peer BM_LibraryTracked runs the library on the
// same windows of the premade views (every view every 10th iteration); both
// run kTrackedFrames frames, so that each searches whole in one in 10. The ratios ours / library
// are printed after the table. Arguments: the thread count (ours spreads the views over them,
// view_threads; the library splits each view, its nthreads; OpenCV's too; 1 is the one-core figure)
// and the library's quad_decimate, the least of every view's (1, the default: each view's own from
// quad_resolution; 2, with refine_edges, the faster setting that loses
// small tags). BM_DetectTagsTracked and BM_DetectCollars (tracked too) are
// the tracked frame's two parts, the tags (ratio over BM_LibraryTracked: our tag
// path's own cost) and the collars (over BM_LibraryTracked too: what the
// collars add to the frame's ratio).
#include <apriltag/apriltag.h>
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <numbers>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "corral/perception/async_tag_detector.h"
#include "corral/perception/collar_detector.h"
#include "corral/perception/mount.h"
#include "corral/perception/tag_detector.h"
#include "corral/sim/renderer.h"
#include "ratio_reporter.h"

namespace corral {
namespace {

constexpr int kWidth = 1024, kHeight = 768;
constexpr double kMountHeight = 0.45;  // [m]
const Rgb kCollars[5] = {
    {220, 40, 40}, {40, 90, 220}, {230, 180, 30}, {40, 170, 80}, {170, 60, 200}};

// The test camera, as corral render's.
Camera OmniCamera() { return DownLookingOmniCamera(kWidth, kHeight); }

// Robot 1 at the origin observes the object (0.3 m square, tags 0..3 of
// 0.15 m) 1.1 m away and robots 2..6 at 0.9..2.5 m.
RenderWorld BenchWorld(const Pose2& world_from_object = Pose2(1.0, 0.45, 1.2)) {
  RenderWorld world;
  RenderObject object;
  object.polygon = ConvexPolygon::Regular(4, 0.15 * std::sqrt(2.0), std::numbers::pi / 4);
  object.height = 0.25;
  object.tag_ids = {0, 1, 2, 3};
  object.tag_size = 0.15;
  object.tag_margin = 0.03;
  object.world_from_object = world_from_object;  // by default two faces at about 45 deg
  world.object = object;
  for (int i = 0; i < 6; ++i) {
    RenderRobot r;
    r.id = i + 1;
    const double a = 2 * std::numbers::pi / 6 * i + 1.2, d = i == 0 ? 0 : 0.5 + 0.4 * i;
    r.world_from_robot = Pose2(d * std::cos(a), d * std::sin(a), a);
    r.footprint = Footprint::Circle(0.09);
    r.collar = i == 0 ? Rgb{128, 128, 128} : kCollars[i - 1];
    r.robot_from_camera = DownLookingMount(kMountHeight, 0);
    world.robots.push_back(r);
  }
  return world;
}

// The frame and the detectors, made once per (threads, decimate).
struct Fixture {
  cv::Mat image;
  std::optional<TagDetector> tags;
  std::optional<AprilTagLibrary> peer;       // the peer's detector: tags' settings and decode table
  std::optional<TagDetector> tracked;        // tracking on
  std::optional<TagDetector> fixed_level;    // relative_white_black_diff 0: the library's 5
  std::vector<TagDetector::Window> windows;  // what tracking searches on this frame
  std::optional<CollarDetector> collars;
  std::optional<CollarDetector> tracked_collars;  // tracking on
  std::optional<TagDetector::Rectified> rectified;
  int white_black_diff = 0;  // the frame's level (TagDetector::FrameStats), the library's too
  std::string error;         // why a part could not be made
};

Fixture& GetFixture(const benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  const int decimate = static_cast<int>(state.range(1));
  cv::setNumThreads(threads);
  static std::map<std::pair<int, int>, Fixture> fixtures;
  if (auto it = fixtures.find({threads, decimate}); it != fixtures.end()) return it->second;
  Fixture& f = fixtures[{threads, decimate}];
  RenderOptions render;
  render.noise_sigma = 2;
  render.blur_sigma = 0.7;
  const Renderer renderer(MakeRenderCamera(OmniCamera()), render);
  f.image = renderer.RenderRobotView(BenchWorld(), 1, 3).image;
  TagDetector::Options tag_options;
  tag_options.view_threads = threads;
  tag_options.library.quad_decimate = static_cast<float>(decimate);
  tag_options.library.refine_edges = decimate > 1;
  f.tags = TagDetector::Create(OmniCamera(), tag_options, &f.error);
  if (!f.tags) return f;
  f.peer = f.tags->library().Share();
  f.rectified = f.tags->Rectify(f.image, &f.error);
  if (!f.tags->Detect(f.image, &f.error)) return f;
  f.white_black_diff = f.tags->last_frame().white_black_diff;
  TagDetector::Options fixed_options = tag_options;
  fixed_options.relative_white_black_diff = 0;
  f.fixed_level = TagDetector::Create(OmniCamera(), fixed_options, &f.error);
  if (!f.fixed_level) return f;
  tag_options.tracking.enabled = true;
  f.tracked = TagDetector::Create(OmniCamera(), tag_options, &f.error);
  for (int k = 0; k < 2 && f.tracked; ++k) {
    if (!f.tracked->Detect(f.image, &f.error)) f.tracked.reset();
  }
  if (!f.tracked) return f;
  f.windows = f.tracked->last_frame().windows;
  std::vector<CollarSpec> specs;
  for (int i = 0; i < 5; ++i) {
    CollarSpec s;
    s.robot_id = i + 2;
    s.rgb = RgbColour{kCollars[i].r, kCollars[i].g, kCollars[i].b};
    specs.push_back(s);
  }
  f.collars = CollarDetector::Create(OmniCamera(), DownLookingMount(kMountHeight, 0), specs,
                                     std::nullopt, {}, &f.error);
  CollarDetector::Options collar_tracking;
  collar_tracking.tracking.enabled = true;
  f.tracked_collars = CollarDetector::Create(OmniCamera(), DownLookingMount(kMountHeight, 0), specs,
                                             std::nullopt, collar_tracking, &f.error);
  return f;
}

void Arguments(benchmark::internal::Benchmark* b) {
  b->ArgNames({"threads", "decimate"})->Args({1, 1})->Args({2, 1})->Args({1, 2});
}

// The tracked benchmarks and their peer run the same number of frames, a
// multiple of the full-search interval, so that each side searches whole in
// the same share of them (one in 10) rather than in whatever share the
// number of iterations Google Benchmark picks leaves (one more or less in a
// few hundred moved the ratio by up to 0.05).
constexpr int kTrackedFrames = 1000;
void TrackedArguments(benchmark::internal::Benchmark* b) {
  Arguments(b);
  b->Iterations(kTrackedFrames);
}

// Tags and collars of the frame per iteration, with `tags` and `collars`
// (full searches, or tracking); counters: what was found and, tracking, the
// share of frames whose tags (whole) and collars (collars_whole) were
// searched whole.
void DetectFrames(benchmark::State& state, const Fixture& f, TagDetector& tags,
                  CollarDetector& collar_detector) {
  FrameDetections frame;
  std::vector<Detection> collars;
  CollarDetectorSummary summary;
  std::string error;
  int whole = 0, collars_whole = 0, frames = 0;
  for (auto _ : state) {
    // A frame's detections are its own, as Eyes::See makes them: DetectFrame
    // replaces only the tags, and the collars appended below would pile up.
    frame.detections.clear();
    if (!tags.DetectFrame(f.image, std::chrono::nanoseconds(0), 1, &frame, &error) ||
        !collar_detector.Detect(f.image, &collars, &error, &summary)) {
      state.SkipWithError(error.c_str());
      break;
    }
    whole += tags.last_frame().full_scan;
    collars_whole += summary.whole_search;
    ++frames;
    frame.detections.insert(frame.detections.end(), collars.begin(), collars.end());
    benchmark::DoNotOptimize(frame.detections.data());
  }
  int found = 0;
  for (const Detection& d : frame.detections) found += d.kind == Detection::Kind::kTag;
  state.counters["tags"] = found;
  state.counters["collars"] = static_cast<double>(collars.size());
  if (&tags == &*f.tracked) {
    state.counters["whole"] = frames ? static_cast<double>(whole) / frames : 0;
    state.counters["collars_whole"] = frames ? static_cast<double>(collars_whole) / frames : 0;
    state.counters["windows"] = static_cast<double>(f.windows.size());
  }
}

void BM_DetectFrame(benchmark::State& state) {
  Fixture& f = GetFixture(state);
  if (!f.tags || !f.collars || !f.rectified) {
    state.SkipWithError(f.error.c_str());
    return;
  }
  DetectFrames(state, f, *f.tags, *f.collars);
}
BENCHMARK(BM_DetectFrame)->Apply(Arguments)->Unit(benchmark::kMillisecond);

// BM_DetectFrame at the library's own fixed level (--tag-contrast 0): the
// same tags, and the work the frame's level saves.
void BM_DetectFrameFixedLevel(benchmark::State& state) {
  Fixture& f = GetFixture(state);
  if (!f.fixed_level || !f.collars) {
    state.SkipWithError(f.error.c_str());
    return;
  }
  DetectFrames(state, f, *f.fixed_level, *f.collars);
}
BENCHMARK(BM_DetectFrameFixedLevel)
    ->ArgNames({"threads", "decimate"})
    ->Args({1, 1})
    ->Unit(benchmark::kMillisecond);

// BM_DetectFrame with tracking.
void BM_DetectFrameTracked(benchmark::State& state) {
  Fixture& f = GetFixture(state);
  if (!f.tracked || !f.tracked_collars || !f.rectified) {
    state.SkipWithError(f.error.c_str());
    return;
  }
  DetectFrames(state, f, *f.tracked, *f.tracked_collars);
}
BENCHMARK(BM_DetectFrameTracked)->Apply(TrackedArguments)->Unit(benchmark::kMillisecond);

// BM_DetectFrameTracked's parts: its tag detection alone (the peer
// BM_LibraryTracked's counterpart: grey conversion, resampling, the library,
// bearings and covariances, tracking's bookkeeping) and its collar detection
// alone (the colour frame's collars, which the library's peer does not do).
void BM_DetectTagsTracked(benchmark::State& state) {
  Fixture& f = GetFixture(state);
  if (!f.tracked || !f.rectified) {
    state.SkipWithError(f.error.c_str());
    return;
  }
  std::optional<std::vector<Detection>> tags;
  std::string error;
  int whole = 0, frames = 0;
  for (auto _ : state) {
    tags = f.tracked->Detect(f.image, &error);
    if (!tags) {
      state.SkipWithError(error.c_str());
      break;
    }
    whole += f.tracked->last_frame().full_scan;
    ++frames;
    benchmark::DoNotOptimize(tags->data());
  }
  state.counters["tags"] = tags ? static_cast<double>(tags->size()) : 0;
  state.counters["whole"] = frames ? static_cast<double>(whole) / frames : 0;
}
BENCHMARK(BM_DetectTagsTracked)->Apply(TrackedArguments)->Unit(benchmark::kMillisecond);

void BM_DetectCollars(benchmark::State& state) {
  Fixture& f = GetFixture(state);
  if (!f.tracked_collars) {
    state.SkipWithError(f.error.c_str());
    return;
  }
  std::vector<Detection> collars;
  CollarDetectorSummary summary;
  std::string error;
  int whole = 0, frames = 0;
  for (auto _ : state) {
    if (!f.tracked_collars->Detect(f.image, &collars, &error, &summary)) {
      state.SkipWithError(error.c_str());
      break;
    }
    whole += summary.whole_search;
    ++frames;
    benchmark::DoNotOptimize(collars.data());
  }
  state.counters["collars"] = static_cast<double>(collars.size());
  state.counters["whole"] = frames ? static_cast<double>(whole) / frames : 0;
}
BENCHMARK(BM_DetectCollars)
    ->ArgNames({"threads", "decimate"})
    ->Args({1, 1})
    ->Iterations(kTrackedFrames)
    ->Unit(benchmark::kMillisecond);

void BM_DetectTags(benchmark::State& state) {
  Fixture& f = GetFixture(state);
  if (!f.tags || !f.rectified) {
    state.SkipWithError(f.error.c_str());
    return;
  }
  std::optional<std::vector<Detection>> tags;
  std::string error;
  for (auto _ : state) {
    tags = f.tags->Detect(f.image, &error);
    if (!tags) {
      state.SkipWithError(error.c_str());
      break;
    }
    benchmark::DoNotOptimize(tags->data());
  }
  state.counters["tags"] = tags ? static_cast<double>(tags->size()) : 0;
}
BENCHMARK(BM_DetectTags)->Apply(Arguments)->Unit(benchmark::kMillisecond);

// The library's own detection on a view (or a window of one) at the view's
// decimation and the frame's min_white_black_diff: the number of tags it finds.
int LibraryDetect(apriltag_detector_t* detector, const cv::Mat& view, const TagView& settings,
                  int white_black_diff) {
  detector->quad_decimate = settings.quad_decimate;
  detector->refine_edges = settings.refine_edges;
  detector->qtp.min_white_black_diff = white_black_diff;
  image_u8_t image{view.cols, view.rows, static_cast<int32_t>(view.step[0]),
                   const_cast<uint8_t*>(view.ptr<uint8_t>())};
  zarray_t* detections = apriltag_detector_detect(detector, &image);
  const int found = zarray_size(detections);
  apriltag_detections_destroy(detections);
  return found;
}

// The peer baseline: the library's detector (the same settings, the
// detector's own and each view's quad_decimate and refine_edges) on the same
// views, whose remapping is not timed.
void BM_LibraryOnViews(benchmark::State& state) {
  Fixture& f = GetFixture(state);
  if (!f.tags || !f.rectified) {
    state.SkipWithError(f.error.c_str());
    return;
  }
  apriltag_detector_t* detector = f.peer->detector();
  detector->nthreads = static_cast<int>(state.range(0));
  int raw = 0;
  const std::vector<TagView>& views = f.tags->views();
  for (auto _ : state) {
    raw = 0;
    for (size_t i = 0; i < views.size(); ++i) {
      raw += LibraryDetect(detector, f.rectified->views[i], views[i], f.white_black_diff);
    }
    benchmark::DoNotOptimize(raw);
  }
  double pixels = 0;
  for (const cv::Mat& view : f.rectified->views) pixels += view.total();
  state.counters["views"] = static_cast<double>(f.rectified->views.size());
  state.counters["white_black_diff"] = f.white_black_diff;
  state.counters["view_Mpx"] = pixels * 1e-6;
  state.counters["raw_tags"] = raw;
}
BENCHMARK(BM_LibraryOnViews)->Apply(Arguments)->Unit(benchmark::kMillisecond);

// The peer of BM_DetectFrameTracked: the library on the windows tracking
// searches, of the premade views, and on every view each 10th iteration.
void BM_LibraryTracked(benchmark::State& state) {
  Fixture& f = GetFixture(state);
  if (!f.tracked || !f.rectified) {
    state.SkipWithError(f.error.c_str());
    return;
  }
  apriltag_detector_t* detector = f.peer->detector();
  detector->nthreads = static_cast<int>(state.range(0));
  const std::vector<TagView>& views = f.tags->views();
  std::vector<TagDetector::Window> all;
  for (size_t i = 0; i < views.size(); ++i) {
    all.push_back({static_cast<int>(i), cv::Rect(0, 0, views[i].width, views[i].height)});
  }
  int raw = 0;
  int64_t k = 0;
  for (auto _ : state) {
    raw = 0;
    for (const TagDetector::Window& w : k++ % 10 == 0 ? all : f.windows) {
      raw += LibraryDetect(detector, f.rectified->views[w.view](w.rect), views[w.view],
                           f.white_black_diff);
    }
    benchmark::DoNotOptimize(raw);
  }
  double pixels = 0;
  for (const TagDetector::Window& w : f.windows) pixels += w.rect.area();
  state.counters["windows"] = static_cast<double>(f.windows.size());
  state.counters["window_Mpx"] = pixels * 1e-6;
  state.counters["raw_tags"] = raw;
}
BENCHMARK(BM_LibraryTracked)->Apply(TrackedArguments)->Unit(benchmark::kMillisecond);

// Where the overhead goes: grey conversion, its pairs and remapping into the
// views.
void BM_Rectify(benchmark::State& state) {
  Fixture& f = GetFixture(state);
  if (!f.tags) {
    state.SkipWithError(f.error.c_str());
    return;
  }
  std::string error;
  for (auto _ : state) {
    std::optional<TagDetector::Rectified> r = f.tags->Rectify(f.image, &error);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_Rectify)->Apply(Arguments)->Unit(benchmark::kMillisecond);

// A robot's frames one after another, as `corral node` sees them: robot 1
// of BenchWorld while the object comes from 2.6 m to 0.7 m and turns (24
// frames), then is taken out of view (8 frames, nothing to track: every
// frame searched whole), rendered once.
const std::vector<cv::Mat>& Sequence() {
  static const std::vector<cv::Mat> frames = [] {
    RenderOptions render;
    render.noise_sigma = 2;
    render.blur_sigma = 0.7;
    const Renderer renderer(MakeRenderCamera(OmniCamera()), render);
    std::vector<cv::Mat> out;
    for (int k = 0; k < 32; ++k) {
      const double d = k < 24 ? 2.6 - 0.08 * k : 30.0;
      out.push_back(renderer
                        .RenderRobotView(BenchWorld(Pose2(d * std::cos(0.42), d * std::sin(0.42),
                                                          1.2 + 0.05 * k)),
                                         1, 100 + k)
                        .image);
    }
    return out;
  }();
  return frames;
}

// The frame loop's tag detection over Sequence(), paced at 10 Hz as a
// camera delivers it (the worker of an asynchronous search has the time
// between frames), per iteration the whole sequence from a fresh start: mode 0 synchronous tracking
// (the whole searches in the frame), 1 the same with the views of a whole search on 2 threads, 2
// AsyncTagDetector (merge lag 3: the whole searches on a worker, no frame waits unless the worker
// is late), 3 the same with the worker's views on 2 threads. Counters: each frame's wall time
// median and p95 [ms], what a command waits for its frame's tags; the time is the frames' sum,
// the pacing left out.
void BM_FrameLoopTags(benchmark::State& state) {
  const int mode = static_cast<int>(state.range(0));
  const std::vector<cv::Mat>& frames = Sequence();
  TagDetector::Options tag_options;
  tag_options.tracking.enabled = true;
  tag_options.view_threads = mode == 1 || mode == 3 ? 2 : 1;
  std::string error;
  std::optional<TagDetector> sync;
  std::optional<AsyncTagDetector> async;
  if (mode >= 2) {
    AsyncTagDetector::Options o;
    o.detector = tag_options;
    async = AsyncTagDetector::Create(OmniCamera(), o, &error);
  } else {
    sync = TagDetector::Create(OmniCamera(), tag_options, &error);
  }
  if (!sync && !async) {
    state.SkipWithError(error.c_str());
    return;
  }
  std::vector<double> ms;
  for (auto _ : state) {
    if (sync) sync->ResetTracking();
    if (async) async->ResetTracking();
    double busy = 0;  // [s]
    auto next = std::chrono::steady_clock::now();
    for (const cv::Mat& frame : frames) {
      std::this_thread::sleep_until(next);
      next += std::chrono::milliseconds(100);
      const auto t0 = std::chrono::steady_clock::now();
      const std::optional<std::vector<Detection>> tags =
          sync ? sync->Detect(frame, &error) : async->Detect(frame, &error);
      ms.push_back(
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
      busy += 1e-3 * ms.back();
      if (!tags) {
        state.SkipWithError(error.c_str());
        return;
      }
      benchmark::DoNotOptimize(tags->data());
    }
    state.SetIterationTime(busy);
  }
  std::sort(ms.begin(), ms.end());
  state.counters["frame_median_ms"] = ms[ms.size() / 2];
  state.counters["frame_p95_ms"] = ms[ms.size() * 95 / 100];
}
BENCHMARK(BM_FrameLoopTags)
    ->ArgName("mode")
    ->DenseRange(0, 3)
    ->Iterations(2)
    ->Unit(benchmark::kMillisecond)
    ->UseManualTime();

}  // namespace
}  // namespace corral

int main(int argc, char** argv) {
  // Ours over the library on the same views (and, tracked, on the same
  // windows), for each argument set.
  return corral::RunWithRatios(argc, argv, [](const std::vector<std::string>& measured) {
    std::vector<std::pair<std::string, std::string>> pairs;
    for (const std::string& name : measured) {
      if (name.rfind("BM_FrameLoopTags/", 0) == 0) {
        if (name != "BM_FrameLoopTags/mode:0") pairs.emplace_back(name, "BM_FrameLoopTags/mode:0");
        continue;
      }
      if (name.rfind("BM_Library", 0) == 0 || name.rfind("BM_Rectify/", 0) == 0 ||
          name.rfind("BM_DetectCollars/", 0) == 0) {
        continue;
      }
      const std::string args = name.substr(name.find('/') + 1);
      if (name.rfind("BM_DetectFrameFixedLevel/", 0) == 0) {
        pairs.emplace_back("BM_DetectFrame/" + args, name);
        continue;
      }
      if (name.rfind("BM_DetectTagsTracked/", 0) == 0) {
        pairs.emplace_back(name, "BM_LibraryTracked/" + args);
        continue;
      }
      pairs.emplace_back(name, "BM_LibraryOnViews/" + args);
      if (name.rfind("BM_DetectFrameTracked/", 0) == 0) {
        pairs.emplace_back(name, "BM_LibraryTracked/" + args);
        // The collars' share of the tracked frame, over the library's time.
        pairs.emplace_back("BM_DetectCollars/" + args, "BM_LibraryTracked/" + args);
      }
    }
    return pairs;
  });
}
