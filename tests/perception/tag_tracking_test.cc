// The tag detector's resampling against cv::remap, and tracking (searching
// only around the last frame's tags) against full searches on rendered
// sequences: the same tags with the same corners, a tag appearing where
// none was tracked found within full_scan_interval frames (at once when
// nothing is tracked), a tag hidden for
// up to keep_lost frames found again in its windows, a jump found in the
// frame its tags are dropped, each tag searched in its nearest view, tags
// searched where a caller expects them when none is tracked; and the views
// searched on several threads.
#include <gtest/gtest.h>

#include <cstdio>
#include <deque>
#include <map>
#include <opencv2/imgproc.hpp>

#include "corral/perception/tag_detector.h"
#include "perception/tag_test_scene.h"

namespace corral {
namespace {

using namespace tag_test;

TagDetector::Options Tracking(int interval,
                              int keep_lost = TagDetector::Options{}.tracking.keep_lost) {
  TagDetector::Options o;
  o.tracking.enabled = true;
  o.tracking.full_scan_interval = interval;
  o.tracking.keep_lost = keep_lost;
  return o;
}

// The views are cv::remap of the grey image with the float maps of each
// view pixel's camera pixel (convertMaps to CV_16SC2, bilinear, black
// border): the same grey levels, every pixel.
TEST(TagDetectorResampling, SameGreyLevelsAsCvRemap) {
  for (const auto& [w, h] : {std::pair{1024, 768}, std::pair{640, 480}}) {
    const Camera camera = OmniCamera(w, h);
    TagDetector detector = MakeDetector(camera);
    RenderOptions render;
    render.supersampling = 1;
    render.noise_sigma = 6;
    const Renderer renderer(MakeRenderCamera(camera), render);
    const cv::Mat image = renderer.Render(SquareWorld(0.9, 1.0, 0.4), WorldFromCamera()).image;
    std::string error;
    const std::optional<TagDetector::Rectified> r = detector.Rectify(image, &error);
    ASSERT_TRUE(r) << error;
    ASSERT_EQ(r->views.size(), detector.views().size());
    for (size_t i = 0; i < r->views.size(); ++i) {
      const TagView& view = detector.views()[i];
      cv::Mat map_x(view.height, view.width, CV_32FC1), map_y(view.height, view.width, CV_32FC1);
      for (int v = 0; v < view.height; ++v) {
        for (int u = 0; u < view.width; ++u) {
          const Eigen::Vector3d ray((u - view.cu) / view.fu, (v - view.cv) / view.fv, 1);
          Eigen::Vector2d px;
          if (!camera.Project(view.cam_from_view * ray, &px) || px.x() < -0.5 || px.y() < -0.5 ||
              px.x() > w - 0.5 || px.y() > h - 0.5) {
            px = Eigen::Vector2d(-10, -10);
          }
          map_x.at<float>(v, u) = static_cast<float>(px.x());
          map_y.at<float>(v, u) = static_cast<float>(px.y());
        }
      }
      cv::Mat map1, map2, expected, diff;
      cv::convertMaps(map_x, map_y, map1, map2, CV_16SC2);
      cv::remap(r->gray, expected, map1, map2, cv::INTER_LINEAR, cv::BORDER_CONSTANT,
                cv::Scalar(0));
      cv::absdiff(expected, r->views[i], diff);
      EXPECT_EQ(cv::countNonZero(diff), 0) << w << "x" << h << " view " << i;
    }
  }
}

// The largest distance between the corners of two detections of one tag
// [pixel]; infinite for different tags.
double CornerDistance(const Detection& a, const Detection& b) {
  if (a.target != b.target || a.pixels.size() != 4 || b.pixels.size() != 4) return INFINITY;
  double worst = 0;
  for (int m = 0; m < 4; ++m) worst = std::max(worst, (a.pixels[m] - b.pixels[m]).norm());
  return worst;
}

// A robot turning and driving past the object while the object turns:
// tracking reports every tag a full search of the same frame reports, with
// the same corners, in the frames it searches only in windows, and it
// searches far fewer pixels there. The same corners up to the library's
// float arithmetic: a window's coordinates are offset from the view's, so
// its sums round differently (1e-5 pixel; the sort of a quad's edge points
// may then tie-break differently, a few hundredths of a pixel, once in a
// while). A window may also find a tag the full search misses, where the
// tag's border region joins something outside the window in the view (a
// shadow, a robot) and the library's cluster is no longer a quad: such a
// tag must be right.
TEST(TagDetectorTracking, SameTagsAndCornersAsAFullSearch) {
  for (const auto& [w, h] : {std::pair{1024, 768}, std::pair{640, 480}}) {
    SCOPED_TRACE(std::to_string(w) + "x" + std::to_string(h));
    const Camera camera = OmniCamera(w, h);
    TagDetector full = MakeDetector(camera);
    TagDetector tracking = MakeDetector(camera, Tracking(10));
    RenderOptions render;
    render.supersampling = 1;
    render.noise_sigma = 2;
    const Renderer renderer(MakeRenderCamera(camera), render);
    int frames = 0, windowed = 0, rescanned = 0, tags = 0, off = 0, extra = 0;
    double full_pixels = 0, windowed_pixels = 0, worst = 0;
    // The tags reported in the last keep_lost + 1 frames: those still tracked.
    const int keep_lost = tracking.options().tracking.keep_lost;
    std::deque<std::vector<Detection>> last;
    for (int k = 0; k < 24; ++k, ++frames) {
      // 10 Hz: the robot turns 0.4 rad/s, the object (two faces seen) comes
      // from 2.0 m to 0.6 m and turns 0.3 rad/s.
      const double azimuth = 0.6 + 0.01 * k;
      const RenderWorld world =
          SquareWorld(2.0 - 0.06 * k, azimuth, azimuth + kPi / 4 - 0.3 + 0.03 * k);
      const Eigen::Isometry3d world_from_camera = WorldFromCamera(0.3 + 0.04 * k);
      const RenderedFrame frame = renderer.Render(world, world_from_camera, -1, k);
      const std::vector<Detection> expected = DetectOrFail(full, frame.image);
      const std::vector<Detection> got = DetectOrFail(tracking, frame.image);
      const TagDetector::FrameStats& stats = tracking.last_frame();
      full_pixels += full.last_frame().view_pixels;
      for (const Detection& e : expected) {
        EXPECT_TRUE(std::any_of(got.begin(), got.end(),
                                [&](const Detection& g) { return g.target == e.target; }))
            << "frame " << k << ": tag " << e.target << " lost";
      }
      for (const Detection& g : got) {
        double d = INFINITY;
        for (const Detection& e : expected) d = std::min(d, CornerDistance(g, e));
        if (std::isinf(d)) {
          // Found in a window only: right, where it is.
          ++extra;
          const Score s = ScoreFrame({g}, VisibleTags(frame, world_from_camera));
          EXPECT_EQ(s.correct, 1) << "frame " << k << ": tag " << g.target << " wrong";
          std::printf("frame %d: tag %d found by its window only\n", k, g.target);
          continue;
        }
        ASSERT_LT(d, 0.05) << "frame " << k << " tag " << g.target;
        worst = std::max(worst, d);
        off += d > 1e-4;
      }
      tags += static_cast<int>(expected.size());
      if (!stats.full_scan) {
        ++windowed;
        windowed_pixels += stats.view_pixels;
      }
      if (stats.rescanned) {
        // Only when a tag is dropped: one reported keep_lost + 1 frames ago
        // (the oldest still tracked) and really gone from this frame.
        ++rescanned;
        ASSERT_EQ(static_cast<int>(last.size()), keep_lost + 1) << "frame " << k;
        EXPECT_TRUE(std::any_of(last.front().begin(), last.front().end(),
                                [&](const Detection& t) {
                                  return std::none_of(
                                      expected.begin(), expected.end(),
                                      [&](const Detection& e) { return e.target == t.target; });
                                }))
            << "frame " << k << ": searched again, whole, though every tag was still there";
      }
      last.push_back(got);
      if (static_cast<int>(last.size()) > keep_lost + 1) last.pop_front();
    }
    std::printf(
        "%dx%d: %d frames, %d tags, %d searched in windows (%.1f %% of the view pixels), %d "
        "again whole; corners off a full search's by %.1g pixel at most, %d of %d by more than "
        "1e-4; %d more found\n",
        w, h, frames, tags, windowed, 100 * windowed_pixels / (full_pixels / frames) / windowed,
        rescanned, worst, off, 4 * tags, extra);
    EXPECT_LE(extra, frames / 10);
    EXPECT_GE(tags, 3 * frames / 2);
    EXPECT_GE(windowed, frames * 3 / 4);
    EXPECT_LT(windowed_pixels / windowed, 0.25 * full_pixels / frames);
  }
}

std::vector<int> Ids(const std::vector<Detection>& tags) {
  std::vector<int> out;
  for (const Detection& d : tags) out.push_back(d.target);
  return out;
}

// The camera turning in place, 1 deg a frame over 72 frames, so that the
// object's tags cross from view to view: tracking searches each tag first
// in the view whose axis lies nearest it, and in its other views only when
// that one misses it or finds it near a tie. Every frame it reports the
// tags a full search reports, from the same view (the same corners, where
// another view's differ), and most frames search one view per tag.
TEST(TagDetectorTracking, EachTagInItsNearestViewAsAFullSearchReportsIt) {
  const Camera camera = OmniCamera(1024, 768);
  TagDetector full = MakeDetector(camera);
  TagDetector tracking = MakeDetector(camera, Tracking(10));
  RenderOptions render;
  render.supersampling = 1;
  const Renderer renderer(MakeRenderCamera(camera), render);
  const RenderWorld world = SquareWorld(1.2, 0.6, 0.6 + kPi / 4 - 0.3);
  int windowed = 0, one_view = 0, more_views = 0, tags = 0;
  double worst = 0;
  for (int k = 0; k < 72; ++k) {
    const Eigen::Isometry3d world_from_camera = WorldFromCamera(0.3 + k * kPi / 180);
    const RenderedFrame frame = renderer.Render(world, world_from_camera, -1, k);
    const std::vector<Detection> expected = DetectOrFail(full, frame.image);
    const std::vector<Detection> got = DetectOrFail(tracking, frame.image);
    const TagDetector::FrameStats& stats = tracking.last_frame();
    ASSERT_EQ(Ids(got), Ids(expected)) << "frame " << k;
    for (size_t i = 0; i < got.size(); ++i) {
      const double d = CornerDistance(got[i], expected[i]);
      EXPECT_LT(d, 0.05) << "frame " << k << " tag " << got[i].target;
      worst = std::max(worst, d);
    }
    tags += static_cast<int>(expected.size());
    if (stats.full_scan || stats.lost > 0) continue;
    ++windowed;
    if (stats.windows.size() <= got.size()) {
      ++one_view;
    } else {
      ++more_views;
    }
  }
  std::printf(
      "72 frames, %d tags; %d searched in windows with every tag found: %d in one view per tag, "
      "%d in more; corners off a full search's by %.1g pixel at most\n",
      tags, windowed, one_view, more_views, worst);
  EXPECT_GE(tags, 72);
  EXPECT_GE(windowed, 72 * 3 / 4);
  EXPECT_GE(one_view, windowed * 3 / 4);
}

// A tag appearing where no tag is tracked (its face was bare) is found at
// the next full search, within full_scan_interval frames, whatever
// keep_lost; a tracked tag that jumps farther than the windows reach is
// found in the frame it is dropped: at once with keep_lost 0 (the frame is
// searched again, whole), keep_lost frames later otherwise.
TEST(TagDetectorTracking, NewTagsWithinTheIntervalAndJumpsWhenDropped) {
  const Camera camera = OmniCamera(1024, 768);
  constexpr int kInterval = 5;
  RenderOptions render;
  render.supersampling = 1;
  const Renderer renderer(MakeRenderCamera(camera), render);
  for (const int keep_lost : {0, 2}) {
    SCOPED_TRACE("keep_lost " + std::to_string(keep_lost));
    TagDetector tracking = MakeDetector(camera, Tracking(kInterval, keep_lost));
    constexpr int kUncovered = 2;
    int found_at = -1;
    for (int k = 0; k < 2 * kInterval + 2 && found_at < 0; ++k) {
      const cv::Mat image = renderer.Render(Bar(k >= kUncovered), WorldFromCamera(), -1, k).image;
      const std::vector<int> got = Ids(DetectOrFail(tracking, image));
      ASSERT_FALSE(got.empty()) << "frame " << k;
      EXPECT_EQ(got.front(), 5) << "frame " << k;
      if (k == 0) {
        EXPECT_TRUE(tracking.last_frame().full_scan);
      } else if (k < kInterval) {
        EXPECT_FALSE(tracking.last_frame().full_scan) << "frame " << k;
      }
      if (std::count(got.begin(), got.end(), 7)) {
        found_at = k;
        EXPECT_TRUE(tracking.last_frame().full_scan) << "found by a window: the test is too easy";
      }
    }
    ASSERT_GE(found_at, kUncovered) << "tag 7 never found";
    EXPECT_LT(found_at - kUncovered, kInterval);
    EXPECT_EQ(found_at, kInterval) << "at the first full search after it appeared";

    // The bar jumps 3.8 m: both tags are lost to their windows, kept
    // keep_lost frames, then dropped and found again in that frame by the
    // whole search.
    const cv::Mat image = renderer.Render(Bar(true, true), WorldFromCamera(), -1, 99).image;
    for (int j = 0; j <= keep_lost; ++j) {
      const std::vector<int> got = Ids(DetectOrFail(tracking, image));
      const TagDetector::FrameStats& stats = tracking.last_frame();
      EXPECT_EQ(stats.lost, 2) << "jumped frame " << j;
      if (j < keep_lost) {
        EXPECT_TRUE(got.empty()) << "jumped frame " << j;
        EXPECT_FALSE(stats.full_scan) << "jumped frame " << j;
        EXPECT_EQ(stats.dropped, 0) << "jumped frame " << j;
        EXPECT_EQ(stats.tracked, 2) << "jumped frame " << j << ": kept, though none was found";
      } else {
        EXPECT_EQ(got, (std::vector<int>{5, 7}));
        EXPECT_EQ(stats.dropped, 2);
        EXPECT_TRUE(stats.rescanned);
        EXPECT_TRUE(stats.full_scan);
      }
    }

    // ResetTracking: the next frame is searched whole.
    tracking.ResetTracking();
    DetectOrFail(tracking, image);
    EXPECT_TRUE(tracking.last_frame().full_scan);
    EXPECT_FALSE(tracking.last_frame().rescanned);
  }
  // No tracking: always whole.
  const cv::Mat image = renderer.Render(Bar(true, true), WorldFromCamera(), -1, 99).image;
  TagDetector plain = MakeDetector(camera);
  for (int k = 0; k < 3; ++k) {
    DetectOrFail(plain, image);
    EXPECT_TRUE(plain.last_frame().full_scan);
    EXPECT_TRUE(plain.last_frame().windows.empty());
  }
}

// Nothing tracked: every frame is searched whole at the views' own
// decimation, so a tag that appears is found in the frame it appears, not
// at the next periodic search; then it is tracked in windows. The box is
// 2.5 m off, where a whole search at quad decimation 2 or 4 misses its tag:
// a coarse probe standing in for the whole search fails this test.
TEST(TagDetectorTracking, ATagAppearingWhenNoneIsTrackedIsFoundAtOnce) {
  const Camera camera = OmniCamera(1024, 768);
  RenderOptions render;
  render.supersampling = 1;
  const Renderer renderer(MakeRenderCamera(camera), render);
  const auto world = [](bool shown) {
    RenderWorld w = SquareWorld(2.5, 0.5, 0.3);
    w.robots.clear();
    if (!shown) w.object->tag_ids = {-1, -1, -1, -1};
    return w;
  };
  TagDetector tracking = MakeDetector(camera, Tracking(10));
  constexpr int kShown = 3;
  for (int k = 0; k <= kShown + 1; ++k) {
    const std::vector<int> got = Ids(DetectOrFail(
        tracking, renderer.Render(world(k >= kShown), WorldFromCamera(), -1, k).image));
    EXPECT_EQ(got, k >= kShown ? std::vector<int>{1} : std::vector<int>{}) << "frame " << k;
    EXPECT_EQ(tracking.last_frame().full_scan, k <= kShown) << "frame " << k;
  }
}

// The bar's tag 7 hidden (its face bare) for `hidden` frames while tag 5
// stays in view, then shown again. Hidden for at most keep_lost frames, tag
// 7 stays tracked: every frame is searched in windows only, and tag 7 is
// found again in its windows when it is back. Hidden one frame longer, it
// is dropped (the frame searched whole at once), and when it is back no
// window reaches it: it waits for the next periodic whole search.
TEST(TagDetectorTracking, KeepLostTagsFoundAgainInTheirWindows) {
  const Camera camera = OmniCamera(1024, 768);
  constexpr int kInterval = 10, kKeep = 2;
  RenderOptions render;
  render.supersampling = 1;
  const Renderer renderer(MakeRenderCamera(camera), render);
  for (int hidden = 1; hidden <= kKeep + 1; ++hidden) {
    SCOPED_TRACE("hidden " + std::to_string(hidden) + " frames");
    TagDetector tracking = MakeDetector(camera, Tracking(kInterval, kKeep));
    int k = 0;
    EXPECT_EQ(
        Ids(DetectOrFail(tracking, renderer.Render(Bar(true), WorldFromCamera(), -1, k++).image)),
        (std::vector<int>{5, 7}));
    EXPECT_TRUE(tracking.last_frame().full_scan);
    for (int j = 1; j <= hidden; ++j, ++k) {
      const std::vector<int> got =
          Ids(DetectOrFail(tracking, renderer.Render(Bar(false), WorldFromCamera(), -1, k).image));
      const TagDetector::FrameStats& stats = tracking.last_frame();
      EXPECT_EQ(got, (std::vector<int>{5})) << "hidden frame " << j;
      EXPECT_EQ(stats.lost, 1) << "hidden frame " << j;
      if (j <= kKeep) {
        EXPECT_FALSE(stats.full_scan) << "hidden frame " << j;
        EXPECT_EQ(stats.dropped, 0) << "hidden frame " << j;
        EXPECT_EQ(stats.tracked, 2) << "hidden frame " << j;
      } else {
        EXPECT_EQ(stats.dropped, 1) << "hidden frame " << j;
        EXPECT_TRUE(stats.rescanned) << "hidden frame " << j;
        EXPECT_EQ(stats.tracked, 1) << "hidden frame " << j;
      }
    }
    // Back: found in its windows when kept; else only at the periodic whole
    // search, full_scan_interval frames after the last one.
    const int whole_at = hidden <= kKeep ? -1 : hidden + kInterval;
    for (; k <= hidden + kInterval; ++k) {
      const std::vector<int> got =
          Ids(DetectOrFail(tracking, renderer.Render(Bar(true), WorldFromCamera(), -1, k).image));
      const bool full = tracking.last_frame().full_scan;
      EXPECT_EQ(full, k == whole_at || (hidden <= kKeep && k == kInterval)) << "frame " << k;
      if (hidden <= kKeep || k == whole_at) {
        EXPECT_EQ(got, (std::vector<int>{5, 7})) << "frame " << k;
      } else {
        EXPECT_EQ(got, (std::vector<int>{5})) << "frame " << k << ": found by a window";
      }
    }
  }
}

// Tags where a caller's estimate expects them, turned by `turn` [rad] about
// the camera's axis, with `margin` [rad].
std::vector<TagDetector::ExpectedTag> ExpectAt(const std::vector<Detection>& tags, double turn,
                                               double margin) {
  const Eigen::AngleAxisd r(turn, Eigen::Vector3d::UnitZ());
  std::vector<TagDetector::ExpectedTag> out;
  for (const Detection& d : tags) {
    TagDetector::ExpectedTag e;
    e.id = d.target;
    for (int c = 0; c < 4; ++c) e.bearings[c] = r * d.bearings[c];
    e.margin = margin;
    out.push_back(e);
  }
  return out;
}

// Expected tags stand in for tracked ones when none is tracked: the frame is
// searched in windows around them and gives a full search's tags and
// corners. Expected 25 deg from where they are they are not found (no
// window reaches them, and the frame is not searched whole), unless their
// margin covers the 25 deg; an empty expectation searches nothing; without
// one the frame is searched whole at once; the periodic full search still
// comes; tracked tags, once there, are searched instead; and a detector that
// does not track ignores expectations.
TEST(TagDetectorTracking, ExpectedTagsAreSearchedWhereTheyAreExpected) {
  const Camera camera = OmniCamera(1024, 768);
  RenderOptions render;
  render.supersampling = 1;
  const Renderer renderer(MakeRenderCamera(camera), render);
  RenderWorld world = SquareWorld(1.2, 0.6, 0.6 + kPi / 4 - 0.3);
  const cv::Mat image = renderer.Render(world, WorldFromCamera(), -1, 0).image;
  world.object->tag_ids = {-1, -1, -1, -1};
  const cv::Mat bare = renderer.Render(world, WorldFromCamera(), -1, 1).image;
  TagDetector full = MakeDetector(camera);
  const std::vector<Detection> truth = DetectOrFail(full, image);
  ASSERT_GE(truth.size(), 1u);
  const double turn = 25 * kPi / 180;

  constexpr int kInterval = 10;
  TagDetector t = MakeDetector(camera, Tracking(kInterval));
  EXPECT_TRUE(DetectOrFail(t, bare).empty());
  EXPECT_TRUE(t.last_frame().full_scan);
  t.Expect(ExpectAt(truth, 0, 0));
  std::vector<Detection> got = DetectOrFail(t, image);
  EXPECT_FALSE(t.last_frame().full_scan);
  EXPECT_EQ(t.last_frame().expected, static_cast<int>(truth.size()));
  EXPECT_FALSE(t.last_frame().windows.empty());
  ASSERT_EQ(Ids(got), Ids(truth));
  for (size_t i = 0; i < got.size(); ++i) EXPECT_LT(CornerDistance(got[i], truth[i]), 0.05);
  // Now tracked: the tracked tags are searched, not the expected ones.
  t.Expect(ExpectAt(truth, turn, 0));
  EXPECT_EQ(Ids(DetectOrFail(t, image)), Ids(truth));
  EXPECT_EQ(t.last_frame().expected, 0);

  t.ResetTracking();
  t.Expect(ExpectAt(truth, turn, 0));
  EXPECT_TRUE(DetectOrFail(t, image).empty());
  EXPECT_FALSE(t.last_frame().full_scan);
  EXPECT_FALSE(t.last_frame().rescanned);
  EXPECT_FALSE(t.last_frame().windows.empty());
  t.Expect(ExpectAt(truth, turn, turn));
  EXPECT_EQ(Ids(DetectOrFail(t, image)), Ids(truth)) << "the margin covers the turn";
  EXPECT_FALSE(t.last_frame().full_scan);

  t.ResetTracking();
  t.Expect({});
  EXPECT_TRUE(DetectOrFail(t, image).empty());
  EXPECT_FALSE(t.last_frame().full_scan);
  EXPECT_TRUE(t.last_frame().windows.empty());
  EXPECT_EQ(t.last_frame().view_pixels, 0);
  EXPECT_EQ(Ids(DetectOrFail(t, image)), Ids(truth)) << "no expectation: searched whole";
  EXPECT_TRUE(t.last_frame().full_scan);

  // Misplaced every frame: found at the periodic full search.
  t.ResetTracking();
  for (int k = 1; k <= kInterval; ++k) {
    t.Expect(ExpectAt(truth, turn, 0));
    got = DetectOrFail(t, image);
    EXPECT_EQ(t.last_frame().full_scan, k == kInterval) << "frame " << k;
    EXPECT_EQ(Ids(got), k == kInterval ? Ids(truth) : std::vector<int>{}) << "frame " << k;
  }

  TagDetector plain = MakeDetector(camera);
  plain.Expect({});
  EXPECT_EQ(Ids(DetectOrFail(plain, image)), Ids(truth));
  EXPECT_TRUE(plain.last_frame().full_scan);
}

// Views searched on several threads (view_threads): every frame of a
// moving sequence gives the same tags, to the bit, as one thread, and
// tracking searches the same windows; with and without tracking.
TEST(TagDetectorThreads, SameTagsToTheBitWhateverTheThreadCount) {
  const Camera camera = OmniCamera(1024, 768);
  RenderOptions render;
  render.supersampling = 1;
  render.noise_sigma = 2;
  const Renderer renderer(MakeRenderCamera(camera), render);
  for (const bool tracking : {false, true}) {
    SCOPED_TRACE(tracking ? "tracking" : "whole searches");
    std::vector<TagDetector> detectors;
    for (const int threads : {1, 2, 3}) {
      TagDetector::Options o = tracking ? Tracking(4) : TagDetector::Options{};
      o.view_threads = threads;
      detectors.push_back(MakeDetector(camera, o));
    }
    int tags = 0;
    for (int k = 0; k < 8; ++k) {
      const double azimuth = 0.6 + 0.05 * k;
      const RenderedFrame frame = renderer.Render(
          SquareWorld(1.8 - 0.1 * k, azimuth, azimuth + 0.5 + 0.05 * k), WorldFromCamera(), -1, k);
      const std::vector<Detection> one = DetectOrFail(detectors[0], frame.image);
      tags += static_cast<int>(one.size());
      for (size_t t = 1; t < detectors.size(); ++t) {
        const std::vector<Detection> got = DetectOrFail(detectors[t], frame.image);
        ASSERT_EQ(got.size(), one.size()) << "frame " << k << ", " << t + 1 << " threads";
        for (size_t j = 0; j < got.size(); ++j) {
          EXPECT_EQ(got[j].target, one[j].target);
          EXPECT_EQ(got[j].quality, one[j].quality);
          ASSERT_EQ(got[j].pixels.size(), 4u);
          for (int m = 0; m < 4; ++m) {
            EXPECT_EQ(got[j].pixels[m], one[j].pixels[m]) << "frame " << k << " corner " << m;
            EXPECT_EQ(got[j].bearings[m], one[j].bearings[m]);
            EXPECT_EQ(got[j].bearing_covariances[m], one[j].bearing_covariances[m]);
          }
        }
        const TagDetector::FrameStats &a = detectors[0].last_frame(),
                                      &b = detectors[t].last_frame();
        EXPECT_EQ(a.full_scan, b.full_scan);
        ASSERT_EQ(a.windows.size(), b.windows.size()) << "frame " << k;
        for (size_t w = 0; w < a.windows.size(); ++w) {
          EXPECT_EQ(a.windows[w].view, b.windows[w].view);
          EXPECT_EQ(a.windows[w].rect, b.windows[w].rect);
        }
      }
    }
    EXPECT_GE(tags, 8);  // the faces are seen: the comparison compares something
  }
  TagDetector::Options o;
  std::string error;
  for (const int threads : {0, 65}) {
    o.view_threads = threads;
    EXPECT_FALSE(TagDetector::Create(camera, o, &error)) << threads;
    EXPECT_NE(error.find("view_threads"), std::string::npos) << error;
  }
}

// A twin (the tables shared) searches as a detector of its own: the same
// tags to the bit, also after the detector it came from is gone, and its
// tracking is its own.
TEST(TagDetectorTwin, SameTagsAsItsOwnDetectorAndOutlivesTheOriginal) {
  const Camera camera = OmniCamera(1024, 768);
  RenderOptions render;
  render.supersampling = 1;
  render.noise_sigma = 2;
  const Renderer renderer(MakeRenderCamera(camera), render);
  const RenderedFrame frame =
      renderer.Render(SquareWorld(1.2, 0.7, 0.7 + kPi / 4), WorldFromCamera(), -1, 3);
  TagDetector::Options o;
  o.view_threads = 2;
  TagDetector reference = MakeDetector(camera, o);
  const std::vector<Detection> expected = DetectOrFail(reference, frame.image);
  ASSERT_GE(expected.size(), 2u);
  std::optional<TagDetector> twin;
  {
    std::optional<TagDetector> original = MakeDetector(camera, Tracking(10));
    DetectOrFail(*original, frame.image);  // the original tracks; the twin does not inherit it
    twin.emplace(original->Twin(TagDetector::Options{}.tracking));
  }
  for (int k = 0; k < 2; ++k) {
    const std::vector<Detection> got = DetectOrFail(*twin, frame.image);
    EXPECT_TRUE(twin->last_frame().full_scan);
    ASSERT_EQ(got.size(), expected.size());
    for (size_t j = 0; j < got.size(); ++j) {
      EXPECT_EQ(got[j].target, expected[j].target);
      for (int m = 0; m < 4; ++m) EXPECT_EQ(got[j].pixels[m], expected[j].pixels[m]);
    }
  }
}

TEST(TagDetectorTracking, InvalidOptionsSayWhy) {
  const Camera camera = OmniCamera(640, 480);
  TagDetector::Options o;
  o.tracking.full_scan_interval = 0;
  std::string error;
  EXPECT_FALSE(TagDetector::Create(camera, o, &error));
  EXPECT_NE(error.find("full_scan_interval"), std::string::npos) << error;
  o = {};
  o.tracking.margin_deg = -1;
  EXPECT_FALSE(TagDetector::Create(camera, o, &error));
  EXPECT_NE(error.find("margins"), std::string::npos) << error;
  for (const int keep_lost : {-1, 11}) {
    o = {};
    o.tracking.keep_lost = keep_lost;  // full_scan_interval 10
    EXPECT_FALSE(TagDetector::Create(camera, o, &error)) << keep_lost;
    EXPECT_NE(error.find("keep_lost"), std::string::npos) << error;
  }
  o = {};
  o.tracking.keep_lost = 10;
  EXPECT_TRUE(TagDetector::Create(camera, o, &error)) << error;
}

}  // namespace
}  // namespace corral
