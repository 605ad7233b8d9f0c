// The collar and goal detector against the renderer's exact annotations:
// bearing and range errors, recall and precision by range band at 1024 x 768
// and 640 x 480, robustness to exposure, noise and blur, look-alike clutter,
// one detection per robot id, robots of one colour told apart by their bands
// (and not named when their bands match too), smoothing bit for bit as cv::blur's, tracking
// against the whole search and a collar appearing away from the tracks, the
// learn-colour round trip and bad input.
#include "corral/perception/collar_detector.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <numbers>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "corral/perception/mount.h"
#include "corral/sim/renderer.h"

namespace corral {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = 180 / kPi;
constexpr double kMount = 0.45;  // camera height above the robot's origin [m]

const Rgb kCollars[5] = {
    {220, 40, 40}, {40, 90, 220}, {230, 180, 30}, {40, 170, 80}, {170, 60, 200}};
const Rgb kGoal{40, 170, 60};

// The unified camera of the issue, as corral render's.
Camera OmniCamera(int w, int h) { return DownLookingOmniCamera(w, h); }

Eigen::Isometry3d WorldFromRobot(const Pose2& pose) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::AngleAxisd(pose.theta, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  t.translation() << pose.t, 0;
  return t;
}

const RenderRobot& RobotById(const RenderWorld& world, int id) {
  for (const RenderRobot& r : world.robots) {
    if (r.id == id) return r;
  }
  ADD_FAILURE() << "no robot " << id;
  return world.robots.front();
}

// Body radius at the band of a footprint: a circle's radius; for a polygon
// the mean of its in- and circumradius (the band is on its faces).
double BodyRadius(const Footprint& f) {
  if (f.kind() == Footprint::Kind::kCircle) return f.radius();
  if (f.kind() == Footprint::Kind::kPoint) return 0.05;
  double r_in = std::numeric_limits<double>::infinity(), r_out = 0;
  const auto& v = f.polygon()->vertices();
  for (size_t i = 0; i < v.size(); ++i) {
    const Vec2 a = v[i], b = v[(i + 1) % v.size()];
    r_out = std::max(r_out, a.norm());
    const Vec2 e = (b - a).normalized();
    r_in = std::min(r_in, std::abs(e.x() * a.y() - e.y() * a.x()));
  }
  return (r_in + r_out) / 2;
}

// A triangle with tags at the origin, the observer (robot 1) 0.6-1.0 m from
// it, robots 2..n at 0.3-5 m from the observer in random directions (apart
// from each other and the object), the goal disc 1-3 m away.
RenderWorld RandomWorld(std::mt19937& rng, int robots, bool polygons = true) {
  std::uniform_real_distribution<double> unit(0, 1);
  RenderWorld world;
  RenderObject object;
  object.polygon = ConvexPolygon::Regular(3, 0.25);
  object.tag_ids = {3, 7, 11};
  object.world_from_object = Pose2(0, 0, 2 * kPi * unit(rng));
  world.object = object;
  auto free_at = [&](const Vec2& p, double clearance) {
    if (p.norm() < 0.25 + clearance) return false;
    if (std::abs(p.x()) > 5.5 || std::abs(p.y()) > 5.5) return false;
    for (const RenderRobot& r : world.robots) {
      if ((r.world_from_robot.t - p).norm() < 0.1 + clearance) return false;
    }
    return true;
  };
  Vec2 observer = Vec2::Zero();
  for (int i = 0; i < robots; ++i) {
    RenderRobot r;
    r.id = i + 1;
    r.collar = kCollars[i % 5];
    r.robot_from_camera = DownLookingMount(kMount, 0);
    if (i % 3 == 2 && polygons) {
      r.footprint = Footprint::Polygon(ConvexPolygon::Regular(6, 0.1));
    } else {
      r.footprint = Footprint::Circle(i % 2 ? 0.1 : 0.08);
    }
    for (int attempt = 0; attempt < 1000; ++attempt) {
      Vec2 p;
      if (i == 0) {
        const double a = 2 * kPi * unit(rng), d = 0.6 + 0.4 * unit(rng);
        p = Vec2(d * std::cos(a), d * std::sin(a));
      } else {
        const double a = 2 * kPi * unit(rng), d = 0.3 + 4.7 * unit(rng);
        p = observer + Vec2(d * std::cos(a), d * std::sin(a));
      }
      if (free_at(p, 0.15)) {
        r.world_from_robot = Pose2(p, 2 * kPi * unit(rng));
        break;
      }
    }
    if (i == 0) observer = r.world_from_robot.t;
    world.robots.push_back(r);
  }
  for (int attempt = 0; attempt < 1000; ++attempt) {
    const double a = 2 * kPi * unit(rng), d = 1.0 + 2.0 * unit(rng);
    const Vec2 p = observer + Vec2(d * std::cos(a), d * std::sin(a));
    if (free_at(p, 0.3)) {
      world.goal = RenderGoal{p, 0.15, kGoal};
      break;
    }
  }
  return world;
}

std::vector<CollarSpec> Specs(const RenderWorld& world) {
  std::vector<CollarSpec> specs;
  for (const RenderRobot& r : world.robots) {
    CollarSpec s;
    s.robot_id = r.id;
    s.rgb = RgbColour{r.collar.r, r.collar.g, r.collar.b};
    s.z0 = r.collar_z0;
    s.z1 = r.collar_z1;
    s.body_radius = BodyRadius(r.footprint);
    specs.push_back(s);
  }
  return specs;
}

GoalSpec Goal() {
  GoalSpec g;
  g.rgb = RgbColour{kGoal.r, kGoal.g, kGoal.b};
  g.radius = 0.15;
  return g;
}

CollarDetector MakeDetector(const Camera& camera, const RenderWorld& world,
                            const CollarDetector::Options& options = {}) {
  std::string error;
  auto d = CollarDetector::Create(camera, DownLookingMount(kMount, 0), Specs(world), Goal(),
                                  options, &error);
  EXPECT_TRUE(d) << error;
  return std::move(*d);
}

// The range bands [m].
constexpr double kBands[] = {0.3, 1, 2, 3, 5};
constexpr int kNumBands = 4;

int BandOf(double range) {
  for (int b = 0; b < kNumBands; ++b) {
    if (range >= kBands[b] && range < kBands[b + 1]) return b;
  }
  return -1;
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p / 100 * (v.size() - 1) + 0.5))];
}

// Detections scored against one frame's annotations. Recall bands by the
// true range, precision bands by the detection's reported range.
struct Score {
  std::vector<double> bearing_deg, range_err, range_rel, range_z;  // matched collars
  std::vector<double> goal_bearing_deg, goal_range_err;
  int visible[kNumBands] = {}, found[kNumBands] = {};  // well-visible collars by band
  int detected[kNumBands] = {}, false_in[kNumBands] = {};
  int annotated = 0, annotated_found = 0;  // every annotated collar
  int detections = 0, false_positives = 0, wrong_id = 0;
  int goal_visible = 0, goal_found = 0;
  // The detector's rejections, summed over the frames.
  int rejected_elevation = 0, rejected_size = 0, rejected_shape = 0;

