// The POV-Ray scene writer: POV-Ray's fisheye against PovFisheyeCamera on
// rendered points of known direction, the scene's content, board poses, and
// povray missing. Tests that need povray skip without it, but fail under
// CI=true.
#include "corral/sim/povray.h"
#include "shared_data.h"

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <numbers>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

namespace corral {
namespace {

namespace fs = std::filesystem;

std::optional<fs::path> PovrayOrSkip() {
  std::string error;
  auto povray = FindPovray(&error);
  if (!povray) {
    if (testing::UnderCi()) ADD_FAILURE() << error;
  }
  return povray;
}

int Count(const std::string& text, const std::string& what) {
  int n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

TEST(PovFisheye, TheLensIsEquidistantWithARoundImageCircle) {
  const PovFisheye lens{640, 480, 200};
  EXPECT_NEAR(lens.Focal(), 240 / (100 * std::numbers::pi / 180), 1e-12);
  const Camera c = PovFisheyeCamera(lens);
  Eigen::Vector2d px;
  // 90 deg off the axis along x: f pi / 2 right of the centre.
  ASSERT_TRUE(c.Project(Eigen::Vector3d(1, 0, 0), &px));
  EXPECT_NEAR(px.x(), 319.5 + lens.Focal() * std::numbers::pi / 2, 1e-9);
  EXPECT_NEAR(px.y(), 239.5, 1e-9);
  // The edge of the circle, 100 deg off the axis straight down the image.
  const double t = 100 * std::numbers::pi / 180;
  ASSERT_TRUE(c.Project(Eigen::Vector3d(0, std::sin(t), std::cos(t)), &px));
  EXPECT_NEAR(px.y(), 239.5 + 240, 1e-9);
  std::string error;
  EXPECT_FALSE((PovFisheye{640, 480, 20}).IsValid(&error));
  EXPECT_NE(error.find("angle"), std::string::npos);
  EXPECT_FALSE((PovFisheye{8, 480, 200}).IsValid(&error));
}

// Small bright spheres at known directions from a tilted camera: the
// centroid of each one's image lies within 0.15 px of the model's projection
// of its centre. The oracle is POV-Ray's own ray generation.
TEST(PovFisheye, PovRaySeesKnownPointsWhereTheModelProjectsThem) {
  const auto povray = PovrayOrSkip();
  if (!povray) GTEST_SKIP() << "povray is not installed (Debian package povray)";
  const PovFisheye lens{480, 360, 190};
  const Camera camera = PovFisheyeCamera(lens);
  Eigen::Isometry3d world_from_camera = Eigen::Isometry3d::Identity();
  world_from_camera.linear() = (Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()) *
                                Eigen::AngleAxisd(2.6, Eigen::Vector3d::UnitX()))
                                   .toRotationMatrix();
  world_from_camera.translation() = Eigen::Vector3d(0.3, -0.2, 0.45);
  std::string scene =
      "#version 3.7;\nglobal_settings { assumed_gamma 1.0 }\n"
      "background { rgb 0 }\n" +
      PovCamera(world_from_camera, lens);
  std::vector<Eigen::Vector3d> in_cam;
  for (const auto& [theta_deg, phi_deg] : std::vector<std::pair<double, double>>{
           {0, 0}, {30, 20}, {55, 140}, {75, -60}, {88, 200}, {80, 95}}) {
    const double th = theta_deg * std::numbers::pi / 180, ph = phi_deg * std::numbers::pi / 180;
    const Eigen::Vector3d d(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th));
    in_cam.push_back(4.0 * d);
    const Eigen::Vector3d p = world_from_camera * in_cam.back();
    scene += "sphere { <" + std::to_string(p.x()) + ", " + std::to_string(p.y()) + ", " +
             std::to_string(p.z()) +
             ">, 0.08 pigment { rgb 1 } finish { emission 1 ambient 0 diffuse 0 } }\n";
  }
  PovStyle style;
  style.antialias = 0.01;
  style.antialias_depth = 3;
  const fs::path work =
      fs::temp_directory_path() / ("corral-povray-test-" + std::to_string(::getpid()));
  fs::create_directories(work);
  cv::Mat image;
  std::string error;
  ASSERT_TRUE(RenderPov(*povray, scene, lens, style, work, 1, &image, &error)) << error;
  fs::remove_all(work);
  cv::Mat grey, mask, labels, stats, centroids;
  cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  mask = grey > 3;
  const int n = cv::connectedComponentsWithStats(mask, labels, stats, centroids);
  ASSERT_EQ(n - 1, static_cast<int>(in_cam.size()));
  for (const Eigen::Vector3d& p : in_cam) {
    Eigen::Vector2d px;
    ASSERT_TRUE(camera.Project(p, &px));
    double best = 1e9;
    Eigen::Vector2d found;
    for (int k = 1; k < n; ++k) {
      // The grey-weighted centroid of component k.
      double sx = 0, sy = 0, sw = 0;
      for (int y = stats.at<int>(k, cv::CC_STAT_TOP);
           y < stats.at<int>(k, cv::CC_STAT_TOP) + stats.at<int>(k, cv::CC_STAT_HEIGHT); ++y) {
        for (int x = stats.at<int>(k, cv::CC_STAT_LEFT);
             x < stats.at<int>(k, cv::CC_STAT_LEFT) + stats.at<int>(k, cv::CC_STAT_WIDTH); ++x) {
          if (labels.at<int>(y, x) != k) continue;
          const double w = grey.at<uint8_t>(y, x);
          sx += w * x;
          sy += w * y;
          sw += w;
        }
      }
      const Eigen::Vector2d c(sx / sw, sy / sw);
      if ((c - px).norm() < best) {
        best = (c - px).norm();
        found = c;
      }
    }
    EXPECT_LT(best, 0.15) << "model " << px.transpose() << ", POV-Ray " << found.transpose();
  }
}

RenderWorld SmallWorld() {
  RenderWorld w;
  RenderObject& o = w.object.emplace();
  o.polygon = ConvexPolygon::Regular(4, 0.25);
  o.tag_ids = {0, 3, -1, 7};
  o.tag_size = 0.1;
  RenderRobot a;
  a.id = 4;
  a.world_from_robot = Pose2(0.7, 0, 0);
  a.footprint = Footprint::Circle(0.1);
  a.robot_from_camera.translation() = Eigen::Vector3d(0, 0, 0.45);
  a.robot_from_camera.linear() = Eigen::Vector3d(1, -1, -1).asDiagonal();
  RenderRobot b = a;
  b.id = 9;
  b.world_from_robot = Pose2(-0.7, 0.1, 1);
  b.footprint = Footprint::Polygon(ConvexPolygon::Regular(5, 0.12));
  w.robots = {a, b};
  w.goal = RenderGoal{Vec2(2, 1), 0.15, {40, 170, 60}};
  return w;
}

TEST(PovScene, HoldsTheWorldAndTheCameraRobotsMast) {
  const RenderWorld w = SmallWorld();
  const PovStyle style = RoomAround({Vec2(0, 0), Vec2(2, 1)}, 2.0, Rgb{220, 40, 40});
  EXPECT_EQ(style.furniture.size(), 3u);
  EXPECT_DOUBLE_EQ(style.room_min.x(), -2.0);
  EXPECT_DOUBLE_EQ(style.room_max.y(), 3.0);
  const std::string s = PovRobotScene(w, 4, PovFisheye{}, style, "tag36h11");
  EXPECT_EQ(Count(s, "camera { fisheye"), 1);
  EXPECT_EQ(Count(s, "area_light"), 1);
  EXPECT_EQ(Count(s, "angle 200"), 1);
  // Three tags, each a white sheet and its black cells.
  EXPECT_EQ(Count(s, "srgb <0.921568627, 0.921568627, 0.901960784>"), 3);
  // Robot 4's body and collar and the goal (cylinders), and only robot 4,
  // the camera's, has its mast.
  EXPECT_EQ(Count(s, "cylinder {"), 4);
  EXPECT_EQ(Count(s, "srgb <0.235294118, 0.235294118, 0.250980392>"), 1);  // the mast
  const std::string other = PovRobotScene(w, 9, PovFisheye{}, style, "tag36h11");
  EXPECT_EQ(Count(other, "srgb <0.235294118, 0.235294118, 0.250980392>"), 1);
  // The camera sits on robot 9's mount: 0.45 m above its centre.
  EXPECT_NE(other.find("location <-0.7, 0.1, 0.45>"), std::string::npos);
}

TEST(TargetViewPoses, EveryCornerIsInsideTheImageCircle) {
  CalibrationTarget t;
  t.cols = 7;
  t.rows = 6;
  t.col_spacing = t.row_spacing = 0.05;
  const PovFisheye lens{640, 480, 200};
  const auto poses = TargetViewPoses(t, lens, 30, 5);
  ASSERT_EQ(poses.size(), 30u);
  const Camera camera = PovFisheyeCamera(lens);
  double widest = 0;
  for (const Eigen::Isometry3d& pose : poses) {
    // The lens sees the front: the target's z points away from the camera.
    EXPECT_GT(pose.linear().col(2).dot(pose.translation()), 0);
    for (const Eigen::Vector3d& p : t.Points()) {
      const Eigen::Vector3d q = pose * p;
      Eigen::Vector2d px;
      ASSERT_TRUE(camera.Project(q, &px));
      EXPECT_LT((px - Eigen::Vector2d(319.5, 239.5)).norm(), 240);
      widest = std::max(widest, std::atan2(q.head<2>().norm(), q.z()));
    }
  }
  // The views reach far into the periphery, where the lens matters.
  EXPECT_GT(widest * 180 / std::numbers::pi, 75);
  // Deterministic in the seed.
  EXPECT_TRUE(TargetViewPoses(t, lens, 30, 5)[7].isApprox(poses[7]));
  EXPECT_FALSE(TargetViewPoses(t, lens, 30, 6)[7].isApprox(poses[7]));
}

TEST(FindPovray, SaysWhatToInstallWhenItIsNotOnThePath) {
  const char* old = std::getenv("PATH");
  const std::string saved = old ? old : "";
  ::setenv("PATH", "/nonexistent-corral-dir", 1);
  std::string error;
  EXPECT_FALSE(FindPovray(&error));
  ::setenv("PATH", saved.c_str(), 1);
  EXPECT_NE(error.find("Debian package povray"), std::string::npos) << error;
}

TEST(LensEffects, VignettingDarkensTheRimAndNoiseHasItsSigma) {
  const PovFisheye lens{200, 160, 200};
  cv::Mat image(160, 200, CV_8UC3, cv::Scalar(200, 200, 200));
  ApplyLensEffects(lens, {0.5, 0.0, 0.0}, 1, &image);
  EXPECT_EQ(image.at<cv::Vec3b>(80, 100)[0], 200);  // the centre (99.5, 79.5) nearly
  EXPECT_NEAR(image.at<cv::Vec3b>(80, 179)[0], 200 * (1 - 0.5 * std::pow(79.5 / 80, 2)), 1.0);
  cv::Mat flat(160, 200, CV_8UC3, cv::Scalar(100, 100, 100));
  ApplyLensEffects(lens, {0.0, 0.0, 3.0}, 1, &flat);
  cv::Scalar mean, sd;
  cv::meanStdDev(flat, mean, sd);
  EXPECT_NEAR(mean[0], 100, 0.2);
  EXPECT_NEAR(sd[0], 3.0, 0.15);
}

}  // namespace
}  // namespace corral
