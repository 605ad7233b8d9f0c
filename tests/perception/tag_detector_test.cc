// The omnidirectional tag detector against the renderer's exact corners
// (bearing error, recall and precision by range; sweeps of noise, blur and
// exposure), against the AprilTag repository's real photos with
// ground-truth corners and the official tag bitmaps, its covariance against
// a numeric Jacobian, and bad input (arrays and files).
#include "corral/perception/tag_detector.h"

#include <apriltag/apriltag.h>
#include <apriltag/common/zarray.h>

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <numbers>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <sstream>
#include <thread>

#include "perception/tag_test_scene.h"
#include "shared_data.h"

namespace corral {
namespace {

namespace fs = std::filesystem;
using namespace tag_test;

struct Band {
  double lo, hi;  // [m]
  Score score;
};

// Renders the square object at ranges 0.35..3 m (its centre; the near faces
// 0.15 m closer), 3 azimuths each (tags also
// on the seams between views), scores detection by range band and prints a
// table; returns the total.
Score RangeSweep(const Camera& camera, TagDetector& detector, const char* label,
                 std::vector<Band>* bands_out = nullptr) {
  RenderOptions render;
  const Renderer renderer(MakeRenderCamera(camera), render);
  std::vector<Band> bands = {
      {0.3, 0.55, {}}, {0.55, 1.05, {}}, {1.05, 1.75, {}}, {1.75, 2.45, {}}, {2.45, 3.05, {}}};
  const double ranges[] = {0.35, 0.45, 0.6, 0.8, 1.0, 1.3, 1.6, 2.0, 2.4, 2.7, 3.0};
  Score total;
  int k = 0;
  for (const double range : ranges) {
    for (int a = 0; a < 3; ++a, ++k) {
      const double azimuth = 2 * kPi * a / 3 + 0.37 * k;
      const double theta = 0.9 * k;
      const RenderWorld world = SquareWorld(range, azimuth, theta);
      const Eigen::Isometry3d world_from_camera = WorldFromCamera();
      const RenderedFrame frame = renderer.Render(world, world_from_camera, -1, k);
      const std::vector<Detection> tags = DetectOrFail(detector, frame.image);
      const Score s = ScoreFrame(tags, VisibleTags(frame, world_from_camera));
      std::map<int, int> per_id;
      for (const Detection& d : tags) EXPECT_EQ(++per_id[d.target], 1) << "tag " << d.target;
      for (Band& b : bands) {
        if (range >= b.lo && range < b.hi) Add(s, &b.score);
      }
      Add(s, &total);
    }
  }
  std::printf("%s %dx%d\n  range [m]   recall  precision  false ids  median [deg]  p95 [deg]\n",
              label, camera.width, camera.height);
  for (const Band& b : bands) {
    std::printf("  %.2f-%.2f   %2d/%-2d   %5.3f      %d          %.3f         %.3f\n", b.lo, b.hi,
                b.score.found, b.score.expected, Precision(b.score), b.score.false_ids,
                Percentile(b.score.errors_deg, 0.5), Percentile(b.score.errors_deg, 0.95));
  }
  std::printf("  all         %2d/%-2d   %5.3f      %d          %.3f         %.3f\n", total.found,
              total.expected, Precision(total), total.false_ids, Percentile(total.errors_deg, 0.5),
              Percentile(total.errors_deg, 0.95));
  if (bands_out) *bands_out = bands;
  return total;
}

TEST(TagDetectorRendered, BearingsWithinTargetAt1024x768) {
  const Camera camera = OmniCamera(1024, 768);
  TagDetector detector = MakeDetector(camera);
  std::vector<Band> bands;
  const Score s = RangeSweep(camera, detector, "views", &bands);
  EXPECT_EQ(s.false_ids, 0);
  EXPECT_EQ(s.correct, s.detections) << "every detection within 2 deg of its tag";
  ASSERT_GE(s.errors_deg.size(), 40u);
  EXPECT_LT(Percentile(s.errors_deg, 0.5), 0.2);
  EXPECT_LT(Percentile(s.errors_deg, 0.95), 0.5);
  EXPECT_GE(Recall(bands[0].score), 0.95);  // close, where caging needs the orientation
  EXPECT_GE(Recall(bands[1].score), 0.95);
  EXPECT_GE(Recall(bands[2].score), 0.95);
  EXPECT_GE(Recall(s), 0.8);
}

TEST(TagDetectorRendered, BearingsAt640x480) {
  const Camera camera = OmniCamera(640, 480);
  TagDetector detector = MakeDetector(camera);
  std::vector<Band> bands;
  const Score s = RangeSweep(camera, detector, "views", &bands);
  EXPECT_EQ(s.false_ids, 0);
  EXPECT_EQ(s.correct, s.detections);
  ASSERT_GE(s.errors_deg.size(), 20u);
  EXPECT_LT(Percentile(s.errors_deg, 0.5), 0.3);
  EXPECT_GE(Recall(bands[0].score), 0.9);
  EXPECT_GE(Recall(bands[1].score), 0.9);
}

// The library on the omnidirectional image itself, for comparison: the
// curved edges far from the centre cost recall and accuracy.
TEST(TagDetectorRendered, DirectOnOmniImageForComparison) {
  const Camera camera = OmniCamera(1024, 768);
  TagDetector::Options options;
  options.rectify = false;
  TagDetector detector = MakeDetector(camera, options);
  const Score s = RangeSweep(camera, detector, "direct");
  EXPECT_EQ(s.false_ids, 0);
}

TEST(TagDetectorRendered, RefinedInOriginalImageForComparison) {
  const Camera camera = OmniCamera(1024, 768);
  TagDetector::Options options;
  options.refine_corners = true;
  TagDetector detector = MakeDetector(camera, options);
  const Score s = RangeSweep(camera, detector, "views + cornerSubPix");
  EXPECT_EQ(s.false_ids, 0);
}

// One impairment of the rendered image (RenderOptions), its levels from
// mild to severe.
struct Impairment {
  const char* name;
  std::vector<double> levels;
  double holds_through;  // detection must hold at every level up to this one
  void (*apply)(double level, RenderOptions* render);
};

// Renders the same 8 scenes (ranges 0.7..2.6 m) at every level of the
// impairment, prints recall, precision and median error per level and the
// first level where detection no longer holds (recall below 90 % of the
// clean recall, a false id, or a median above 0.2 deg), and checks that it
// holds through holds_through. The last level must break it, so that the
// sweep shows where detection degrades.
void SweepImpairment(const Impairment& impairment) {
  const Camera camera = OmniCamera(1024, 768);
  TagDetector detector = MakeDetector(camera);
  const Eigen::Isometry3d world_from_camera = WorldFromCamera();
  std::printf("%s  recall  precision  false ids  median [deg]  p95 [deg]\n", impairment.name);
  std::optional<double> clean_recall, fails_at;
  bool must_hold = true;
  for (const double level : impairment.levels) {
    RenderOptions render;
    render.supersampling = 1;
    impairment.apply(level, &render);
    std::string error;
    ASSERT_TRUE(render.IsValid(&error)) << error;
    const Renderer renderer(MakeRenderCamera(camera), render);
    Score total;
    for (int k = 0; k < 8; ++k) {
      const RenderWorld world = SquareWorld(0.7 + 0.27 * k, 0.8 * k + 0.3, 0.6 * k);
      const RenderedFrame frame = renderer.Render(world, world_from_camera, -1, 17 + k);
      Add(ScoreFrame(DetectOrFail(detector, frame.image), VisibleTags(frame, world_from_camera)),
          &total);
    }
    if (!clean_recall) clean_recall = Recall(total);
    const double median = Percentile(total.errors_deg, 0.5);
    const bool holds = Recall(total) >= 0.9 * *clean_recall && total.false_ids == 0 && median < 0.2;
    if (!holds && !fails_at) fails_at = level;
    std::printf("  %6.2f  %2d/%-2d   %5.3f      %d          %.3f         %.3f%s\n", level,
                total.found, total.expected, Precision(total), total.false_ids, median,
                Percentile(total.errors_deg, 0.95), holds ? "" : "  degraded");
    EXPECT_EQ(total.false_ids, 0) << impairment.name << " " << level;
    if (must_hold) {
      EXPECT_TRUE(holds) << impairment.name << " " << level;
      EXPECT_EQ(total.correct, total.detections) << impairment.name << " " << level;
    }
    must_hold = must_hold && level != impairment.holds_through;
  }
  ASSERT_TRUE(clean_recall);
  EXPECT_GE(*clean_recall, 0.9) << "one aliased far tag may be missed (supersampling 1)";
  EXPECT_FALSE(must_hold) << "holds_through is not one of the levels";
  EXPECT_TRUE(fails_at) << impairment.name << ": the sweep never reaches a breaking level";
  if (fails_at) std::printf("  %s: detection degrades from %.2f\n", impairment.name, *fails_at);
}

TEST(TagDetectorSweep, Noise) {
  SweepImpairment({"noise sigma [grey levels]",
                   {0, 8, 16, 24, 32, 48, 64},
                   32,
                   [](double level, RenderOptions* r) { r->noise_sigma = level; }});
}

TEST(TagDetectorSweep, Blur) {
  SweepImpairment(
      {"blur sigma [px]", {0, 0.5, 1, 1.5, 2, 3}, 1, [](double level, RenderOptions* r) {
         r->blur_sigma = level;
       }});
}

// Under- and over-exposure: a gain on every channel (saturating at 255).
TEST(TagDetectorSweep, Exposure) {
  SweepImpairment({"exposure gain [1]",
                   {1, 0.5, 0.25, 0.1, 0.05, 0.03, 0.02},
                   0.1,
                   [](double level, RenderOptions* r) { r->exposure = level; }});
  SweepImpairment(
      {"exposure gain [1]", {1, 2, 4, 8, 16, 32}, 4, [](double level, RenderOptions* r) {
         r->exposure = level;
       }});
}

// Faces seen obliquely, as robots setting out to cage see the object's: the
// box 0.45..1 m away turned in 4 deg steps, each whole tag scored in its
// band of incidence (between the face's normal and the line of sight), at
// both sizes. Recall holds to 70 deg and falls beyond: the sweep shows where
// (the table it prints). At 70..80 deg the default rings find 10 of 28 at
// 640 x 480 and 18 of 28 at 1024 x 768 (with the near ring at 0.75 of the
// camera's resolution, 7 and 11). Pipeline.EveryRobotSeesATagWhereTheSampleStarts
// checks the one edge-on view the closed loop needs.
TEST(TagDetectorSweep, Incidence) {
  struct Band {
    double lo, hi;
    int expected = 0, found = 0;
  };
  for (const int width : {640, 1024}) {
    const Camera camera = OmniCamera(width, width * 3 / 4);
    TagDetector detector = MakeDetector(camera);
    RenderOptions render;
    render.supersampling = 1;
    const Renderer renderer(MakeRenderCamera(camera), render);
    const Eigen::Isometry3d world_from_camera = WorldFromCamera();
    std::vector<Band> bands = {{0, 60}, {60, 70}, {70, 75}, {75, 80}, {80, 85}};
    int seed = 0;
    for (const double range : {0.45, 0.55, 0.65, 0.8, 1.0}) {
      for (int turn = 0; turn < 24; ++turn) {
        const double azimuth = 0.4 + 2.1 * turn;
        const RenderWorld world = SquareWorld(range, azimuth, azimuth + turn * 4 * kPi / 180);
        const RenderedFrame frame = renderer.Render(world, world_from_camera, -1, ++seed);
        const std::vector<Detection> tags = DetectOrFail(detector, frame.image);
        const std::map<int, VisibleTag> visible = VisibleTags(frame, world_from_camera);
        EXPECT_EQ(ScoreFrame(tags, visible).false_ids, 0);
        for (const auto& [id, tag] : visible) {
          const Score s = ScoreFrame(tags, {{id, tag}}, 90);
          for (Band& b : bands) {
            if (tag.incidence_deg < b.lo || tag.incidence_deg >= b.hi) continue;
            ++b.expected;
            b.found += s.found;
          }
        }
      }
    }
    std::printf("%dx%d, 0.45..1 m\n  incidence [deg]  recall\n", camera.width, camera.height);
    for (const Band& b : bands) {
      std::printf("  %2.0f-%2.0f            %3d/%-3d\n", b.lo, b.hi, b.found, b.expected);
    }
    auto recall = [](const Band& b) { return b.expected ? double(b.found) / b.expected : NAN; };
    EXPECT_GE(recall(bands[0]), 0.98) << width;
    EXPECT_GE(recall(bands[1]), 0.85) << width;
    EXPECT_LT(recall(bands.back()), 0.5) << width << ": the sweep must reach where detection fails";
  }
}

// Each camera model sees the object through its views: a unified camera
// with distortion and a double sphere fisheye, both looking down.
TEST(TagDetectorRendered, EveryOmniModel) {
  UnifiedCamera<double>::Params unified;
  unified << 0.9, 340, 342, 511.2, 383.9, -0.05, 0.01, 0.0004, -0.0002;
  DoubleSphereCamera<double>::Params ds;
  ds << -0.2, 0.58, 290, 290, 511.5, 383.5;
  for (const Camera& camera : {Camera{UnifiedCamera<double>(unified), 1024, 768},
                               Camera{DoubleSphereCamera<double>(ds), 1024, 768}}) {
    SCOPED_TRACE(std::string(camera.ModelName()));
    TagDetector detector = MakeDetector(camera);
    RenderOptions render;
    render.supersampling = 1;
    const Renderer renderer(MakeRenderCamera(camera), render);
    Score total;
    for (int k = 0; k < 8; ++k) {
      const RenderWorld world = SquareWorld(0.8 + 0.17 * k, 0.8 * k, 0.7 * k + 0.2);
      const RenderedFrame frame = renderer.Render(world, WorldFromCamera(), -1, k);
      // Tags seen within 60 deg of face-on: these models resolve less near
      // the horizon than the test camera.
      Add(ScoreFrame(DetectOrFail(detector, frame.image), VisibleTags(frame, WorldFromCamera()),
                     60),
          &total);
    }
    std::printf("%s: %d/%d tags, median %.3f deg\n", std::string(camera.ModelName()).c_str(),
                total.found, total.expected, Percentile(total.errors_deg, 0.5));
    EXPECT_EQ(total.false_ids, 0);
    EXPECT_EQ(total.correct, total.detections);
    EXPECT_EQ(total.found, total.expected);
    EXPECT_GE(total.expected, 4);  // the double sphere sees less of the far floor
    EXPECT_LT(Percentile(total.errors_deg, 0.5), 0.2);
  }
}

// A forward-looking pinhole camera with strong barrel distortion: one
// undistorted view; without distortion the library runs on the image.
TEST(TagDetectorRendered, PinholeCameras) {
  for (const double k1 : {-0.3, 0.0}) {
    SCOPED_TRACE(k1);
    PinholeRadtanCamera<double>::Params p;
    p << 420, 420, 319.5, 239.5, k1, 0.08 * (k1 != 0), 0.001 * (k1 != 0), 0;
    const Camera camera{PinholeRadtanCamera<double>(p), 640, 480};
    TagDetector detector = MakeDetector(camera);
    EXPECT_EQ(detector.views().size(), k1 != 0 ? 1u : 0u);
    RenderOptions render;
    render.supersampling = 1;
    const Renderer renderer(MakeRenderCamera(camera), render);
    Score total;
    for (int k = 0; k < 3; ++k) {
      const RenderWorld world = SquareWorld(1.2 + 0.4 * k, 0, 0.3 * k - 0.3);
      // Level, looking along the world x axis from 0.3 m above the floor.
      Eigen::Isometry3d world_from_camera = Eigen::Isometry3d::Identity();
      world_from_camera.linear() << 0, 0, 1, -1, 0, 0, 0, -1, 0;
      world_from_camera.translation() << 0, 0.05 * k, 0.3;
      const RenderedFrame frame = renderer.Render(world, world_from_camera, -1, k);
      Add(ScoreFrame(DetectOrFail(detector, frame.image), VisibleTags(frame, world_from_camera)),
          &total);
    }
    EXPECT_EQ(total.false_ids, 0);
    EXPECT_EQ(total.correct, total.detections);
    EXPECT_EQ(total.found, total.expected);
    EXPECT_GE(total.expected, 3);
    EXPECT_LT(Percentile(total.errors_deg, 0.5), 0.1);
  }
}

// Detections agree with the camera model: each pixel unprojects to its
// bearing, and each covariance is rank 2, orthogonal to its bearing, with a
// spread near pixel_sigma / (the camera's angular resolution there).
TEST(TagDetectorRendered, PixelsBearingsAndCovariancesAgree) {
  const Camera camera = OmniCamera(1024, 768);
  TagDetector::Options options;
  options.pixel_sigma = 0.7;
  TagDetector detector = MakeDetector(camera, options);
  RenderOptions render;
  render.supersampling = 1;
  const Renderer renderer(MakeRenderCamera(camera), render);
  int corners = 0;
  for (int k = 0; k < 3; ++k) {
    const RenderedFrame frame =
        renderer.Render(SquareWorld(0.8 + 0.7 * k, 2.1 * k, 0.5), WorldFromCamera(), -1, k);
    for (const Detection& d : DetectOrFail(detector, frame.image)) {
      EXPECT_EQ(d.kind, Detection::Kind::kTag);
      EXPECT_EQ(d.family, "tag36h11");
      EXPECT_GE(d.quality, options.min_decision_margin);
      ASSERT_EQ(d.pixels.size(), 4u);
      ASSERT_EQ(d.bearings.size(), 4u);
      ASSERT_EQ(d.bearing_covariances.size(), 4u);
      for (int m = 0; m < 4; ++m, ++corners) {
        Eigen::Vector3d b;
        ASSERT_TRUE(camera.Unproject(d.pixels[m], &b));
        EXPECT_LT(AngleDeg(b, d.bearings[m]), 1e-3);
        EXPECT_NEAR(d.bearings[m].norm(), 1, 1e-12);
        const Eigen::Matrix3d& c = d.bearing_covariances[m];
        EXPECT_LT((c - c.transpose()).norm(), 1e-15);
        EXPECT_LT((c * d.bearings[m]).norm(), 1e-9 * c.norm());
        const Eigen::Vector3d eig = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(c).eigenvalues();
        // Numeric resolution of the camera at the pixel [pixel / rad].
        Eigen::Vector3d bu, bv;
        ASSERT_TRUE(camera.Unproject(d.pixels[m] + Eigen::Vector2d(1, 0), &bu));
        ASSERT_TRUE(camera.Unproject(d.pixels[m] + Eigen::Vector2d(0, 1), &bv));
        const double rad_per_px = 0.5 * (AngleDeg(b, bu) + AngleDeg(b, bv)) * kPi / 180;
        const double expected = options.pixel_sigma * rad_per_px;  // [rad]
        EXPECT_NEAR(eig[0], 0, 1e-9 * eig[2]);
        EXPECT_GT(std::sqrt(eig[1]), 0.3 * expected);
        EXPECT_LT(std::sqrt(eig[2]), 2.0 * expected);
      }
    }
  }
  EXPECT_GE(corners, 8);
}

// BearingCovariance against sigma^2 J J^T, J the numeric Jacobian of the
// camera's Unproject, for every model.
TEST(BearingCovarianceTest, MatchesNumericUnprojection) {
  UnifiedCamera<double>::Params unified;
  unified << 0.9, 340, 342, 511.2, 383.9, -0.05, 0.01, 0.0004, -0.0002;
  DoubleSphereCamera<double>::Params ds;
  ds << -0.2, 0.58, 290, 290, 511.5, 383.5;
  PinholeRadtanCamera<double>::Params pinhole;
  pinhole << 420, 425, 319.5, 239.5, -0.3, 0.08, 0.001, -0.002;
  for (const Camera& camera : {Camera{UnifiedCamera<double>(unified), 1024, 768},
                               Camera{DoubleSphereCamera<double>(ds), 1024, 768},
                               Camera{PinholeRadtanCamera<double>(pinhole), 640, 480}}) {
    SCOPED_TRACE(std::string(camera.ModelName()));
    for (const Eigen::Vector2d& px :
         {Eigen::Vector2d(300, 200), Eigen::Vector2d(120, 400), Eigen::Vector2d(500, 380)}) {
      Eigen::Vector3d b;
      ASSERT_TRUE(camera.Unproject(px, &b));
      Eigen::Matrix<double, 3, 2> j;
      constexpr double kH = 1e-4;  // [pixel]
      for (int i = 0; i < 2; ++i) {
        Eigen::Vector3d plus, minus;
        ASSERT_TRUE(camera.Unproject(px + kH * Eigen::Vector2d::Unit(i), &plus));
        ASSERT_TRUE(camera.Unproject(px - kH * Eigen::Vector2d::Unit(i), &minus));
        j.col(i) = (plus - minus) / (2 * kH);
      }
      const Eigen::Matrix3d numeric = 0.25 * j * j.transpose();
      Eigen::Vector2d check;
      Eigen::Matrix<double, 2, 3> d_px_d_p;
      ASSERT_TRUE(
          std::visit([&](const auto& m) { return m.Project(b, &check, &d_px_d_p); }, camera.model));
      const Eigen::Matrix3d c = BearingCovariance(b, d_px_d_p, 0.5);
      EXPECT_LT((c - numeric).norm(), 1e-5 * numeric.norm()) << c << "\n\n" << numeric;
    }
  }
}

// A tag in the overlap of two views is found in both and reported once.
TEST(TagDetectorRendered, TagInTwoViewsReportedOnce) {
  const Camera camera = OmniCamera(1024, 768);
  TagDetector detector = MakeDetector(camera);
  RenderOptions render;
  render.supersampling = 1;
  const Renderer renderer(MakeRenderCamera(camera), render);
  int raw = 0, reported = 0;
  AprilTagLibrary library = detector.library().Share();  // the library alone, same settings
  for (int k = 0; k < 8; ++k) {
    const RenderedFrame frame =
        renderer.Render(SquareWorld(1.4, 0.25 * k, 0.4 * k), WorldFromCamera(), -1, k);
    std::string error;
    const std::optional<TagDetector::Rectified> r = detector.Rectify(frame.image, &error);
    ASSERT_TRUE(r) << error;
    const std::vector<Detection> tags = DetectOrFail(detector, frame.image);
    for (size_t i = 0; i < r->views.size(); ++i) {
      const TagView& view = detector.views()[i];
      for (const LibraryTag& t : library.Detect(r->views[i], view.quad_decimate, view.refine_edges,
                                                detector.last_frame().white_black_diff)) {
        raw += t.decision_margin >= detector.options().min_decision_margin;
      }
    }
    std::map<int, int> per_id;
    for (const Detection& d : tags) EXPECT_EQ(++per_id[d.target], 1);
    const Score s = ScoreFrame(tags, VisibleTags(frame, WorldFromCamera()));
    EXPECT_EQ(s.correct, s.detections);
    reported += static_cast<int>(tags.size());
  }
  std::printf("tags found in the views: %d, reported: %d\n", raw, reported);
  EXPECT_GT(raw, reported) << "no tag fell in an overlap: the test sees no deduplication";
  EXPECT_GE(reported, 8);
}

// Each ring view finds quads at about its quad resolution: decimated at
// 1024 x 768 in the far ring (1.5), not in the near ring (its views capped at
// 143 pixel / rad at both sizes, and its quads with them), and not at 640 x
// 480; never below library.quad_decimate; quad_resolution 0 keeps the
// library's. The decimated views refine their edges, the others not (the
// defaults'). A ring's max_density caps its views' focal length.
// The grey image of a rendered frame.
cv::Mat Grey(const cv::Mat& bgr) {
  cv::Mat grey;
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  return grey;
}

// The library's level per frame is relative_white_black_diff of the spread
// of what the views see (oracle: the 1st to 99th percentile of every seen
// view pixel, not the detector's sparse samples), so it follows the
// exposure down to the library's own level.
TEST(TagDetectorTest, WhiteBlackDiffFollowsTheFramesSpread) {
  const Camera camera = OmniCamera(1024, 768);
  TagDetector detector = MakeDetector(camera);
  TagDetector::Options fixed;
  fixed.relative_white_black_diff = 0;
  fixed.library.min_white_black_diff = 9;
  TagDetector fixed_detector = MakeDetector(camera, fixed);
  int previous = 0;
  for (const double exposure : {2.0, 1.0, 0.5, 0.25, 0.1}) {
    RenderOptions render;
    render.exposure = exposure;
    render.noise_sigma = 1;
    const Renderer renderer(MakeRenderCamera(camera), render);
    const cv::Mat image =
        renderer.Render(SquareWorld(1.2, 0.7, 0.3), WorldFromCamera(), -1, 5).image;
    std::string error;
    const std::optional<TagDetector::Rectified> r = detector.Rectify(image, &error);
    ASSERT_TRUE(r) << error;
    std::vector<int> seen;  // unseen view pixels are black; the render's darkest grey is above 0
    for (const cv::Mat& view : r->views) {
      for (auto it = view.begin<uint8_t>(); it != view.end<uint8_t>(); ++it) {
        if (*it > 0) seen.push_back(*it);
      }
    }
    std::sort(seen.begin(), seen.end());
    const double spread = seen[seen.size() * 99 / 100] - seen[seen.size() / 100];
    const std::vector<Detection> tags = DetectOrFail(detector, image);
    const int level = detector.last_frame().white_black_diff;
    std::printf("exposure %.2f: spread %.0f, level %d, %zu tags\n", exposure, spread, level,
                tags.size());
    EXPECT_NEAR(level, std::max(5.0, 0.15 * spread), 1.5) << exposure;
    EXPECT_FALSE(tags.empty()) << exposure;
    if (exposure < 2) {
      EXPECT_LE(level, previous) << exposure;
    }
    previous = level;
    DetectOrFail(fixed_detector, image);
    EXPECT_EQ(fixed_detector.last_frame().white_black_diff, 9);
  }
  EXPECT_EQ(previous, 5) << "at a gain of 0.1 the library's own level";
}

// The level leaves out texture, not tags: on rendered frames at both sizes
// the default finds every tag the library's fixed level 5 finds, with the
// same corners; a tag dimmed to a tenth of the frame's spread is where it
// stops (found at the fixed level, not at 0.15).
TEST(TagDetectorRendered, TheFramesLevelKeepsEveryTagButADimOne) {
  TagDetector::Options fixed;
  fixed.relative_white_black_diff = 0;
  for (const int width : {640, 1024}) {
    const Camera camera = OmniCamera(width, width * 3 / 4);
    TagDetector relative = MakeDetector(camera), absolute = MakeDetector(camera, fixed);
    RenderOptions render;
    render.noise_sigma = 2;
    const Renderer renderer(MakeRenderCamera(camera), render);
    int compared = 0;
    for (int k = 0; k < 8; ++k) {
      const cv::Mat image =
          renderer.Render(SquareWorld(0.6 + 0.3 * k, 0.8 * k, 0.5 * k), WorldFromCamera(), -1, k)
              .image;
      const std::vector<Detection> a = DetectOrFail(relative, image),
                                   b = DetectOrFail(absolute, image);
      EXPECT_GT(relative.last_frame().white_black_diff, 5) << "the test must raise the level";
      ASSERT_EQ(a.size(), b.size()) << width << " scene " << k;
      for (size_t i = 0; i < a.size(); ++i) {
        EXPECT_EQ(a[i].target, b[i].target);
        for (int m = 0; m < 4; ++m) EXPECT_LT((a[i].pixels[m] - b[i].pixels[m]).norm(), 0.01);
        ++compared;
      }
    }
    EXPECT_GE(compared, 10) << width;
  }

  // The tag most nearly facing the camera 0.9 m away, its surroundings'
  // contrast cut to a sixth about their mean (the frame's spread stays the
  // floor's).
  const Camera camera = OmniCamera(1024, 768);
  TagDetector relative = MakeDetector(camera), absolute = MakeDetector(camera, fixed);
  RenderOptions render;
  render.noise_sigma = 1;
  const Renderer renderer(MakeRenderCamera(camera), render);
  const RenderedFrame frame =
      renderer.Render(SquareWorld(1.05, 0.3, 0.3), WorldFromCamera(), -1, 3);
  const std::map<int, VisibleTag> visible = VisibleTags(frame, WorldFromCamera());
  ASSERT_FALSE(visible.empty());
  const VisibleTag& dim = std::min_element(visible.begin(), visible.end(), [](auto& a, auto& b) {
                            return a.second.incidence_deg < b.second.incidence_deg;
                          })->second;
  std::vector<cv::Point> corners;
  for (const Eigen::Vector2d& px : dim.px) corners.emplace_back(px.x(), px.y());
  cv::Rect box = cv::boundingRect(corners);
  const int pad = std::max(box.width, box.height) / 3;
  box = cv::Rect(box.x - pad, box.y - pad, box.width + 2 * pad, box.height + 2 * pad) &
        cv::Rect(0, 0, camera.width, camera.height);
  cv::Mat grey = Grey(frame.image);
  cv::Mat part = grey(box);
  const double mean = cv::mean(part)[0];
  part.convertTo(part, CV_8U, 1.0 / 6, mean * 5 / 6);
  auto found = [&](const std::vector<Detection>& tags) {
    return std::any_of(tags.begin(), tags.end(),
                       [&](const Detection& d) { return d.target == dim.id; });
  };
  EXPECT_TRUE(found(DetectOrFail(absolute, Grey(frame.image))));
  EXPECT_TRUE(found(DetectOrFail(relative, Grey(frame.image))));
  EXPECT_TRUE(found(DetectOrFail(absolute, grey))) << "the dimmed tag is still a tag";
  EXPECT_FALSE(found(DetectOrFail(relative, grey)))
      << "level " << relative.last_frame().white_black_diff;
}

TEST(TagDetectorTest, QuadDecimationFollowsViewResolution) {
  auto decimations = [](const Camera& camera, const TagDetector::Options& options) {
    std::set<std::pair<bool, float>> near_and_decimate;
    TagDetector detector = MakeDetector(camera, options);
    for (size_t i = 0; i < detector.views().size(); ++i) {
      const TagView& view = detector.views()[i];
      EXPECT_EQ(view.refine_edges, view.quad_decimate > 1);
      near_and_decimate.insert({static_cast<int>(i) >= options.rings[0].count, view.quad_decimate});
    }
    return near_and_decimate;
  };
  using Set = std::set<std::pair<bool, float>>;
  TagDetector::Options o;
  EXPECT_EQ(decimations(OmniCamera(1024, 768), o), (Set{{false, 1.5f}, {true, 1.0f}}));
  EXPECT_EQ(decimations(OmniCamera(640, 480), o), (Set{{false, 1.0f}, {true, 1.0f}}));
  for (const int width : {640, 1024}) {
    TagDetector detector = MakeDetector(OmniCamera(width, width * 3 / 4), o);
    for (size_t i = 0; i < detector.views().size(); ++i) {
      const bool near = static_cast<int>(i) >= o.rings[0].count;
      EXPECT_EQ(detector.views()[i].fu == o.rings[1].max_density, near) << width << " view " << i;
    }
  }
  o.library.quad_decimate = 2;
  EXPECT_EQ(decimations(OmniCamera(1024, 768), o), (Set{{false, 2.0f}, {true, 2.0f}}));
  o = {};
  for (TagDetector::Options::Ring& ring : o.rings) ring.quad_resolution = 0;
  EXPECT_EQ(decimations(OmniCamera(1024, 768), o), (Set{{false, 1.0f}, {true, 1.0f}}));
}

// The default rings hold every tag whole where the header says, by geometry
// alone: a 0.15 m tag facing the camera (0.45 m up) d m away, its black
// square 0.05..0.20 m up widened by 0.01 m (the white the library needs
// beyond the edge), at every azimuth, has all four corners inside one view:
// of the far ring from 0.95 m on, of the near ring up to 1.1 m, of either
// from 0.15 m (beside the robot: 59 deg wide, down to 70 deg below).
TEST(TagDetectorTest, DefaultRingsHoldEveryTagWhole) {
  TagDetector detector = MakeDetector(OmniCamera(1024, 768));
  const TagDetector::Options o;
  ASSERT_EQ(o.rings.size(), 2u);
  const int far_views = o.rings[0].count;
  ASSERT_EQ(detector.views().size(), static_cast<size_t>(far_views + o.rings[1].count));
  auto inside = [](const TagView& v, const Eigen::Vector3d& p_cam) {
    const Eigen::Vector3d p = v.cam_from_view.transpose() * p_cam;
    if (!(p.z() > 0)) return false;
    const double u = v.fu * p.x() / p.z() + v.cu, w = v.fv * p.y() / p.z() + v.cv;
    return u >= 0 && u <= v.width - 1 && w >= 0 && w <= v.height - 1;
  };
  // Which ring holds the tag: bit 0 the far ring, bit 1 the near ring.
  auto held_by = [&](double d, double azimuth) {
    const Eigen::Vector3d centre(d * std::cos(azimuth), d * std::sin(azimuth), 0);
    const Eigen::Vector3d along(-std::sin(azimuth), std::cos(azimuth), 0);
    std::array<Eigen::Vector3d, 4> corners;
    for (int m = 0; m < 4; ++m) {
      const double s = (m & 1) ? 0.085 : -0.085, z = (m & 2) ? 0.21 : 0.04;
      corners[m] = centre + s * along + Eigen::Vector3d(0, 0, kCameraHeight - z);  // z down
    }
    int rings = 0;
    for (size_t i = 0; i < detector.views().size(); ++i) {
      if (std::all_of(corners.begin(), corners.end(),
                      [&](const Eigen::Vector3d& c) { return inside(detector.views()[i], c); })) {
        rings |= static_cast<int>(i) < far_views ? 1 : 2;
      }
    }
    return rings;
  };
  int placements = 0;
  for (double d = 0.15; d <= 3.0 + 1e-9; d += 0.05) {
    for (int a = 0; a < 720; ++a, ++placements) {
      const int rings = held_by(d, a * kPi / 360);
      ASSERT_NE(rings, 0) << d << " m at " << a / 2.0 << " deg";
      if (d >= 0.95) {
        ASSERT_TRUE(rings & 1) << d << " m at " << a / 2.0 << " deg, far ring";
      }
      if (d <= 1.1) {
        ASSERT_TRUE(rings & 2) << d << " m at " << a / 2.0 << " deg, near ring";
      }
    }
  }
  EXPECT_EQ(placements, 58 * 720);
}

// Detectors alive with the same camera and views share their resampling
// tables, those built at once on two threads too; another camera, other
// views or a pinhole image of its own build their own, and shared or not,
// they find the same tags.
TEST(TagDetectorTest, DetectorsOfOneCameraAndViewsShareTheirTables) {
  const Camera camera = OmniCamera(640, 480);
  RenderOptions render;
  render.supersampling = 1;
  const Renderer renderer(MakeRenderCamera(camera), render);
  const RenderedFrame frame = renderer.Render(SquareWorld(0.9, 0.5, 0.3), WorldFromCamera());
  std::vector<Detection> alone;
  {
    TagDetector d = MakeDetector(camera);  // the only one alive: its own tables
    alone = DetectOrFail(d, frame.image);
  }
  ASSERT_FALSE(alone.empty());

  std::optional<TagDetector> made[2];
  {
    std::jthread a([&] { made[0] = MakeDetector(camera); });
    std::jthread b([&] { made[1] = MakeDetector(camera); });
  }
  ASSERT_TRUE(made[0] && made[1]);
  EXPECT_TRUE(made[0]->SharesTablesWith(*made[1]));
  const std::vector<Detection> shared = DetectOrFail(*made[1], frame.image);
  ASSERT_EQ(shared.size(), alone.size());
  for (size_t i = 0; i < shared.size(); ++i) {
    EXPECT_EQ(shared[i].target, alone[i].target);
    EXPECT_EQ(shared[i].pixels, alone[i].pixels);
    EXPECT_EQ(shared[i].bearings, alone[i].bearings);
  }

  // The principal point 1 px over: the same views, other tables.
  Camera shifted = camera;
  UnifiedCamera<double>::Params p = std::get<UnifiedCamera<double>>(camera.model).params();
  p[3] += 1;
  shifted.model = UnifiedCamera<double>(p);
  TagDetector::Options tilted;
  tilted.rings[0].tilt_deg += 1;
  const TagDetector apart[] = {MakeDetector(shifted), MakeDetector(camera, tilted),
                               MakeDetector(OmniCamera(642, 480))};
  for (const TagDetector& d : apart) EXPECT_FALSE(made[0]->SharesTablesWith(d));
}

TEST(TagDetectorTest, DetectFrameReplacesTagsKeepsOthers) {
  const Camera camera = OmniCamera(640, 480);
  TagDetector detector = MakeDetector(camera);
  RenderOptions render;
  render.supersampling = 1;
  const Renderer renderer(MakeRenderCamera(camera), render);
  const RenderedFrame frame = renderer.Render(SquareWorld(0.9, 0.5, 0.3), WorldFromCamera());
  FrameDetections f;
  Detection collar;
  collar.kind = Detection::Kind::kCollar;
  collar.target = 7;
  Detection stale;
  stale.target = 99;
  f.detections = {collar, stale};
  std::string error;
  ASSERT_TRUE(detector.DetectFrame(frame.image, std::chrono::nanoseconds(123), 4, &f, &error))
      << error;
  EXPECT_EQ(f.stamp.count(), 123);
  EXPECT_EQ(f.observer, 4);
  ASSERT_GE(f.detections.size(), 2u);
  EXPECT_EQ(f.detections[0].kind, Detection::Kind::kCollar);
  for (size_t i = 1; i < f.detections.size(); ++i) {
    EXPECT_EQ(f.detections[i].kind, Detection::Kind::kTag);
    EXPECT_NE(f.detections[i].target, 99);
  }
  const FrameDetections before = f;
  EXPECT_FALSE(detector.DetectFrame(cv::Mat(), std::chrono::nanoseconds(5), 1, &f, &error));
  EXPECT_EQ(f.stamp, before.stamp);
  EXPECT_EQ(f.detections.size(), before.detections.size());
}

TEST(TagDetectorTest, BadImagesGiveAnErrorNotACrash) {
  const Camera camera = OmniCamera(640, 480);
  TagDetector detector = MakeDetector(camera);
  const std::pair<cv::Mat, std::string> cases[] = {
      {cv::Mat(), "empty image"},
      {cv::Mat(480, 640, CV_16UC1, cv::Scalar(1000)), "expected an 8-bit"},
      {cv::Mat(480, 640, CV_32FC3, cv::Scalar(0.5)), "expected an 8-bit"},
      {cv::Mat(480, 640, CV_8UC2, cv::Scalar(9)), "expected an 8-bit"},
      {cv::Mat(768, 1024, CV_8UC3, cv::Scalar(9)), "image is 1024x768, the camera's 640x480"},
      {cv::Mat(640, 480, CV_8UC1, cv::Scalar(9)), "image is 480x640"},
  };
  for (const auto& [image, message] : cases) {
    std::string error;
    EXPECT_FALSE(detector.Detect(image, &error));
    EXPECT_NE(error.find(message), std::string::npos) << error;
    EXPECT_FALSE(detector.Rectify(image, &error));
  }
  // Uniform grey, black, white and noise: nothing found, no error.
  cv::Mat noise(480, 640, CV_8UC1);
  cv::randu(noise, 0, 256);
  for (const cv::Mat& image :
       {cv::Mat(480, 640, CV_8UC1, cv::Scalar(128)), cv::Mat(480, 640, CV_8UC3, cv::Scalar(0)),
        cv::Mat(480, 640, CV_8UC4, cv::Scalar(255, 255, 255, 255)), noise}) {
    EXPECT_TRUE(DetectOrFail(detector, image).empty());
  }
}

// Grey, BGR, BGRA and a non-continuous region of a larger image give the
// same tags.
TEST(TagDetectorTest, ImageFormatsAgree) {
  const Camera camera = OmniCamera(640, 480);
  TagDetector detector = MakeDetector(camera);
  RenderOptions render;
  render.supersampling = 1;
  const Renderer renderer(MakeRenderCamera(camera), render);
  const cv::Mat bgr = renderer.Render(SquareWorld(0.8, 2.0, 0.2), WorldFromCamera()).image;
  cv::Mat gray, bgra;
  cv::cvtColor(bgr, gray, cv::COLOR_BGR2GRAY);
  cv::cvtColor(bgr, bgra, cv::COLOR_BGR2BGRA);
  cv::Mat big(500, 700, CV_8UC1, cv::Scalar(0));
  gray.copyTo(big(cv::Rect(30, 10, 640, 480)));
  const cv::Mat roi = big(cv::Rect(30, 10, 640, 480));
  ASSERT_FALSE(roi.isContinuous());
  const std::vector<Detection> reference = DetectOrFail(detector, bgr);
  ASSERT_FALSE(reference.empty());
  for (const cv::Mat& image : {gray, bgra, roi}) {
    const std::vector<Detection> tags = DetectOrFail(detector, image);
    ASSERT_EQ(tags.size(), reference.size());
    for (size_t i = 0; i < tags.size(); ++i) {
      EXPECT_EQ(tags[i].target, reference[i].target);
      for (int m = 0; m < 4; ++m) {
        EXPECT_LT((tags[i].pixels[m] - reference[i].pixels[m]).norm(), 1e-9);
      }
    }
  }
}

TEST(TagDetectorTest, InvalidOptionsAndCamerasSayWhy) {
  const Camera camera = OmniCamera(640, 480);
  auto refused = [&](const TagDetector::Options& options, const Camera& cam,
                     const std::string& message) {
    std::string error;
    EXPECT_FALSE(TagDetector::Create(cam, options, &error)) << message;
    EXPECT_NE(error.find(message), std::string::npos) << error;
  };
  TagDetector::Options o;
  std::string error;
  EXPECT_TRUE(o.IsValid(&error)) << error;
  o.family = "tag99h1";
  refused(o, camera, "unsupported tag family 'tag99h1'");
  o = {};
  o.family = "t36h11";  // Kalibr's spelling is for target files only
  refused(o, camera, "unsupported tag family");
  o = {};
  o.rings.clear();
  refused(o, camera, "at least one ring");
  o = {};
  o.rings[0].count = 0;
  refused(o, camera, "rings[0].count");
  o = {};
  o.rings[0].count = 4;
  o.rings[0].horizontal_fov_deg = 80;
  refused(o, camera, "rings[0].count * horizontal_fov_deg must cover 360");
  o = {};
  o.rings[1].vertical_fov_deg = 180;
  refused(o, camera, "rings[1].horizontal_fov_deg and vertical_fov_deg");
  o = {};
  o.rings[1].tilt_deg = 90;  // along the optical axis: one view
  refused(o, camera, "rings[1].count must be 1");
  o.rings[1].count = 1;
  EXPECT_TRUE(o.IsValid(&error)) << error;
  {
    TagDetector axis = MakeDetector(camera, o);  // the far ring and one view down the axis
    ASSERT_EQ(axis.views().size(), static_cast<size_t>(o.rings[0].count + 1));
    EXPECT_NEAR(axis.views().back().cam_from_view.col(2).z(), 1, 1e-12);
  }
  o = {};
  o.rings[1].phase = 1;
  refused(o, camera, "rings[1].phase");
  o = {};
  o.pixel_sigma = 0;
  refused(o, camera, "pixel_sigma");
  o = {};
  o.library.max_hamming = 4;
  refused(o, camera, "max_hamming");
  o = {};
  o.library.quad_decimate = 0.5;
  refused(o, camera, "quad_decimate");
  o = {};
  o.library.threads = 0;
  refused(o, camera, "threads");
  o = {};
  o.min_decision_margin = -1;
  refused(o, camera, "min_decision_margin");
  o = {};
  o.min_relative_margin = 1;
  refused(o, camera, "min_relative_margin");
  o = {};
  o.relative_white_black_diff = 1;
  refused(o, camera, "relative_white_black_diff");
  o.relative_white_black_diff = std::numeric_limits<double>::quiet_NaN();
  refused(o, camera, "relative_white_black_diff");
  o = {};
  o.library.min_white_black_diff = 256;
  refused(o, camera, "min_white_black_diff");
  o.library.min_white_black_diff = -1;
  refused(o, camera, "min_white_black_diff");
  o = {};
  o.rings = {o.rings[0]};
  o.rings[0].tilt_deg = -89;  // every view looks behind the camera
  refused(o, camera, "no view");
  o = {};
  o.rings[1].count = 3;  // 3 x 80 deg leaves gaps
  refused(o, camera, "rings[1].count * horizontal_fov_deg");
  o = {};
  o.rings[1].resolution = 0.1;
  refused(o, camera, "rings[1].resolution");
  o = {};
  o.rings[1].quad_resolution = -1;
  refused(o, camera, "rings[1].quad_resolution");
  o = {};
  o.rings[0].max_density = std::numeric_limits<double>::quiet_NaN();
  refused(o, camera, "rings[0].max_density");
  o.rings[0].max_density = -1;
  refused(o, camera, "rings[0].max_density");
  refused({}, Camera{camera.model, 0, 0}, "image size");
  UnifiedCamera<double>::Params p;
  p << 1, 0, 300, 320, 240, 0, 0, 0, 0;
  refused({}, Camera{UnifiedCamera<double>(p), 640, 480}, "fu");
}

const fs::path kTestData = fs::path(CORRAL_DATA_DIR) / "apriltag-testdata";
const fs::path kTagImages = fs::path(CORRAL_DATA_DIR) / "apriltag-tag-images";

#define SKIP_WITHOUT(path) CORRAL_SKIP_WITHOUT_DATA(fs::exists(path), path)

struct TruthTag {
  int id = 0;
  std::array<Eigen::Vector2d, 4> corners;  // the library's convention (pixel centres at +0.5)
};

std::vector<TruthTag> ReadTruth(const fs::path& path) {
  std::vector<TruthTag> tags;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    for (char& c : line) {
      if (c == ',' || c == '(' || c == ')') c = ' ';
    }
    std::istringstream fields(line);
    TruthTag t;
    if (!(fields >> t.id)) continue;
    for (Eigen::Vector2d& p : t.corners) fields >> p.x() >> p.y();
    if (fields) tags.push_back(t);
  }
  return tags;
}

// The library's own test photos (pinhole, no calibration: any pinhole
// without distortion runs the library on the image itself). With its
// reference settings, and with our defaults (the same quads, plus the margin
// filters), every ground-truth tag is found with its id, every corner within
// 0.2 px per coordinate (SOURCE.md: OpenCV's JPEG decoding moves corners by
// up to 0.14 px), and nothing else.
TEST(TagDetectorRealData, FindsEveryGroundTruthTag) {
  const char* const images[] = {"33369213973_9d9bb4cc96_c", "34085369442_304b6bafd9_c",
                                "34139872896_defdb2f8d9_c"};
  SKIP_WITHOUT(kTestData / (std::string(images[0]) + ".txt"));
  // test/test_detection.c: quad_decimate 1, refine_edges off, the rest the
  // library's defaults (2 bits corrected, no margin filter).
  TagDetector::Options reference;
  reference.library.quad_decimate = 1;
  reference.library.refine_edges = false;
  reference.library.max_hamming = 2;
  reference.min_decision_margin = 0;
  for (const bool defaults : {false, true}) {
    for (const char* name : images) {
      SCOPED_TRACE(std::string(name) + (defaults ? " default options" : " reference options"));
      const cv::Mat image =
          cv::imread((kTestData / (std::string(name) + ".jpg")).string(), cv::IMREAD_GRAYSCALE);
      ASSERT_FALSE(image.empty());
      PinholeRadtanCamera<double>::Params p;
      p << 600, 600, image.cols / 2.0, image.rows / 2.0, 0, 0, 0, 0;
      TagDetector detector = MakeDetector({PinholeRadtanCamera<double>(p), image.cols, image.rows},
                                          defaults ? TagDetector::Options{} : reference);
      const std::vector<TruthTag> truth = ReadTruth(kTestData / (std::string(name) + ".txt"));
      ASSERT_FALSE(truth.empty());
      const std::vector<Detection> tags = DetectOrFail(detector, image);
      EXPECT_EQ(tags.size(), truth.size());
      constexpr double kTolerance = 0.2;  // [pixel] per coordinate
      double worst = 0, min_margin = 1e9;
      for (const Detection& d : tags) min_margin = std::min(min_margin, d.quality);
      for (const TruthTag& t : truth) {
        bool found = false;
        for (const Detection& d : tags) {
          double err = 0;
          for (int m = 0; m < 4; ++m) {
            const Eigen::Vector2d lib = d.pixels[m] + Eigen::Vector2d(0.5, 0.5);
            err = std::max(err, (lib - t.corners[m]).cwiseAbs().maxCoeff());
          }
          if (d.target == t.id && err <= kTolerance) {
            found = true;
            worst = std::max(worst, err);
          }
        }
        EXPECT_TRUE(found) << "tag " << t.id << " at " << t.corners[0].transpose();
      }
      for (const Detection& d : tags) EXPECT_EQ(d.target, 0) << "every tag of the set is id 0";
      std::printf("%s %s: %zu/%zu tags, worst corner %.3f px, lowest margin %.1f\n", name,
                  defaults ? "defaults " : "reference", tags.size(), truth.size(), worst,
                  min_margin);
    }
  }
}

// Corrupt and truncated image files, decoded as `corral detect` does
// (cv::imdecode): what decodes, even partly, is detected without a crash;
// what does not is an empty image, refused with a message.
TEST(TagDetectorRealData, CorruptAndTruncatedFiles) {
  const fs::path path = kTestData / "34139872896_defdb2f8d9_c.jpg";
  SKIP_WITHOUT(path);
  std::ifstream in(path, std::ios::binary);
  const std::vector<uchar> bytes((std::istreambuf_iterator<char>(in)), {});
  ASSERT_GT(bytes.size(), 1000u);
  const cv::Mat whole = cv::imdecode(bytes, cv::IMREAD_COLOR);
  ASSERT_FALSE(whole.empty());
  PinholeRadtanCamera<double>::Params p;
  p << 600, 600, whole.cols / 2.0, whole.rows / 2.0, 0, 0, 0, 0;
  TagDetector detector = MakeDetector({PinholeRadtanCamera<double>(p), whole.cols, whole.rows});
  std::vector<std::vector<uchar>> files;
  for (const double keep : {0.0, 0.01, 0.3, 0.6, 0.95}) {
    files.emplace_back(bytes.begin(), bytes.begin() + static_cast<long>(keep * bytes.size()));
  }
  std::vector<uchar> flipped = bytes;  // bytes of the entropy-coded data overwritten
  for (size_t i = flipped.size() / 3; i < flipped.size(); i += 97) flipped[i] ^= 0x5a;
  files.push_back(flipped);
  files.push_back(std::vector<uchar>(5000, 0x42));  // not an image at all
  int decoded = 0;
  for (const std::vector<uchar>& file : files) {
    const cv::Mat image = file.empty() ? cv::Mat() : cv::imdecode(file, cv::IMREAD_COLOR);
    std::string error;
    const std::optional<std::vector<Detection>> tags = detector.Detect(image, &error);
    if (image.empty()) {
      EXPECT_FALSE(tags);
      EXPECT_EQ(error, "empty image");
      continue;
    }
    ++decoded;
    EXPECT_TRUE(tags) << error;
    for (const Detection& d : tags ? *tags : std::vector<Detection>{}) {
      EXPECT_EQ(d.target, 0) << "the photo holds only id 0";
    }
  }
  std::printf("corrupt files: %d of %zu decoded (partly), none crashed\n", decoded, files.size());
}

// The official bitmaps, one pixel per bit, with a white margin and scaled
// up by nearest neighbour: every tag36h11 id, and every id of tag25h9 and
// tag16h5, decodes as the id of its file name with hamming 0, once.
TEST(TagDetectorRealData, OfficialBitmapsDecodeWithTheirIds) {
  SKIP_WITHOUT(kTagImages / "tag36h11" / "tag36_11_00000.png");
  const struct {
    const char* family;
    const char* prefix;
    int ids;
  } sets[] = {
      {"tag36h11", "tag36_11_", 587}, {"tag25h9", "tag25_09_", 35}, {"tag16h5", "tag16_05_", 30}};
  for (const auto& set : sets) {
    SCOPED_TRACE(set.family);
    TagDetector::Options options;
    options.family = set.family;
    options.library.max_hamming = 0;
    std::optional<TagDetector> detector;
    int decoded = 0;
    for (int id = 0; id < set.ids; ++id) {
      char file[64];
      std::snprintf(file, sizeof(file), "%s%05d.png", set.prefix, id);
      const cv::Mat bits =
          cv::imread((kTagImages / set.family / file).string(), cv::IMREAD_GRAYSCALE);
      ASSERT_FALSE(bits.empty()) << file;
      cv::Mat padded, image;
      cv::copyMakeBorder(bits, padded, 2, 2, 2, 2, cv::BORDER_CONSTANT, cv::Scalar(255));
      cv::resize(padded, image, cv::Size(), 12, 12, cv::INTER_NEAREST);
      if (!detector) {
        PinholeRadtanCamera<double>::Params p;
        p << 500, 500, image.cols / 2.0, image.rows / 2.0, 0, 0, 0, 0;
        detector = MakeDetector({PinholeRadtanCamera<double>(p), image.cols, image.rows}, options);
      }
      const std::vector<Detection> tags = DetectOrFail(*detector, image);
      ASSERT_EQ(tags.size(), 1u) << file;
      EXPECT_EQ(tags[0].target, id) << file;
      EXPECT_EQ(tags[0].family, set.family);
      decoded += tags[0].target == id;
    }
    EXPECT_EQ(decoded, set.ids);
  }
}

// Libraries of one family, bits corrected and border share one decode
// table (the family the library's detector lists), whoever created it
// first, and decode on when that one is gone; another max_hamming or border
// gets a table of its own.
TEST(TagDetectorRealData, LibrariesShareTheirFamilysDecodeTable) {
  const fs::path file = kTagImages / "tag36h11" / "tag36_11_00007.png";
  SKIP_WITHOUT(file);
  const cv::Mat bits = cv::imread(file.string(), cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(bits.empty()) << file;
  cv::Mat padded, image;
  cv::copyMakeBorder(bits, padded, 2, 2, 2, 2, cv::BORDER_CONSTANT, cv::Scalar(255));
  cv::resize(padded, image, cv::Size(), 12, 12, cv::INTER_NEAREST);
  const auto family = [](AprilTagLibrary& library) {
    apriltag_family_t* f = nullptr;
    zarray_get(library.detector()->tag_families, 0, &f);
    return f;
  };
  AprilTagLibrary::Options two, one, kalibr;
  two.max_hamming = 2;
  one.max_hamming = 1;
  kalibr.max_hamming = 2;
  kalibr.border_bits = 2;
  std::string error;
  std::optional<AprilTagLibrary> first = AprilTagLibrary::Create("tag36h11", two, &error);
  ASSERT_TRUE(first) << error;
  std::optional<AprilTagLibrary> second = AprilTagLibrary::Create("t36h11", two, &error);
  std::optional<AprilTagLibrary> fewer = AprilTagLibrary::Create("tag36h11", one, &error);
  std::optional<AprilTagLibrary> wider = AprilTagLibrary::Create("tag36h11", kalibr, &error);
  ASSERT_TRUE(second && fewer && wider) << error;
  EXPECT_EQ(family(*first), family(*second));
  EXPECT_NE(family(*first), family(*fewer));
  EXPECT_NE(family(*first), family(*wider));
  first.reset();
  for (AprilTagLibrary* library : {&*second, &*fewer}) {
    const std::vector<LibraryTag> tags = library->Detect(image);
    ASSERT_EQ(tags.size(), 1u);
    EXPECT_EQ(tags[0].id, 7);
  }
}

// Without a down-looking mount the views cover the camera's whole field of
// view: every direction the camera sees, up to 10 deg inside its widest ray
// (MaxRayAngle), has a 20 deg tag around it whole in one view, checked
// independently of the ring placement: 16 directions on the tag's rim (10
// deg from the centre) must project inside one view's image. Cameras
// forward-looking fisheyes of both omni models at two resolutions, a wide
// one much narrower, and one whose principal point is far off centre.
TEST(TagDetectorViews, FieldOfViewRingsHoldEveryTagTheCameraSees) {
  UnifiedCamera<double>::Params unified;
  unified << 0.9, 340, 342, 511.2, 383.9, -0.05, 0.01, 0.0004, -0.0002;
  UnifiedCamera<double>::Params narrow;
  narrow << 0.3, 500, 500, 319.5, 239.5, 0, 0, 0, 0;
  DoubleSphereCamera<double>::Params tumvi, tumvi_512, off_centre;
  tumvi << -0.172, 0.593, 316.6, 316.5, 510.4, 514.8;
  tumvi_512 << -0.172, 0.593, 158.3, 158.3, 255.0, 256.9;
  off_centre << -0.2, 0.58, 150, 150, 250, 150;
  const Camera cameras[] = {{UnifiedCamera<double>(unified), 1024, 768},
                            {UnifiedCamera<double>(narrow), 640, 480},
                            {DoubleSphereCamera<double>(tumvi), 1024, 1024},
                            {DoubleSphereCamera<double>(tumvi_512), 512, 512},
                            {DoubleSphereCamera<double>(off_centre), 640, 360}};
  constexpr double kRim = 10 * std::numbers::pi / 180;
  for (const Camera& camera : cameras) {
    SCOPED_TRACE(std::string(camera.ModelName()) + " " + std::to_string(camera.width));
    TagDetector::Options options;
    options.rings = TagDetector::Options::FieldOfViewRings(camera);
    std::string error;
    std::optional<TagDetector> detector = TagDetector::Create(camera, options, &error);
    ASSERT_TRUE(detector) << error;
    const double widest = MaxRayAngle(camera);
    ASSERT_GT(widest, 0.5);
    int checked = 0, held = 0;
    for (int v = 0; v < camera.height; v += 16) {
      for (int u = 0; u < camera.width; u += 16) {
        Eigen::Vector3d centre;
        if (!camera.Unproject(Eigen::Vector2d(u, v), &centre)) continue;
        centre.normalize();
        if (std::acos(centre.z()) > widest - kRim) continue;
        ++checked;
        const Eigen::Matrix<double, 3, 2> t = [&] {
          const Eigen::Vector3d helper =
              std::abs(centre.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
          Eigen::Matrix<double, 3, 2> basis;
          basis.col(0) = centre.cross(helper).normalized();
          basis.col(1) = centre.cross(basis.col(0));
          return basis;
        }();
        const bool whole = std::any_of(
            detector->views().begin(), detector->views().end(), [&](const TagView& view) {
              for (int k = 0; k < 16; ++k) {
                const double a = 2 * std::numbers::pi * k / 16;
                const Eigen::Vector3d rim =
                    std::cos(kRim) * centre +
                    std::sin(kRim) * (std::cos(a) * t.col(0) + std::sin(a) * t.col(1));
                const Eigen::Vector3d p = view.cam_from_view.transpose() * rim;
                if (!(p.z() > 0)) return false;
                const double x = view.fu * p.x() / p.z() + view.cu;
                const double y = view.fv * p.y() / p.z() + view.cv;
                if (x < -0.5 || y < -0.5 || x > view.width - 0.5 || y > view.height - 0.5) {
                  return false;
                }
              }
              return true;
            });
        held += whole;
        EXPECT_TRUE(whole) << "pixel " << u << ", " << v;
        if (!whole) break;
      }
    }
    EXPECT_GT(checked, 100);
    EXPECT_EQ(held, checked);
    RecordProperty("views_" + std::to_string(camera.width),
                   static_cast<int>(detector->views().size()));
  }
}

// The mount decides: looking down at 0.45 m gives the default rings exactly,
// at another height rings whose edges move with tan t' = tan t (h - 0.125) /
// 0.325 (the higher camera sees the same tags steeper); forward, upward,
// tilted, too low or no mount known: the whole field of view.
TEST(TagDetectorViews, RingsFollowTheMount) {
  DoubleSphereCamera<double>::Params ds;
  ds << -0.2, 0.58, 290, 290, 511.5, 383.5;
  const Camera camera{DoubleSphereCamera<double>(ds), 1024, 768};
  auto same = [](const std::vector<TagDetector::Options::Ring>& a,
                 const std::vector<TagDetector::Options::Ring>& b) {
    if (a.size() != b.size()) return false;
    for (size_t i = 0; i < a.size(); ++i) {
      if (a[i].count != b[i].count || a[i].tilt_deg != b[i].tilt_deg ||
          a[i].vertical_fov_deg != b[i].vertical_fov_deg ||
          a[i].horizontal_fov_deg != b[i].horizontal_fov_deg) {
        return false;
      }
    }
    return true;
  };
  auto mount = [](double height, const Eigen::Matrix3d& rotation) {
    Eigen::Isometry3d m = Eigen::Isometry3d::Identity();
    m.linear() = rotation;
    m.translation() = Eigen::Vector3d(0, 0, height);
    return m;
  };
  const Eigen::Matrix3d down = Eigen::Vector3d(1, -1, -1).asDiagonal();
  const auto field = TagDetector::Options::FieldOfViewRings(camera);
  EXPECT_TRUE(same(RingsForMount(camera, mount(0.45, down)), TagDetector::Options::DefaultRings()));
  const auto high = RingsForMount(camera, mount(0.9, down));
  ASSERT_EQ(high.size(), 2u);
  const auto base = TagDetector::Options::DefaultRings();
  for (size_t i = 0; i < 2; ++i) {
    // The lower edge, t + V / 2 below the horizon, as the relation moves it.
    const double lower = (base[i].tilt_deg + base[i].vertical_fov_deg / 2) * std::numbers::pi / 180;
    const double expected =
        std::atan(std::tan(lower) * (0.9 - 0.125) / 0.325) * 180 / std::numbers::pi;
    EXPECT_NEAR(high[i].tilt_deg + high[i].vertical_fov_deg / 2, expected, 1e-9);
    EXPECT_GT(high[i].tilt_deg, base[i].tilt_deg);
    EXPECT_EQ(high[i].count, base[i].count);
  }
  const Eigen::Matrix3d forward =
      Eigen::AngleAxisd(std::numbers::pi / 2, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::Matrix3d tilted =
      Eigen::AngleAxisd(0.6, Eigen::Vector3d::UnitX()).toRotationMatrix() * down;
  EXPECT_TRUE(same(RingsForMount(camera, mount(0.45, forward)), field));
  EXPECT_TRUE(same(RingsForMount(camera, mount(0.45, Eigen::Matrix3d::Identity())), field));
  EXPECT_TRUE(same(RingsForMount(camera, mount(0.45, tilted)), field));
  EXPECT_TRUE(same(RingsForMount(camera, mount(0.15, down)), field));
  EXPECT_TRUE(same(RingsForMount(camera, std::nullopt), field));
  EXPECT_EQ(field.front().tilt_deg, 90);
}

}  // namespace
}  // namespace corral