  double Recall(int band) const { return visible[band] ? double(found[band]) / visible[band] : 1; }
  double Recall() const {
    int v = 0, f = 0;
    for (int b = 0; b < kNumBands; ++b) {
      v += visible[b];
      f += found[b];
    }
    return v ? double(f) / v : 1;
  }
  double Precision() const { return detections ? 1.0 - double(false_positives) / detections : 1.0; }
  double Precision(int band) const {
    return detected[band] ? 1.0 - double(false_in[band]) / detected[band] : 1.0;
  }
  void Print(const char* title) const {
    std::printf("%s: %d detections, precision %.3f, wrong id %d, all-annotated recall %d/%d\n",
                title, detections, Precision(), wrong_id, annotated_found, annotated);
    std::printf("  bearing err [deg] median %.3f p95 %.3f max %.3f (n=%zu)\n",
                Percentile(bearing_deg, 50), Percentile(bearing_deg, 95),
                Percentile(bearing_deg, 100), bearing_deg.size());
    std::printf(
        "  range err [m] |median| %.4f p95 %.4f; relative median %.4f p95 %.4f; "
        "|err|/sigma median %.2f p95 %.2f\n",
        Percentile(range_err, 50), Percentile(range_err, 95), Percentile(range_rel, 50),
        Percentile(range_rel, 95), Percentile(range_z, 50), Percentile(range_z, 95));
    for (int b = 0; b < kNumBands; ++b) {
      std::printf("  band %.1f-%.1f m: recall %d/%d = %.3f, precision %d/%d = %.3f\n", kBands[b],
                  kBands[b + 1], found[b], visible[b], Recall(b), detected[b] - false_in[b],
                  detected[b], Precision(b));
    }
    std::printf("  goal: %d/%d, bearing err median %.3f deg, range err median %.4f m\n", goal_found,
                goal_visible, Percentile(goal_bearing_deg, 50), Percentile(goal_range_err, 50));
  }
};

// A collar counts as well visible when its band covers at least this many
// pixels (band_samples / k^2): smaller ones are mostly occluded.
constexpr double kWellVisiblePx = 25;

void Evaluate(const RenderWorld& world, int observer, const RenderedFrame& frame,
              const std::vector<Detection>& detections, int supersampling, double min_visible_px,
              Score* score) {
  const RenderRobot& me = RobotById(world, observer);
  const Eigen::Isometry3d world_from_camera =
      WorldFromRobot(me.world_from_robot) * me.robot_from_camera;
  const Eigen::Isometry3d camera_from_world = world_from_camera.inverse();
  const Vec2 eye = world_from_camera.translation().head<2>();
  std::map<int, const CollarAnnotation*> annotated;
  for (const CollarAnnotation& a : frame.collars) annotated[a.robot_id] = &a;
  std::map<int, bool> matched;
  for (const Detection& d : detections) {
    if (d.kind == Detection::Kind::kGoal) {
      if (!world.goal) {
        ++score->false_positives;
        continue;
      }
      const Eigen::Vector3d goal_in_world(world.goal->centre.x(), world.goal->centre.y(), 0);
      const Eigen::Vector3d truth = (camera_from_world * goal_in_world).normalized();
      score->goal_bearing_deg.push_back(std::acos(std::clamp(truth.dot(d.bearings[0]), -1.0, 1.0)) *
                                        kDeg);
      score->goal_range_err.push_back(std::abs(*d.range - (world.goal->centre - eye).norm()));
      ++score->goal_found;
      continue;
    }
    ++score->detections;
    const int band = BandOf(*d.range);
    if (band >= 0) ++score->detected[band];
    const auto false_positive = [&] {
      ++score->false_positives;
      if (band >= 0) ++score->false_in[band];
    };
    const auto it = annotated.find(d.target);
    if (it == annotated.end()) {
      bool exists = false;
      for (const RenderRobot& r : world.robots) exists = exists || r.id == d.target;
      if (!exists || d.target == observer) ++score->wrong_id;
      false_positive();
      continue;
    }
    const Eigen::Vector3d truth = (camera_from_world * it->second->point_in_world).normalized();
    const double err = std::acos(std::clamp(truth.dot(d.bearings[0]), -1.0, 1.0)) * kDeg;
    if (err > 5) {  // a detection of this id somewhere else: as bad as a wrong id
      false_positive();
      ++score->wrong_id;
      continue;
    }
    const double true_range = (RobotById(world, d.target).world_from_robot.t - eye).norm();
    score->bearing_deg.push_back(err);
    score->range_err.push_back(std::abs(*d.range - true_range));
    score->range_rel.push_back(std::abs(*d.range - true_range) / true_range);
    score->range_z.push_back(std::abs(*d.range - true_range) / *d.range_sigma);
    matched[d.target] = true;
  }
  for (const CollarAnnotation& a : frame.collars) {
    const double range = (RobotById(world, a.robot_id).world_from_robot.t - eye).norm();
    ++score->annotated;
    if (matched.count(a.robot_id)) ++score->annotated_found;
    const int band = BandOf(range);
    if (band < 0 || a.band_samples < min_visible_px * supersampling * supersampling) continue;
    ++score->visible[band];
    if (matched.count(a.robot_id)) ++score->found[band];
  }
  if (world.goal) {
    const double range = (world.goal->centre - eye).norm();
    if (range <= 4) ++score->goal_visible;  // the goal is never occluded for long here
  }
}

struct RunConfig {
  int frames = 6;
  int width = 1024, height = 768;
  uint64_t seed = 1;
  RenderOptions render;
};

Score RunFrames(const RunConfig& run, const CollarDetector::Options& options = {}) {
  const Camera camera = OmniCamera(run.width, run.height);
  const Renderer renderer(MakeRenderCamera(camera), run.render);
  std::mt19937 rng(static_cast<uint32_t>(run.seed));
  Score score;
  std::optional<CollarDetector> detector;
  for (int f = 0; f < run.frames; ++f) {
    const RenderWorld world = RandomWorld(rng, 5);
    if (!detector) detector = MakeDetector(camera, world, options);  // same specs every world
    const RenderedFrame frame = renderer.RenderRobotView(world, 1, run.seed * 1000 + f);
    std::vector<Detection> detections;
    std::string error;
    CollarDetectorSummary summary;
    EXPECT_TRUE(detector->Detect(frame.image, &detections, &error, &summary)) << error;
    score.rejected_elevation += summary.rejected_elevation;
    score.rejected_size += summary.rejected_size;
    score.rejected_shape += summary.rejected_shape;
    const double visible_px = kWellVisiblePx * run.width * run.height / (1024.0 * 768.0);
    Evaluate(world, 1, frame, detections, run.render.supersampling, visible_px, &score);
  }
  return score;
}

TEST(CollarDetectorTest, BearingsAndRangesMatchTheRenderer1024) {
  RunConfig run;
  run.frames = 30;
  const Score s = RunFrames(run);
  s.Print("1024x768");
  ASSERT_GE(s.bearing_deg.size(), 30u);
  EXPECT_LT(Percentile(s.bearing_deg, 50), 0.5);
  EXPECT_LT(Percentile(s.bearing_deg, 95), 1.5);
  EXPECT_LT(Percentile(s.range_rel, 50), 0.03);
  EXPECT_LT(Percentile(s.range_rel, 95), 0.12);
  EXPECT_EQ(s.wrong_id, 0);
  EXPECT_GE(s.Precision(), 0.97);
  for (int b = 0; b < kNumBands; ++b) {
    if (s.visible[b] >= 4) {
      EXPECT_GE(s.Recall(b), 0.85) << "band " << b;
    }
    if (s.detected[b] >= 4) {
      EXPECT_GE(s.Precision(b), 0.95) << "band " << b;
    }
  }
  EXPECT_GE(s.goal_found, s.goal_visible * 8 / 10);
  EXPECT_LT(Percentile(s.goal_bearing_deg, 50), 1.0);
}

TEST(CollarDetectorTest, BearingsAndRangesMatchTheRenderer640) {
  RunConfig run;
  run.frames = 24;
  run.width = 640;
  run.height = 480;
  run.seed = 2;
  const Score s = RunFrames(run);
  s.Print("640x480");
  ASSERT_GE(s.bearing_deg.size(), 30u);
  EXPECT_LT(Percentile(s.bearing_deg, 50), 0.8);
  EXPECT_LT(Percentile(s.bearing_deg, 95), 2.5);
  EXPECT_LT(Percentile(s.range_rel, 50), 0.05);
  EXPECT_EQ(s.wrong_id, 0);
  EXPECT_GE(s.Precision(), 0.95);
  for (int b = 0; b < kNumBands; ++b) {
    if (s.visible[b] >= 4) {
      EXPECT_GE(s.Recall(b), 0.75) << "band " << b;
    }
  }
}

