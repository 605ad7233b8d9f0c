// The asynchronous whole tag search against a whole search of every frame
// on rendered sequences: the same tags with the same corners once tracked,
// a tag appearing away from the tracked ones reported within
// full_scan_interval + merge_lag frames, a jump found again merge_lag frames
// after its tags are dropped, the frames' tags the same on every run, and
// expected tags standing in for the whole search when nothing is tracked.
#include "corral/perception/async_tag_detector.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>

#include "perception/tag_test_scene.h"

namespace corral {
namespace {

using namespace tag_test;

AsyncTagDetector MakeAsync(const Camera& camera, int interval, int lag,
                           int keep_lost = TagDetector::Options{}.tracking.keep_lost) {
  AsyncTagDetector::Options o;
  o.detector.tracking.full_scan_interval = interval;
  o.detector.tracking.keep_lost = keep_lost;
  o.merge_lag = lag;
  std::string error;
  std::optional<AsyncTagDetector> d = AsyncTagDetector::Create(camera, o, &error);
  EXPECT_TRUE(d) << error;
  return *std::move(d);
}

std::vector<Detection> DetectOrFail(AsyncTagDetector& detector, const cv::Mat& image) {
  std::string error;
  std::optional<std::vector<Detection>> tags = detector.Detect(image, &error);
  EXPECT_TRUE(tags) << error;
  return tags ? *tags : std::vector<Detection>{};
}

std::vector<int> Ids(const std::vector<Detection>& tags) {
  std::vector<int> out;
  for (const Detection& d : tags) out.push_back(d.target);
  return out;
}

// The largest distance between the corners of two detections of one tag
// [pixel]; infinite for different tags.
double CornerDistance(const Detection& a, const Detection& b) {
  if (a.target != b.target || a.pixels.size() != 4 || b.pixels.size() != 4) return INFINITY;
  double worst = 0;
  for (int m = 0; m < 4; ++m) worst = std::max(worst, (a.pixels[m] - b.pixels[m]).norm());
  return worst;
}

// The moving sequence of tag_tracking_test (the robot turns and drives
// past the object, which turns): from frame merge_lag on, every tag a whole
// search of the frame reports is reported, with its corners (up to the
// library's float arithmetic in a window: 0.05 pixel); a tag found in a
// window only must be right. A second run gives the same tags and corners
// bit for bit, whatever the worker's timing.
TEST(AsyncTagDetector, SameTagsAndCornersAsAWholeSearch) {
  const Camera camera = OmniCamera(1024, 768);
  TagDetector whole = MakeDetector(camera);
  constexpr int kInterval = 10, kLag = 3;
  RenderOptions render;
  render.supersampling = 1;
  render.noise_sigma = 2;
  const Renderer renderer(MakeRenderCamera(camera), render);
  std::vector<cv::Mat> images;
  std::vector<Eigen::Isometry3d> poses;
  std::vector<RenderedFrame> frames;
  for (int k = 0; k < 24; ++k) {
    const double azimuth = 0.6 + 0.01 * k;
    const RenderWorld world =
        SquareWorld(2.0 - 0.06 * k, azimuth, azimuth + kPi / 4 - 0.3 + 0.03 * k);
    poses.push_back(WorldFromCamera(0.3 + 0.04 * k));
    frames.push_back(renderer.Render(world, poses.back(), -1, k));
  }
  std::vector<std::vector<Detection>> first;
  for (int run = 0; run < 2; ++run) {
    AsyncTagDetector async = MakeAsync(camera, kInterval, kLag);
    int tags = 0, started = 0, merged = 0;
    for (int k = 0; k < static_cast<int>(frames.size()); ++k) {
      const std::vector<Detection> got = DetectOrFail(async, frames[k].image);
      started += async.last_frame().started;
      merged += async.last_frame().merged;
      EXPECT_FALSE(async.tracker().last_frame().full_scan) << "frame " << k;
      if (run == 1) {
        ASSERT_EQ(Ids(got), Ids(first[k])) << "frame " << k;
        for (size_t i = 0; i < got.size(); ++i) {
          EXPECT_EQ(CornerDistance(got[i], first[k][i]), 0) << "frame " << k;
        }
        continue;
      }
      first.push_back(got);
      if (k < kLag) {
        EXPECT_TRUE(got.empty()) << "frame " << k << ": before the first whole search joined";
        continue;
      }
      const std::vector<Detection> expected = tag_test::DetectOrFail(whole, frames[k].image);
      tags += static_cast<int>(expected.size());
      for (const Detection& e : expected) {
        EXPECT_TRUE(std::any_of(got.begin(), got.end(),
                                [&](const Detection& g) { return g.target == e.target; }))
            << "frame " << k << ": tag " << e.target << " missed";
      }
      for (const Detection& g : got) {
        double d = INFINITY;
        for (const Detection& e : expected) d = std::min(d, CornerDistance(g, e));
        if (std::isinf(d)) {
          const Score s = ScoreFrame({g}, VisibleTags(frames[k], poses[k]));
          EXPECT_EQ(s.correct, 1) << "frame " << k << ": tag " << g.target << " wrong";
          continue;
        }
        EXPECT_LT(d, 0.05) << "frame " << k << " tag " << g.target;
      }
    }
    if (run == 0) {
      std::printf("%zu frames, %d tags, %d whole searches started, %d joined\n", frames.size(),
                  tags, started, merged);
      EXPECT_GE(tags, static_cast<int>(frames.size()));
      // Every kInterval frames from the first (0, 10, 20), and when a
      // tracked tag is lost; each joins kLag frames later, but the last may
      // still run at the end.
      EXPECT_GE(started, 3);
      EXPECT_GE(merged, started - 1);
    }
  }
}

// tag_tracking_test's bar: tag 5 seen from the first frame, tag 7 uncovered
// at frame 2. Whole searches start at frames 0 and 5 (full_scan_interval)
// and join 2 frames later: tag 5 from frame 2, tag 7 from frame 7, within
// the bound. A jump beyond the windows loses both; kept one frame
// (keep_lost 1), they are dropped the next, which starts a whole search:
// they are back merge_lag frames after that.
TEST(AsyncTagDetector, NewTagsWithinTheBoundAndJumpsAfterTheLag) {
  const Camera camera = OmniCamera(1024, 768);
  constexpr int kInterval = 5, kLag = 2, kUncovered = 2;
  AsyncTagDetector async = MakeAsync(camera, kInterval, kLag, /*keep_lost=*/1);
  RenderOptions render;
  render.supersampling = 1;
  const Renderer renderer(MakeRenderCamera(camera), render);
  int found_at = -1;
  for (int k = 0; k < kInterval + 2 * kLag + 2 && found_at < 0; ++k) {
    const cv::Mat image = renderer.Render(Bar(k >= kUncovered), WorldFromCamera(), -1, k).image;
    const std::vector<int> got = Ids(DetectOrFail(async, image));
    EXPECT_EQ(async.last_frame().started, k == 0 || k == kInterval) << "frame " << k;
    EXPECT_EQ(async.last_frame().merged, k == kLag || k == kInterval + kLag) << "frame " << k;
    if (k < kLag) {
      EXPECT_TRUE(got.empty()) << "frame " << k;
      continue;
    }
    ASSERT_FALSE(got.empty()) << "frame " << k;
    EXPECT_EQ(got.front(), 5) << "frame " << k;
    if (std::count(got.begin(), got.end(), 7)) found_at = k;
  }
  ASSERT_GE(found_at, kUncovered) << "tag 7 never found";
  EXPECT_LT(found_at - kUncovered, kInterval + kLag);
  EXPECT_EQ(found_at, kInterval + kLag) << "when the first whole search after it joins";

  const cv::Mat jumped = renderer.Render(Bar(true, true), WorldFromCamera(), -1, 99).image;
  for (int k = 0; k <= 1 + kLag; ++k) {
    const std::vector<int> got = Ids(DetectOrFail(async, jumped));
    if (k <= 1) {
      EXPECT_TRUE(got.empty());
      EXPECT_EQ(async.tracker().last_frame().lost, 2);
      EXPECT_EQ(async.tracker().last_frame().dropped, 2 * k);
      EXPECT_EQ(async.last_frame().started, k == 1) << "a dropped tag starts a whole search";
    } else if (k == 1 + kLag) {
      EXPECT_TRUE(async.last_frame().merged);
      EXPECT_EQ(got, (std::vector<int>{5, 7}));
    }
  }

  // ResetTracking: afresh, nothing until the first whole search joins.
  async.ResetTracking();
  EXPECT_TRUE(DetectOrFail(async, jumped).empty());
  EXPECT_TRUE(async.last_frame().started);
}

// Nothing to track (the bar's faces bare): a whole search starts each time
// the one before has joined, unless the frame searched where tags were
// expected (Expect, here an empty expectation): then only at the first frame
// and every full_scan_interval frames. Expected where they are, the bar's
// tags are found in the first frame, before any whole search joins.
TEST(AsyncTagDetector, AnExpectationStandsInForTheWholeSearchWhenNothingIsTracked) {
  const Camera camera = OmniCamera(1024, 768);
  constexpr int kInterval = 5, kLag = 1, kFrames = 12;
  AsyncTagDetector async = MakeAsync(camera, kInterval, kLag);
  RenderOptions render;
  render.supersampling = 1;
  const Renderer renderer(MakeRenderCamera(camera), render);
  RenderWorld bare_world = Bar(false);
  std::fill(bare_world.object->tag_ids.begin(), bare_world.object->tag_ids.end(), -1);
  const cv::Mat bare = renderer.Render(bare_world, WorldFromCamera(), -1, 0).image;
  int started = 0;
  for (int k = 0; k < kFrames; ++k) {
    EXPECT_TRUE(DetectOrFail(async, bare).empty());
    started += async.last_frame().started;
  }
  EXPECT_GE(started, kFrames / 2) << "nothing tracked: a whole search after each one";
  async.ResetTracking();
  for (int k = 0; k < kFrames; ++k) {
    async.Expect({});
    EXPECT_TRUE(DetectOrFail(async, bare).empty());
    EXPECT_EQ(async.last_frame().started, k % kInterval == 0) << "frame " << k;
  }

  const cv::Mat image = renderer.Render(Bar(true), WorldFromCamera(), -1, 1).image;
  TagDetector whole = MakeDetector(camera);
  const std::vector<Detection> truth = tag_test::DetectOrFail(whole, image);
  ASSERT_EQ(Ids(truth), (std::vector<int>{5, 7}));
  std::vector<TagDetector::ExpectedTag> expected;
  for (const Detection& d : truth) {
    TagDetector::ExpectedTag e;
    e.id = d.target;
    for (int c = 0; c < 4; ++c) e.bearings[c] = d.bearings[c];
    expected.push_back(e);
  }
  async.ResetTracking();
  async.Expect(expected);
  EXPECT_EQ(Ids(DetectOrFail(async, image)), Ids(truth));
  EXPECT_FALSE(async.last_frame().merged);
}

TEST(AsyncTagDetector, RefusesBadOptionsAndImages) {
  const Camera camera = OmniCamera(640, 480);
  AsyncTagDetector::Options o;
  std::string error;
  for (const int lag : {0, 11}) {
    o.merge_lag = lag;
    EXPECT_FALSE(AsyncTagDetector::Create(camera, o, &error)) << lag;
    EXPECT_NE(error.find("merge_lag"), std::string::npos) << error;
  }
  o = {};
  o.detector.tracking.full_scan_interval = 0;
  EXPECT_FALSE(AsyncTagDetector::Create(camera, o, &error));
  EXPECT_NE(error.find("full_scan_interval"), std::string::npos) << error;

  AsyncTagDetector async = MakeAsync(camera, 10, 3);
  EXPECT_FALSE(async.Detect(cv::Mat(10, 10, CV_8UC1, cv::Scalar(0)), &error));
  EXPECT_FALSE(error.empty());
  EXPECT_FALSE(async.last_frame().started) << "nothing to search";
}

}  // namespace
}  // namespace corral