// The closed loop's carrying pose: the observer touching the back face of the
// world test's triangle (0.2 m tall), a robot beyond its tip 0.6-0.8 m away,
// the lower part of its collar (0.15-0.22 m) hidden behind the object's top.
// Its range comes within 8 mm and 2 range_sigma of the truth, and within
// 8 mm of the range with the object gone (seen: 0.45 cm, 1.05 sigma, 0.56 cm;
// without the band's height used: 1.07 cm, 3.4 sigma, 1.26 cm).
TEST(CollarDetectorTest, ACollarHiddenFromBelowKeepsItsRange) {
  for (const auto& [w, h] : {std::pair{640, 480}, std::pair{1024, 768}}) {
    SCOPED_TRACE(std::to_string(w) + "x" + std::to_string(h));
    const Camera camera = OmniCamera(w, h);
    const Renderer renderer(MakeRenderCamera(camera), RenderOptions());
    RenderWorld world;
    RenderObject object;
    std::string error;
    object.polygon = *ConvexPolygon::Create({{0.3, 0.0}, {-0.15, 0.26}, {-0.15, -0.26}}, &error);
    world.object = object;
    RenderRobot observer, other;
    observer.id = 1;
    observer.footprint = Footprint::Circle(0.1);
    other.footprint = Footprint::Circle(0.1);
    observer.robot_from_camera = other.robot_from_camera = DownLookingMount(kMount, 0);
    observer.world_from_robot = Pose2(-0.26, 0.0, 0.0);
    other.id = 2;
    other.collar = kCollars[1];
    world.robots = {observer, other};
    CollarDetector detector = MakeDetector(camera, world);
    std::vector<double> err_cm, z, err_open_cm;
    int hidden = 0;
    for (const double x : {0.42, 0.46, 0.50, 0.54}) {
      for (const double y : {-0.12, -0.04, 0.04, 0.12}) {
        world.robots[1].world_from_robot = Pose2(x, y, 0.0);
        const double truth = (Vec2(x, y) - observer.world_from_robot.t).norm();
        std::optional<double> range[2];
        for (const bool with_object : {true, false}) {
          RenderWorld scene = world;
          if (!with_object) scene.object.reset();
          const RenderedFrame frame = renderer.RenderRobotView(scene, 1, 7);
          std::vector<Detection> detections;
          ASSERT_TRUE(detector.Detect(frame.image, &detections, &error)) << error;
          for (const Detection& d : detections) {
            if (d.kind != Detection::Kind::kCollar || d.target != 2) continue;
            range[with_object] = *d.range;
            if (with_object) z.push_back(std::abs(*d.range - truth) / *d.range_sigma);
          }
        }
        if (!range[1] || !range[0]) continue;
        ++hidden;  // found with the object and without
        err_cm.push_back(100 * std::abs(*range[1] - truth));
        err_open_cm.push_back(100 * std::abs(*range[1] - *range[0]));
      }
    }
    std::printf(
        "%dx%d: %d of 16 partly hidden collars found; range error median %.2f max %.2f cm, "
        "|err| / sigma max %.2f; against the open view max %.2f cm\n",
        w, h, hidden, Percentile(err_cm, 50), Percentile(err_cm, 100), Percentile(z, 100),
        Percentile(err_open_cm, 100));
    EXPECT_GE(hidden, 12);
    EXPECT_LT(Percentile(err_cm, 100), 0.8);
    EXPECT_LT(Percentile(z, 100), 2.0);
    EXPECT_LT(Percentile(err_open_cm, 100), 0.8);
  }
}

// Exposure, noise and blur sweeps at 1024 x 768, each axis from mild to
// severe: every level up to the axis's stated limit must hold (recall >= 0.9,
// precision >= 0.97, no wrong id, median bearing error < 0.5 deg); beyond it
// the sweep goes on to the first level that fails and prints it, so the table
// shows where detection degrades and which check (elevation, size, shape)
// rejects the blobs there.
TEST(CollarDetectorTest, ExposureNoiseBlurSweep) {
  struct Axis {
    const char* name;
    std::vector<double> levels;  // mild to severe
    double holds_to;             // the stated limit, one of the levels
    void (*apply)(double level, RenderOptions* options);
  };
  const Axis axes[] = {
      {"exposure down",
       {0.8, 0.6, 0.4, 0.3, 0.2, 0.15, 0.1},
       0.3,
       [](double l, RenderOptions* o) { o->exposure = l; }},
      {"exposure up",
       {1.25, 1.5, 2.0, 2.5, 3.0, 4.0},
       1.5,
       [](double l, RenderOptions* o) { o->exposure = l; }},
      {"noise sigma",
       {2, 4, 8, 16, 24, 32, 48},
       16,
       [](double l, RenderOptions* o) { o->noise_sigma = l; }},
      {"blur sigma",
       {0.7, 1.5, 2.0, 2.5, 3.0, 4.0, 6.0},
       2.0,
       [](double l, RenderOptions* o) { o->blur_sigma = l; }},
      // Exposure 0.6 with noise `level` and blur 1 px: a dim, soft, noisy camera.
      {"dim+blur1+noise",
       {4, 8, 12, 16, 24},
       8,
       [](double l, RenderOptions* o) {
         o->exposure = 0.6;
         o->blur_sigma = 1;
         o->noise_sigma = l;
       }},
  };
  std::printf("%-16s %6s %7s %7s %6s %8s %8s %8s %s\n", "axis", "level", "recall", "prec", "wrong",
              "med deg", "p95 deg", "rng rel", "rejected elev/size/shape");
  for (const Axis& axis : axes) {
    const size_t limit =
        std::find(axis.levels.begin(), axis.levels.end(), axis.holds_to) - axis.levels.begin();
    ASSERT_LT(limit, axis.levels.size()) << axis.name << ": the limit must be one of the levels";
    std::optional<double> failed_at;
    for (size_t i = 0; i < axis.levels.size(); ++i) {
      const double level = axis.levels[i];
      RunConfig run;
      run.frames = 6;
      run.seed = 7;
      axis.apply(level, &run.render);
      const Score s = RunFrames(run);
      const double median = Percentile(s.bearing_deg, 50);
      const bool holds = s.Recall() >= 0.9 && s.Precision() >= 0.97 && s.wrong_id == 0 &&
                         !s.bearing_deg.empty() && median < 0.5;
      std::printf("%-16s %6.2f %7.3f %7.3f %6d %8.3f %8.3f %8.4f %6d/%d/%d%s\n", axis.name, level,
                  s.Recall(), s.Precision(), s.wrong_id, median, Percentile(s.bearing_deg, 95),
                  Percentile(s.range_rel, 50), s.rejected_elevation, s.rejected_size,
                  s.rejected_shape, holds ? "" : "  FAILS");
      if (i <= limit) {
        EXPECT_TRUE(holds) << axis.name << " " << level << " is within the stated limit "
                           << axis.holds_to;
      } else if (!holds) {
        failed_at = level;
        break;
      }
    }
    if (failed_at) {
      std::printf("%-16s holds to %.2f, degrades at %.2f\n", axis.name, axis.holds_to, *failed_at);
    } else {
      std::printf("%-16s holds over the whole sweep (to %.2f)\n", axis.name, axis.levels.back());
    }
  }
}

// Look-alikes that a colour threshold alone would take for collars: walls
// and boxes in collar colours, two of them in the colours of robots in view
// (so they compete with the real collar for its id); the detector rejects
// them by size and shape and still finds every real collar where it is.
TEST(CollarDetectorTest, RejectsWallsAndBoxesOfCollarColours) {
  std::mt19937 rng(11);
  RenderWorld world = RandomWorld(rng, 4, false);
  const Vec2 eye = world.robots[0].world_from_robot.t;
  // Robot 1 (red) is the observer: nothing red is a collar it can see; robot
  // 5's purple is worn by nobody.
  world.walls.push_back({eye + Vec2(-2, 2.5), eye + Vec2(2, 2.5), 0.5, 0.05, kCollars[0]});
  world.boxes.push_back({Pose2(eye + Vec2(1.2, -1.5), 0.3), Vec2(0.15, 0.15), 0.4, kCollars[4]});
  world.boxes.push_back({Pose2(eye + Vec2(-1.5, -1.2), 0.3), Vec2(0.6, 0.08), 0.12, kCollars[0]});
  world.boxes.push_back({Pose2(eye + Vec2(2.2, 0.6), 0.5), Vec2(0.25, 0.25), 0.35, kCollars[1]});
  world.walls.push_back({eye + Vec2(-3.2, -1.5), eye + Vec2(-3.2, 0.5), 0.3, 0.05, kCollars[2]});
  const Camera camera = OmniCamera(1024, 768);
  const Renderer renderer(MakeRenderCamera(camera), RenderOptions{});
  std::vector<CollarSpec> specs = Specs(world);
  CollarSpec purple;
  purple.robot_id = 5;
  purple.rgb = RgbColour{kCollars[4].r, kCollars[4].g, kCollars[4].b};
  specs.push_back(purple);
  std::string error;
  auto detector =
      CollarDetector::Create(camera, DownLookingMount(kMount, 0), specs, Goal(), {}, &error);
  ASSERT_TRUE(detector) << error;
  const RenderedFrame frame = renderer.RenderRobotView(world, 1);
  std::vector<Detection> detections;
  CollarDetectorSummary summary;
  ASSERT_TRUE(detector->Detect(frame.image, &detections, &error, &summary)) << error;
  std::printf("%s\n", summary.BriefReport().c_str());
  Score s;
  Evaluate(world, 1, frame, detections, 2, kWellVisiblePx, &s);
  for (const Detection& d : detections) {
    EXPECT_NE(d.target, 1) << "the red wall or box taken for robot 1";
    EXPECT_NE(d.target, 5) << "the purple box taken for robot 5";
  }
  EXPECT_EQ(s.wrong_id, 0);
  EXPECT_EQ(s.false_positives, 0);
  EXPECT_EQ(s.annotated_found, s.annotated);
  EXPECT_GE(s.annotated, 2);
  EXPECT_GE(summary.rejected_size + summary.rejected_shape + summary.rejected_elevation, 4);
}

// Two robots wearing the same colour: one detection for the id, never two,
// and it is the nearer (larger) one.
TEST(CollarDetectorTest, OneDetectionPerRobotId) {
  RenderWorld world;
  for (int i = 0; i < 3; ++i) {
    RenderRobot r;
    r.id = i + 1;
    r.footprint = Footprint::Circle(0.09);
    r.collar = i == 0 ? kCollars[0] : kCollars[1];
    r.robot_from_camera = DownLookingMount(kMount, 0);
    world.robots.push_back(r);
  }
  world.robots[1].world_from_robot = Pose2(1.2, 0.3, 0);
  world.robots[2].world_from_robot = Pose2(-2.5, -1.0, 0);
  const Camera camera = OmniCamera(1024, 768);
  const Renderer renderer(MakeRenderCamera(camera), RenderOptions{});
  std::vector<CollarSpec> specs = Specs(world);
  specs[2].rgb = RgbColour{kCollars[2].r, kCollars[2].g, kCollars[2].b};  // robot 3's spec: yellow
  std::string error;
  auto detector =
      CollarDetector::Create(camera, DownLookingMount(kMount, 0), specs, std::nullopt, {}, &error);
  ASSERT_TRUE(detector) << error;
  const RenderedFrame frame = renderer.RenderRobotView(world, 1);
  ASSERT_EQ(frame.collars.size(), 2u);
  std::vector<Detection> detections;
  CollarDetectorSummary summary;
  ASSERT_TRUE(detector->Detect(frame.image, &detections, &error, &summary)) << error;
  ASSERT_EQ(detections.size(), 1u) << summary.BriefReport();
  EXPECT_EQ(detections[0].target, 2);
  EXPECT_EQ(summary.duplicates, 1);
  EXPECT_NEAR(*detections[0].range, 1.2 * std::hypot(1.0, 0.25), 0.03);
}

// Ten robots wearing five colours, each colour twice: once on the default
// band (0.15-0.22 m) and once on the team files' top band (0.16-0.30 m,
// whose angular height over its depression is 2.4 times the default's), in
// `frames` random worlds seen at `width` x 3/4 width. Scored against the
// renderer's annotations: a blob named after its colour twin lies more than
// 5 degrees off that twin's bearing (a wrong id).
Score TwinsByBand(int width, int frames, int* other_band) {
  const Camera camera = OmniCamera(width, width * 3 / 4);
  const Renderer renderer(MakeRenderCamera(camera), RenderOptions{});
  std::mt19937 rng(11);
  Score score;
  *other_band = 0;
  std::optional<CollarDetector> detector;
  for (int f = 0; f < frames; ++f) {
    RenderWorld world = RandomWorld(rng, 10, false);
    for (size_t i = 5; i < world.robots.size(); ++i) {
      world.robots[i].collar_z0 = 0.16;
      world.robots[i].collar_z1 = 0.30;
    }
    if (!detector) detector = MakeDetector(camera, world);
    const RenderedFrame frame = renderer.RenderRobotView(world, 1, 700 + f);
    std::vector<Detection> detections;
    std::string error;
    CollarDetectorSummary summary;
    EXPECT_TRUE(detector->Detect(frame.image, &detections, &error, &summary)) << error;
    *other_band += summary.other_band;
    Evaluate(world, 1, frame, detections, 1,
             kWellVisiblePx * width * width * 3 / 4 / (1024.0 * 768), &score);
  }
  return score;
}

TEST(CollarDetectorTest, RobotsOfOneColourAreToldApartByTheirBands) {
  int other_band = 0;
  const Score score = TwinsByBand(640, 16, &other_band);
  score.Print("10 robots, 5 colours x 2 bands, 640x480");
  std::printf("  blobs left to another band: %d\n", other_band);
  EXPECT_GT(other_band, 0);  // the twins were seen, and each blob went to one band only
  EXPECT_EQ(score.wrong_id, 0);
  EXPECT_GE(score.Precision(), 0.95);
  EXPECT_GE(score.Recall(), 0.75);
}

// At 320x240 the top band is 3-5 px tall beyond 3 m, seen a pixel thinner
// than predicted (its edge pixels fall outside the colour range): the band
// decision must not take it for the default band's 1-2 px.
TEST(CollarDetectorTest, RobotsOfOneColourAreToldApartByTheirBandsAt320) {
  int other_band = 0;
  const Score score = TwinsByBand(320, 40, &other_band);
  score.Print("10 robots, 5 colours x 2 bands, 320x240");
  std::printf("  blobs left to another band: %d\n", other_band);
  EXPECT_GT(other_band, 0);
  // A top band hidden from below by a nearer robot, its upper strip left, is
  // the default band to any detector: at most one such wrong id here.
  EXPECT_LE(score.wrong_id, 1);
  EXPECT_GE(score.Precision(), 0.99);
  EXPECT_GE(score.Recall(), 0.6);
}

// Two robots of one colour and one band are one robot to the detector: a
// blob both explain equally names neither.
TEST(CollarDetectorTest, RobotsWhoseCollarsMatchInColourAndBandAreNotNamed) {
  RenderWorld world;
  for (int i = 0; i < 2; ++i) {
    RenderRobot r;
    r.id = i + 1;
    r.footprint = Footprint::Circle(0.09);
    r.collar = kCollars[i];
    r.robot_from_camera = DownLookingMount(kMount, 0);
    world.robots.push_back(r);
  }
  world.robots[1].world_from_robot = Pose2(1.2, 0.3, 0);
  const Camera camera = OmniCamera(640, 480);
  const Renderer renderer(MakeRenderCamera(camera), RenderOptions{});
  const RenderedFrame frame = renderer.RenderRobotView(world, 1);
  ASSERT_EQ(frame.collars.size(), 1u);
  std::vector<Detection> detections;
  std::string error;
  CollarDetectorSummary summary;
  std::vector<CollarSpec> specs = Specs(world);
  specs.push_back(specs[1]);  // robot 3, out of sight, wears robot 2's collar
  specs[2].robot_id = 3;
  auto twins =
      CollarDetector::Create(camera, DownLookingMount(kMount, 0), specs, std::nullopt, {}, &error);
  ASSERT_TRUE(twins) << error;
  ASSERT_TRUE(twins->Detect(frame.image, &detections, &error, &summary)) << error;
  EXPECT_TRUE(detections.empty()) << summary.BriefReport();
  EXPECT_EQ(summary.other_band, 2);  // robot 2's blob, refused as robot 2 and as robot 3
  // Robot 3 on the top band: robot 2's blob is robot 2's again.
  specs[2].z0 = 0.16;
  specs[2].z1 = 0.30;
  auto apart =
      CollarDetector::Create(camera, DownLookingMount(kMount, 0), specs, std::nullopt, {}, &error);
  ASSERT_TRUE(apart) << error;
  ASSERT_TRUE(apart->Detect(frame.image, &detections, &error, &summary)) << error;
  ASSERT_EQ(detections.size(), 1u) << summary.BriefReport();
  EXPECT_EQ(detections[0].target, 2);
  EXPECT_NEAR(*detections[0].range, 1.2 * std::hypot(1.0, 0.25), 0.05);
}

// Every detection is well formed: unit bearings, rank-2 covariances
// orthogonal to them, a pixel that unprojects to the bearing, positive sigmas;
// a view into a larger image (rows not contiguous) gives the same detections.
TEST(CollarDetectorTest, DetectionsAreWellFormed) {
  std::mt19937 rng(5);
  const RenderWorld world = RandomWorld(rng, 5);
  const Camera camera = OmniCamera(1024, 768);
  const Renderer renderer(MakeRenderCamera(camera), RenderOptions{});
  CollarDetector detector = MakeDetector(camera, world);
  const RenderedFrame frame = renderer.RenderRobotView(world, 1);
  std::vector<Detection> detections;
  std::string error;
  ASSERT_TRUE(detector.Detect(frame.image, &detections, &error)) << error;
  ASSERT_GE(detections.size(), 3u);
  for (const Detection& d : detections) {
    ASSERT_EQ(d.pixels.size(), 1u);
    ASSERT_EQ(d.bearings.size(), 1u);
    ASSERT_EQ(d.bearing_covariances.size(), 1u);
    EXPECT_EQ(d.kind == Detection::Kind::kGoal, d.target == 0);
    EXPECT_NEAR(d.bearings[0].norm(), 1, 1e-12);
    const Eigen::Matrix3d& c = d.bearing_covariances[0];
    EXPECT_LT((c * d.bearings[0]).norm(), 1e-12);
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(c);
    EXPECT_LT(std::abs(eig.eigenvalues()[0]), 1e-15);
    EXPECT_GT(eig.eigenvalues()[1], 0);
    Eigen::Vector3d b;
    ASSERT_TRUE(camera.Unproject(d.pixels[0], &b));
    EXPECT_LT(std::acos(std::min(1.0, b.dot(d.bearings[0]))), 1e-6);
    ASSERT_TRUE(d.range && d.range_sigma);
    EXPECT_GT(*d.range_sigma, 0);
    EXPECT_GT(d.quality, 0);
  }
  cv::Mat padded(frame.image.rows + 10, frame.image.cols + 20, CV_8UC3, cv::Scalar(0, 0, 255));
  const cv::Mat view = padded(cv::Rect(7, 3, frame.image.cols, frame.image.rows));
  frame.image.copyTo(view);
  ASSERT_FALSE(view.isContinuous());
  std::vector<Detection> again;
  ASSERT_TRUE(detector.Detect(view, &again, &error)) << error;
  ASSERT_EQ(again.size(), detections.size());
  for (size_t i = 0; i < again.size(); ++i) {
    EXPECT_EQ(again[i].target, detections[i].target);
    EXPECT_EQ(again[i].bearings[0], detections[i].bearings[0]);
  }
}

// Detect smooths only the pixels it classifies, with its own box filter. The
// oracle is the pipeline before that: cv::blur of the whole frame, then the
// same classification unsmoothed (smoothing_px = 0). Every detection and count
// must agree bit for bit, on noisy frames at several exposures and sizes.
TEST(CollarDetectorTest, SmoothingMatchesCvBlurBitForBit) {
  struct Case {
    int width, height;
    double exposure, noise_sigma, blur_sigma;
    int smoothing_px;
  };
  const Case cases[] = {{1024, 768, 1.0, 2, 0.7, 1}, {1024, 768, 0.6, 4, 1.0, 1},
                        {1024, 768, 1.4, 3, 0.5, 1}, {640, 480, 0.8, 2, 0.7, 1},
                        {1024, 768, 1.0, 3, 0.7, 2}, {640, 480, 1.0, 2, 0.7, 5}};
  std::mt19937 rng(31);
  int compared = 0;
  for (const Case& c : cases) {
    SCOPED_TRACE(testing::Message()
                 << c.width << "x" << c.height << " exposure " << c.exposure << " noise "
                 << c.noise_sigma << " smoothing " << c.smoothing_px);
    const Camera camera = OmniCamera(c.width, c.height);
    RenderOptions render;
    render.exposure = c.exposure;
    render.noise_sigma = c.noise_sigma;
    render.blur_sigma = c.blur_sigma;
    const Renderer renderer(MakeRenderCamera(camera), render);
    CollarDetector::Options smooth, raw;
    smooth.smoothing_px = c.smoothing_px;
    raw.smoothing_px = 0;
    std::optional<CollarDetector> detector, oracle;
    for (int f = 0; f < 3; ++f) {
      const RenderWorld world = RandomWorld(rng, 6);
      if (!detector) {  // same specs every world
        detector = MakeDetector(camera, world, smooth);
        oracle = MakeDetector(camera, world, raw);
      }
      const RenderedFrame frame = renderer.RenderRobotView(world, 1, 500 + f);
      cv::Mat blurred;
      const int k = 2 * c.smoothing_px + 1;
      cv::blur(frame.image, blurred, cv::Size(k, k), cv::Point(-1, -1), cv::BORDER_REPLICATE);
      std::vector<Detection> got, want;
      CollarDetectorSummary got_sum, want_sum;
      std::string error;
      ASSERT_TRUE(detector->Detect(frame.image, &got, &error, &got_sum)) << error;
      ASSERT_TRUE(oracle->Detect(blurred, &want, &error, &want_sum)) << error;
      EXPECT_EQ(got_sum.BriefReport(), want_sum.BriefReport());
      ASSERT_EQ(got.size(), want.size());
      for (size_t i = 0; i < got.size(); ++i) {
        EXPECT_EQ(got[i].kind, want[i].kind);
        EXPECT_EQ(got[i].target, want[i].target);
        EXPECT_EQ(got[i].pixels, want[i].pixels);
        EXPECT_EQ(got[i].bearings, want[i].bearings);
        EXPECT_EQ(got[i].bearing_covariances, want[i].bearing_covariances);
        EXPECT_EQ(got[i].range, want[i].range);
        EXPECT_EQ(got[i].range_sigma, want[i].range_sigma);
        EXPECT_EQ(got[i].quality, want[i].quality);
      }
      compared += static_cast<int>(got.size());
    }
  }
  EXPECT_GE(compared, 50);
}

// --learn-colour: learn each collar's HSV box from a labelled pixel rectangle
// around its annotated centre in one frame, then detect in other worlds at
// another exposure with the learned boxes alone.
TEST(CollarDetectorTest, LearnColourRoundTrip) {
  std::mt19937 rng(21);
  const Camera camera = OmniCamera(1024, 768);
  const Renderer renderer(MakeRenderCamera(camera), RenderOptions{});
  std::map<int, HsvBounds> learned;
  for (int attempt = 0; attempt < 10 && learned.size() < 4; ++attempt) {
    const RenderWorld world = RandomWorld(rng, 5);
    const RenderedFrame frame = renderer.RenderRobotView(world, 1);
    for (const CollarAnnotation& a : frame.collars) {
      if (learned.count(a.robot_id) || a.band_samples < 4 * 150) continue;
      const cv::Rect region(static_cast<int>(a.px.x()) - 5, static_cast<int>(a.px.y()) - 5, 11, 11);
      std::string error;
      const auto hsv = LearnColour(frame.image, region, {}, &error);
      ASSERT_TRUE(hsv) << "robot " << a.robot_id << ": " << error;
      const Rgb& c = RobotById(world, a.robot_id).collar;
      const Eigen::Vector3d ref = RgbToHsv({c.r, c.g, c.b});
      EXPECT_TRUE(hsv->Contains(ref[0], ref[1], 0.5)) << "robot " << a.robot_id;
      const double span =
          hsv->h_min <= hsv->h_max ? hsv->h_max - hsv->h_min : hsv->h_max + 360 - hsv->h_min;
      EXPECT_LT(span, 30) << "robot " << a.robot_id;
      std::printf("robot %d learned h [%.1f, %.1f] s >= %.2f v >= %.2f\n", a.robot_id, hsv->h_min,
                  hsv->h_max, hsv->s_min, hsv->v_min);
      learned[a.robot_id] = *hsv;
    }
  }
  ASSERT_EQ(learned.size(), 4u);
  RenderOptions dim;
  dim.exposure = 0.75;
  dim.noise_sigma = 2;
  const Renderer dim_renderer(MakeRenderCamera(camera), dim);
  Score s;
  for (int f = 0; f < 4; ++f) {
    const RenderWorld world = RandomWorld(rng, 5);
    std::vector<CollarSpec> specs = Specs(world);
    for (CollarSpec& spec : specs) {
      spec.rgb.reset();
      spec.hsv = learned.count(spec.robot_id) ? learned[spec.robot_id]
                                              : HsvBounds{350, 10, 0.5, 1, 0.1, 1};
    }
    std::string error;
    auto detector =
        CollarDetector::Create(camera, DownLookingMount(kMount, 0), specs, Goal(), {}, &error);
    ASSERT_TRUE(detector) << error;
    const RenderedFrame frame = dim_renderer.RenderRobotView(world, 1, f);
    std::vector<Detection> detections;
    ASSERT_TRUE(detector->Detect(frame.image, &detections, &error)) << error;
    Evaluate(world, 1, frame, detections, 2, kWellVisiblePx, &s);
  }
  s.Print("learned colours");
  int visible = 0, found = 0;
  for (int b = 0; b < kNumBands; ++b) {
    visible += s.visible[b];
    found += s.found[b];
  }
  EXPECT_GE(found, visible * 9 / 10);
  EXPECT_EQ(s.wrong_id, 0);
  EXPECT_LT(Percentile(s.bearing_deg, 50), 0.5);
}

TEST(CollarDetectorTest, LearnColourRejectsBadRegions) {
  const cv::Mat grey(100, 100, CV_8UC3, cv::Scalar(120, 120, 120));
  std::string error;
  EXPECT_FALSE(LearnColour(grey, cv::Rect(10, 10, 20, 20), {}, &error));
  EXPECT_NE(error.find("saturated"), std::string::npos) << error;
  EXPECT_FALSE(LearnColour(grey, cv::Rect(200, 200, 20, 20), {}, &error));
  EXPECT_NE(error.find("outside"), std::string::npos) << error;
  EXPECT_FALSE(LearnColour(cv::Mat(), cv::Rect(0, 0, 5, 5), {}, &error));
  EXPECT_FALSE(LearnColour(grey, cv::Mat(50, 50, CV_8UC1, cv::Scalar(255)), {}, &error));
  EXPECT_NE(error.find("mask"), std::string::npos) << error;
  const cv::Mat one_channel(100, 100, CV_8UC1, cv::Scalar(0));
  EXPECT_FALSE(LearnColour(one_channel, cv::Rect(0, 0, 5, 5), {}, &error));
  // A red patch: hue near 0 wraps; the box must wrap too.
  cv::Mat red(40, 40, CV_8UC3, cv::Scalar(40, 40, 220));
  red(cv::Rect(0, 0, 20, 40)).setTo(cv::Scalar(60, 30, 210));  // slightly bluish red, hue ~356
  const auto hsv = LearnColour(red, cv::Rect(0, 0, 40, 40), {}, &error);
  ASSERT_TRUE(hsv) << error;
  EXPECT_GT(hsv->h_min, hsv->h_max);
  EXPECT_TRUE(hsv->Contains(0, 0.8, 0.8));
  EXPECT_TRUE(hsv->Contains(355, 0.8, 0.8));
  EXPECT_FALSE(hsv->Contains(30, 0.8, 0.8));
}

TEST(CollarDetectorTest, BadImagesGiveClearErrors) {
  const Camera camera = OmniCamera(640, 480);
  std::mt19937 rng(3);
  CollarDetector detector = MakeDetector(camera, RandomWorld(rng, 3));
  std::vector<Detection> detections{Detection{}};
  std::string error;
  auto expect_error = [&](const cv::Mat& image, const char* word) {
    error.clear();
    EXPECT_FALSE(detector.Detect(image, &detections, &error));
    EXPECT_NE(error.find(word), std::string::npos) << error;
    EXPECT_TRUE(detections.empty());
  };
  expect_error(cv::Mat(), "empty");
  expect_error(cv::Mat(480, 640, CV_8UC1, cv::Scalar(0)), "grey");
  expect_error(cv::Mat(480, 640, CV_8UC4, cv::Scalar(0)), "3 channels");
  expect_error(cv::Mat(480, 640, CV_16UC3, cv::Scalar(0)), "8-bit");
  expect_error(cv::Mat(768, 1024, CV_8UC3, cv::Scalar(0)), "640 x 480");
  // Grey only: a monochrome frame stored as BGR (a ramp, a uniform grey, black).
  cv::Mat ramp(480, 640, CV_8UC3);
  for (int y = 0; y < ramp.rows; ++y) {
    for (int x = 0; x < ramp.cols; ++x) ramp.at<cv::Vec3b>(y, x) = cv::Vec3b::all((x + y) % 256);
  }
  expect_error(ramp, "grey only");
  expect_error(cv::Mat(480, 640, CV_8UC3, cv::Scalar::all(128)), "grey only");
  expect_error(cv::Mat(480, 640, CV_8UC3, cv::Scalar(0)), "grey only");
  EXPECT_FALSE(detector.Detect(ramp, nullptr, &error));
  EXPECT_NE(error.find("null"), std::string::npos) << error;
  // Degenerate but valid colour images: nothing to find, no crash. One
  // coloured pixel makes a grey frame a colour one.
  ramp.at<cv::Vec3b>(479, 639) = cv::Vec3b(0, 0, 255);
  EXPECT_TRUE(detector.Detect(ramp, &detections, &error)) << error;
  EXPECT_TRUE(detections.empty());
  CollarDetectorSummary summary;
  EXPECT_TRUE(detector.Detect(cv::Mat(480, 640, CV_8UC3, cv::Scalar(40, 40, 220)), &detections,
                              &error, &summary));
  EXPECT_TRUE(detections.empty()) << summary.BriefReport();
  cv::Mat noise(480, 640, CV_8UC3);
  cv::randu(noise, cv::Scalar::all(0), cv::Scalar::all(256));
  EXPECT_TRUE(detector.Detect(noise, &detections, &error, &summary));
  EXPECT_TRUE(detections.empty()) << summary.BriefReport();
}

TEST(CollarDetectorTest, BadSpecsGiveClearErrors) {
  const Camera camera = OmniCamera(640, 480);
  const Eigen::Isometry3d mount = DownLookingMount(kMount, 0);
  CollarSpec good;
  good.robot_id = 2;
  good.rgb = RgbColour{40, 90, 220};
  auto expect_error = [&](std::vector<CollarSpec> specs, std::optional<GoalSpec> goal,
                          const CollarDetector::Options& options, const Camera& cam,
                          const Eigen::Isometry3d& robot_from_camera, const char* word) {
    std::string error;
    EXPECT_FALSE(CollarDetector::Create(cam, robot_from_camera, specs, goal, options, &error));
    EXPECT_NE(error.find(word), std::string::npos) << error;
  };
  const CollarDetector::Options options;
  CollarSpec s = good;
  s.z0 = std::nan("");
  expect_error({s}, {}, options, camera, mount, "finite");
  s = good;
  s.body_radius = 0;
  expect_error({s}, {}, options, camera, mount, "body_radius");
  s = good;
  s.z1 = 0.5;
  expect_error({s}, {}, options, camera, mount, "below the camera");
  s = good;
  s.z0 = 0.3;
  s.z1 = 0.2;
  expect_error({s}, {}, options, camera, mount, "z0 < z1");
  s = good;
  s.rgb = RgbColour{128, 128, 120};
  expect_error({s}, {}, options, camera, mount, "saturat");
  s = good;
  s.rgb.reset();
  expect_error({s}, {}, options, camera, mount, "needs a colour");
  s = good;
  s.hsv = HsvBounds{std::nan(""), 20, 0.5, 1, 0.1, 1};
  expect_error({s}, {}, options, camera, mount, "hsv");
  expect_error({good, good}, {}, options, camera, mount, "twice");
  expect_error({}, {}, options, camera, mount, "nothing to detect");
  GoalSpec goal = Goal();
  goal.radius = std::nan("");
  expect_error({good}, goal, options, camera, mount, "goal");
  CollarDetector::Options bad = options;
  bad.min_range = 6;
  expect_error({good}, {}, bad, camera, mount, "min_range");
  bad = options;
  bad.hue_tolerance = std::nan("");
  expect_error({good}, {}, bad, camera, mount, "finite");
  Camera sizeless = camera;
  sizeless.width = 0;
  expect_error({good}, {}, options, sizeless, mount, "size");
  Eigen::Isometry3d scaled = mount;
  scaled.linear() *= 2;
  expect_error({good}, {}, options, camera, scaled, "rigid");
  expect_error({good}, {}, options, camera, DownLookingMount(-0.2, 0), "above the floor");
  bad = options;
  bad.tracking.full_scan_interval = 0;
  expect_error({good}, {}, bad, camera, mount, "full_scan_interval");
  bad = options;
  bad.tracking.margin_deg = std::nan("");
  expect_error({good}, {}, bad, camera, mount, "margin_deg");
}

// A world that moves: every robot but the observer drives 2 cm and turns
// 0.1 rad a frame, the observer turns 0.05 rad (3 deg) a frame, as a team
// at 0.2 m/s and 10 Hz does.
RenderWorld MovedWorld(const RenderWorld& start, int frame) {
  RenderWorld world = start;
  for (RenderRobot& r : world.robots) {
    if (r.id == 1) {
      r.world_from_robot.theta += 0.05 * frame;
      continue;
    }
    const double heading = 0.9 * r.id;
    r.world_from_robot.t += 0.02 * frame * Vec2(std::cos(heading), std::sin(heading));
    r.world_from_robot.theta += 0.1 * frame;
  }
  return world;
}

void ExpectSameDetection(const Detection& got, const Detection& want) {
  EXPECT_EQ(got.kind, want.kind);
  EXPECT_EQ(got.target, want.target);
  EXPECT_EQ(got.pixels, want.pixels);
  EXPECT_EQ(got.bearings, want.bearings);
  EXPECT_EQ(got.bearing_covariances, want.bearing_covariances);
  EXPECT_EQ(got.range, want.range);
  EXPECT_EQ(got.range_sigma, want.range_sigma);
  EXPECT_EQ(got.quality, want.quality);
}

// The oracle of a tracked search is the whole search itself, on every frame
// of moving sequences: each detection of the tracked detector is the whole
// search's of the same target bit for bit, and the tracked detector misses
// only targets it did not detect the frame before (appearing ones, found by
// its next whole search), while most frames are searched in windows alone.
TEST(CollarDetectorTest, TrackedSearchFindsWhatTheWholeSearchFinds) {
  const Camera camera = OmniCamera(1024, 768);
  RenderOptions render;
  render.noise_sigma = 2;
  render.blur_sigma = 0.7;
  const Renderer renderer(MakeRenderCamera(camera), render);
  CollarDetector::Options tracked_options;
  tracked_options.tracking.enabled = true;
  int compared = 0, windowed = 0, frames = 0, appearing = 0;
  for (const uint32_t seed : {41u, 42u, 43u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937 rng(seed);
    const RenderWorld start = RandomWorld(rng, 6);
    CollarDetector tracked = MakeDetector(camera, start, tracked_options);
    CollarDetector whole = MakeDetector(camera, start);
    std::map<int, int> before;  // target -> frames since the tracked detector last had it
    for (int f = 0; f < 25; ++f) {
      SCOPED_TRACE("frame " + std::to_string(f));
      const RenderedFrame frame = renderer.RenderRobotView(MovedWorld(start, f), 1, 900 + f);
      std::vector<Detection> got, want;
      CollarDetectorSummary summary;
      std::string error;
      ASSERT_TRUE(tracked.Detect(frame.image, &got, &error, &summary)) << error;
      ASSERT_TRUE(whole.Detect(frame.image, &want, &error)) << error;
      ++frames;
      windowed += !summary.whole_search;
      std::map<int, const Detection*> oracle;
      for (const Detection& d : want) oracle[d.target] = &d;
      std::map<int, int> now;
      for (const Detection& d : got) {
        const auto it = oracle.find(d.target);
        ASSERT_NE(it, oracle.end()) << "target " << d.target << " found only by the tracked search";
        ExpectSameDetection(d, *it->second);
        ++compared;
        now[d.target] = 0;
        oracle.erase(it);
      }
      for (const auto& [target, d] : oracle) {
        // Missed: only a target the tracked detector did not have the frame
        // before, and never for longer than its whole-search period.
        EXPECT_FALSE(summary.whole_search) << "target " << target;
        EXPECT_FALSE(before.count(target) && before.at(target) == 0) << "target " << target;
        const int missed = before.count(target) ? before.at(target) + 1 : 1;
        EXPECT_LT(missed, tracked_options.tracking.full_scan_interval) << "target " << target;
        now[target] = missed;
        ++appearing;
      }
      before = now;
    }
  }
  EXPECT_GE(compared, 150);
  EXPECT_GE(windowed, frames / 2) << "the tracked detector searched windows in too few frames";
  std::printf(
      "%d detections compared over %d frames, %d searched in windows alone, %d missed "
      "while appearing\n",
      compared, frames, windowed, appearing);
}

// Detectors that agree on the camera, its levelling and the union of their
// targets' elevations share the rays of the pixels they search (a team's
// robots, each leaving out its own collar, do); a change to any of those
// builds its own, and shared or not, they find the same.
TEST(CollarDetectorTest, DetectorsThatAgreeOnTheGeometryShareTheirPixels) {
  const Camera camera = OmniCamera(640, 480);
  std::mt19937 rng(5);
  RenderWorld world = RandomWorld(rng, 5);
  for (RenderRobot& r : world.robots) r.footprint = Footprint::Circle(0.1);
  const std::vector<CollarSpec> specs = Specs(world);
  std::string error;
  auto create = [&](const Camera& c, const Eigen::Isometry3d& mount,
                    const std::vector<CollarSpec>& s) {
    std::optional<CollarDetector> d = CollarDetector::Create(c, mount, s, Goal(), {}, &error);
    EXPECT_TRUE(d) << error;
    return std::move(*d);
  };
  const Eigen::Isometry3d mount = DownLookingMount(kMount, 0);
  RenderOptions render;
  render.supersampling = 1;
  const Renderer renderer(MakeRenderCamera(camera), render);
  const RenderedFrame frame = renderer.RenderRobotView(world, 1, 7);
  std::vector<Detection> alone, shared;
  {
    CollarDetector d = create(camera, mount, specs);  // the only one alive: its own pixels
    ASSERT_TRUE(d.Detect(frame.image, &alone, &error)) << error;
  }
  ASSERT_FALSE(alone.empty());

  CollarDetector first = create(camera, mount, specs);
  CollarDetector again = create(camera, mount, specs);
  EXPECT_TRUE(first.SharesPixelsWith(again));
  ASSERT_TRUE(again.Detect(frame.image, &shared, &error)) << error;
  ASSERT_EQ(shared.size(), alone.size());
  for (size_t i = 0; i < shared.size(); ++i) ExpectSameDetection(shared[i], alone[i]);
  // Robot 1's view of its teammates: one collar fewer, of the same band.
  const std::vector<CollarSpec> teammates(specs.begin() + 1, specs.end());
  EXPECT_TRUE(first.SharesPixelsWith(create(camera, mount, teammates)));

  Camera other_focal = camera;
  UnifiedCamera<double>::Params p = std::get<UnifiedCamera<double>>(camera.model).params();
  p[1] *= 1 + 1e-12;
  other_focal.model = UnifiedCamera<double>(p);
  std::vector<CollarSpec> taller = specs;
  taller[2].z1 += 0.01;
  const CollarDetector apart[] = {
      create(other_focal, mount, specs), create(camera, DownLookingMount(0.5, 0), specs),
      create(camera, DownLookingMount(kMount, 0.3), specs), create(camera, mount, taller)};
  for (const CollarDetector& d : apart) EXPECT_FALSE(first.SharesPixelsWith(d));
}

// A collar appearing away from every tracked one is not in any window: the
// next periodic whole search finds it, within full_scan_interval frames,
// while the tracked collar is followed in windows meanwhile.
TEST(CollarDetectorTest, ACollarAppearingAwayFromEveryTrackIsFoundByTheNextWholeSearch) {
  const Camera camera = OmniCamera(1024, 768);
  const Renderer renderer(MakeRenderCamera(camera), RenderOptions{});
  RenderWorld full;
  RenderRobot observer;
  observer.id = 1;
  observer.footprint = Footprint::Circle(0.1);
  observer.collar = {128, 128, 128};
  observer.robot_from_camera = DownLookingMount(kMount, 0);
  RenderRobot tracked_robot = observer, newcomer = observer;
  tracked_robot.id = 2;
  tracked_robot.collar = kCollars[1];
  tracked_robot.world_from_robot = Pose2(1.2, 0.3, 0);
  newcomer.id = 3;
  newcomer.collar = kCollars[2];
  newcomer.world_from_robot = Pose2(-1.0, -0.8, 0);  // about 160 deg from robot 2
  full.robots = {observer, tracked_robot, newcomer};
  std::vector<CollarSpec> specs = Specs(full);
  specs.erase(specs.begin());  // the observer's own
  for (const int interval : {10, 4}) {
    SCOPED_TRACE("full_scan_interval " + std::to_string(interval));
    CollarDetector::Options options;
    options.tracking.enabled = true;
    options.tracking.full_scan_interval = interval;
    std::string error;
    std::optional<CollarDetector> detector = CollarDetector::Create(
        camera, DownLookingMount(kMount, 0), specs, std::nullopt, options, &error);
    ASSERT_TRUE(detector) << error;
    constexpr int kAppears = 2;  // the newcomer is in the world from this frame on
    int found_at = -1, windowed = 0;
    cv::Mat last;
    for (int f = 0; f < 2 * interval + kAppears && found_at < 0; ++f) {
      RenderWorld world = full;
      if (f < kAppears) world.robots.pop_back();
      world.robots[1].world_from_robot.t.y() += 0.02 * f;
      const RenderedFrame frame = renderer.RenderRobotView(world, 1, 700 + f);
      std::vector<Detection> got;
      CollarDetectorSummary summary;
      ASSERT_TRUE(detector->Detect(frame.image, &got, &error, &summary)) << error;
      bool saw_tracked = false;
      for (const Detection& d : got) {
        saw_tracked = saw_tracked || d.target == 2;
        if (d.target == 3) {
          found_at = f;
          EXPECT_TRUE(summary.whole_search);
        }
      }
      EXPECT_TRUE(saw_tracked) << "frame " << f;
      windowed += !summary.whole_search;
      last = frame.image;
    }
    // Whole searches at frames 0, interval, 2 interval, ...: the first after
    // the newcomer appears finds it.
    EXPECT_EQ(found_at, interval);
    EXPECT_EQ(windowed, interval - 1);
    // After ResetTracking the next frame is searched whole again.
    std::vector<Detection> got;
    CollarDetectorSummary summary;
    ASSERT_TRUE(detector->Detect(last, &got, &error, &summary)) << error;
    EXPECT_FALSE(summary.whole_search);
    detector->ResetTracking();
    ASSERT_TRUE(detector->Detect(last, &got, &error, &summary)) << error;
    EXPECT_TRUE(summary.whole_search);
  }
}

// Collars in plain view (no object, robots apart) have unbiased ranges at
// every distance and resolution: a clean band, seen a pixel shorter than
// predicted, is not taken for one hidden from below (whose correction
// shortens the range). The mean signed range error per metre of range.
TEST(CollarDetectorTest, CollarsInPlainViewHaveUnbiasedRanges) {
  for (const int width : {320, 640}) {
    const Camera camera = OmniCamera(width, width * 3 / 4);
    const Renderer renderer(MakeRenderCamera(camera), RenderOptions{});
    std::mt19937 rng(5);
    std::map<int, std::vector<double>> relative;  // by whole metres of range
    std::optional<CollarDetector> detector;
    for (int f = 0; f < 60; ++f) {
      RenderWorld world = RandomWorld(rng, 5, false);
      world.object.reset();
      if (!detector) detector = MakeDetector(camera, world);
      const RenderedFrame frame = renderer.RenderRobotView(world, 1, 900 + f);
      std::vector<Detection> detections;
      std::string error;
      ASSERT_TRUE(detector->Detect(frame.image, &detections, &error)) << error;
      const RenderRobot& me = RobotById(world, 1);
      const Vec2 eye =
          (WorldFromRobot(me.world_from_robot) * me.robot_from_camera).translation().head<2>();
      for (const Detection& d : detections) {
        if (d.kind != Detection::Kind::kCollar) continue;
        const double r = (RobotById(world, d.target).world_from_robot.t - eye).norm();
        relative[static_cast<int>(r)].push_back((*d.range - r) / r);
      }
    }
    for (const auto& [metres, errors] : relative) {
      if (errors.size() < 10) continue;
      double mean = 0;
      for (const double e : errors) mean += e / static_cast<double>(errors.size());
      std::printf("%dx%d, %d-%d m: %zu detections, mean range error %+.2f %%\n", width,
                  width * 3 / 4, metres, metres + 1, errors.size(), 100 * mean);
      EXPECT_LT(std::abs(mean), 0.01) << width << " px, " << metres << " m";
    }
  }
}

}  // namespace
}  // namespace corral
