// The renderer against its own geometry and against the AprilTag library:
// annotated tag corners unproject to their 3D rays, tag edges and collar
// bands show where the geometry puts them, occlusion hides corners, the
// invalid region is black, renders repeat bit for bit, and the detector
// decodes the rendered tags with the annotated ids and corner order.
#include "corral/sim/renderer.h"

#include <gtest/gtest.h>

#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>

#include <cmath>
#include <memory>
#include <numbers>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "corral/perception/mount.h"

namespace corral {
namespace {

constexpr double kPi = std::numbers::pi;

// An omnidirectional camera (unified model, xi = 1, no distortion) looking
// straight down: 800 x 600, the horizon 300 px from the centre.
Camera OmniCamera(double xi = 1.0, double f = 300, int width = 800, int height = 600) {
  UnifiedCamera<double>::Params p;
  p << xi, f, f, (width - 1) / 2.0, (height - 1) / 2.0, 0, 0, 0, 0;
  return {UnifiedCamera<double>(p), width, height};
}

Camera PinholeCamera(double f, int width, int height) {
  PinholeRadtanCamera<double>::Params p;
  p << f, f, (width - 1) / 2.0, (height - 1) / 2.0, 0, 0, 0, 0;
  return {PinholeRadtanCamera<double>(p), width, height};
}

// A triangle (circumradius 0.25 m, faces 0.43 m wide, 0.2 m tall) with tags
// 3, 7, 11 on faces 0, 1, 2, and a robot squarely in front of each face
// (0.6 m from the centre, facing normals at 60, 180 and 300 degrees).
RenderWorld TriangleWorld() {
  RenderWorld world;
  RenderObject object;
  object.polygon = ConvexPolygon::Regular(3, 0.25);
  object.tag_ids = {3, 7, 11};
  world.object = object;
  const Rgb collars[3] = {{220, 40, 40}, {40, 60, 220}, {230, 200, 30}};
  for (int i = 0; i < 3; ++i) {
    const double a = kPi / 3 + 2 * kPi / 3 * i;
    RenderRobot r;
    r.id = i + 1;
    r.world_from_robot = Pose2(0.6 * std::cos(a), 0.6 * std::sin(a), a + kPi);
    r.footprint = i == 0 ? Footprint::Point() : Footprint::Circle(0.08);
    r.collar = collars[i];
    r.robot_from_camera = DownLookingMount(0.45, 0);
    world.robots.push_back(r);
  }
  world.goal = RenderGoal{Vec2(1.5, 0), 0.2};
  return world;
}

RenderOptions Plain() {
  RenderOptions o;
  o.supersampling = 2;
  return o;
}

Eigen::Isometry3d WorldFromCamera(const RenderWorld& world, int robot) {
  for (const RenderRobot& r : world.robots) {
    if (r.id != robot) continue;
    Eigen::Isometry3d world_from_robot = Eigen::Isometry3d::Identity();
    world_from_robot.linear() =
        Eigen::AngleAxisd(r.world_from_robot.theta, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    world_from_robot.translation() << r.world_from_robot.t, 0;
    return world_from_robot * r.robot_from_camera;
  }
  ADD_FAILURE() << "no robot " << robot;
  return Eigen::Isometry3d::Identity();
}

double Grey(const cv::Mat& image, const Eigen::Vector2d& px) {
  const cv::Vec3b c = image.at<cv::Vec3b>(static_cast<int>(std::lround(px.y())),
                                          static_cast<int>(std::lround(px.x())));
  return (c[0] + c[1] + c[2]) / 3.0;
}

bool Near(const cv::Vec3b& bgr, const Rgb& rgb, int tolerance) {
  return std::abs(bgr[2] - rgb.r) <= tolerance && std::abs(bgr[1] - rgb.g) <= tolerance &&
         std::abs(bgr[0] - rgb.b) <= tolerance;
}

TEST(RendererTest, TagCornersUnprojectToTheirRays) {
  const RenderWorld world = TriangleWorld();
  const Renderer renderer(MakeRenderCamera(OmniCamera()), Plain());
  const RenderedFrame frame = renderer.RenderRobotView(world, 1);
  const Eigen::Isometry3d camera_from_world = WorldFromCamera(world, 1).inverse();
  ASSERT_GE(frame.tag_corners.size(), 4u);
  for (const TagCornerAnnotation& a : frame.tag_corners) {
    const Eigen::Vector3d truth = (camera_from_world * a.corner.point_in_world).normalized();
    Eigen::Vector3d bearing;
    ASSERT_TRUE(renderer.camera().unproject(a.px, &bearing));
    // The angle error in pixels: times the local image scale [px / rad].
    const Eigen::Vector3d nudged = Eigen::AngleAxisd(1e-4, truth.unitOrthogonal()) * truth;
    Eigen::Vector2d px_nudged;
    ASSERT_TRUE(renderer.camera().project(nudged, &px_nudged));
    const double px_per_rad = (px_nudged - a.px).norm() / 1e-4;
    const double angle = std::atan2(bearing.cross(truth).norm(), bearing.dot(truth));
    EXPECT_LT(angle * px_per_rad, 0.05)
        << "tag " << a.corner.tag_id << " corner " << a.corner.corner;
  }
}

// Inside the black border next to each visible corner the image is dark,
// just outside it (in the white margin) bright.
TEST(RendererTest, TagEdgeShowsBlackWhiteTransition) {
  const RenderWorld world = TriangleWorld();
  const Renderer renderer(MakeRenderCamera(OmniCamera()), Plain());
  const RenderedFrame frame = renderer.RenderRobotView(world, 1);
  const Eigen::Isometry3d camera_from_world = WorldFromCamera(world, 1).inverse();
  const RenderObject& object = *world.object;
  const double cell = object.tag_size / 8;  // tag36h11: 8 cells across the black square
  ASSERT_GE(frame.tag_corners.size(), 4u);
  for (const TagCornerAnnotation& a : frame.tag_corners) {
    // Toward the tag centre, at the face's height mid-point.
    const ConvexPolygon p = object.polygon.Transformed(object.world_from_object);
    const Vec2 mid = p.vertex(a.corner.face) + p.Edge(a.corner.face) / 2;
    const Eigen::Vector3d centre(mid.x(), mid.y(), object.height / 2);
    Eigen::Vector3d in = centre - a.corner.point_in_world;
    in /= in.cwiseAbs().maxCoeff();  // (+-1, +-1) per axis in the face plane: a diagonal step
    const Eigen::Vector3d dark = a.corner.point_in_world + in * (cell / 2);
    const Eigen::Vector3d bright = a.corner.point_in_world - in * (object.tag_margin / 2);
    Eigen::Vector2d px_dark, px_bright;
    ASSERT_TRUE(renderer.camera().project(camera_from_world * dark, &px_dark));
    ASSERT_TRUE(renderer.camera().project(camera_from_world * bright, &px_bright));
    EXPECT_LT(Grey(frame.image, px_dark), 60) << "corner " << a.corner.corner;
    EXPECT_GT(Grey(frame.image, px_bright), 100) << "corner " << a.corner.corner;
  }
}

// With flat lighting, every pixel whose centre and four corner rays all hit a
// robot's band has exactly the collar colour, and every pixel of that colour
// has a ray on the band; band points project onto collar-coloured pixels.
TEST(RendererTest, CollarBandAppearsWhereGeometrySays) {
  const RenderWorld world = TriangleWorld();
  RenderOptions options = Plain();
  options.ambient = 1;
  options.diffuse = 0;
  const Renderer renderer(MakeRenderCamera(OmniCamera()), options);
  const RenderedFrame frame = renderer.RenderRobotView(world, 1);
  const Eigen::Isometry3d world_from_camera = WorldFromCamera(world, 1);
  ASSERT_FALSE(frame.collars.empty());
  const RenderCamera& camera = renderer.camera();
  for (const RenderRobot& robot : world.robots) {
    if (robot.id == 1) continue;
    // Rays are cast within 80 px of the robot's axis and wherever the colour is.
    Eigen::Vector2d axis_px;
    ASSERT_TRUE(camera.project(world_from_camera.inverse() *
                                   Eigen::Vector3d(robot.world_from_robot.t.x(),
                                                   robot.world_from_robot.t.y(), robot.collar_z0),
                               &axis_px));
    int inside = 0;
    for (int y = 0; y < camera.height; ++y) {
      for (int x = 0; x < camera.width; ++x) {
        const cv::Vec3b c = frame.image.at<cv::Vec3b>(y, x);
        if ((Eigen::Vector2d(x, y) - axis_px).cwiseAbs().maxCoeff() > 80 &&
            !Near(c, robot.collar, 2)) {
          continue;
        }
        int on_band = 0, rays = 0;
        for (const Eigen::Vector2d& offset :
             {Eigen::Vector2d(0, 0), Eigen::Vector2d(-0.5, -0.5), Eigen::Vector2d(0.5, -0.5),
              Eigen::Vector2d(0.5, 0.5), Eigen::Vector2d(-0.5, 0.5)}) {
          Eigen::Vector3d bearing;
          if (!camera.unproject(Eigen::Vector2d(x, y) + offset, &bearing)) continue;
          ++rays;
          const auto hit = renderer.CastRay(world, world_from_camera.translation(),
                                            world_from_camera.linear() * bearing, 1);
          on_band += hit && hit->kind == RayHit::Kind::kRobot && hit->id == robot.id && hit->collar;
        }
        if (rays == 5 && on_band == 5) {
          ++inside;
          EXPECT_TRUE(Near(c, robot.collar, 1)) << "robot " << robot.id << " at " << x << "," << y;
        }
        if (Near(c, robot.collar, 2)) {
          EXPECT_GT(on_band, 0) << "robot " << robot.id << " at " << x << "," << y;
        }
      }
    }
    EXPECT_GT(inside, 30) << "robot " << robot.id;
  }
  // Band points facing the camera, mid-band, land on collar-coloured pixels.
  for (const CollarAnnotation& a : frame.collars) {
    const RenderRobot& robot = world.robots[a.robot_id - 1];
    const Vec2 to_camera =
        (world_from_camera.translation().head<2>() - robot.world_from_robot.t).normalized();
    for (const double da : {-0.6, -0.3, 0.0, 0.3, 0.6}) {
      const Vec2 dir = Rotate(to_camera, da);
      const Eigen::Vector3d point(robot.world_from_robot.t.x() + 0.08 * dir.x(),
                                  robot.world_from_robot.t.y() + 0.08 * dir.y(),
                                  a.point_in_world.z());
      Eigen::Vector2d px;
      ASSERT_TRUE(camera.project(world_from_camera.inverse() * point, &px));
      const cv::Vec3b c = frame.image.at<cv::Vec3b>(static_cast<int>(std::lround(px.y())),
                                                    static_cast<int>(std::lround(px.x())));
      EXPECT_TRUE(Near(c, robot.collar, 1)) << "robot " << robot.id << " angle " << da;
    }
  }
}

TEST(RendererTest, RobotInFrontOfTagHidesItsCorners) {
  RenderWorld world = TriangleWorld();
  const Renderer renderer(MakeRenderCamera(OmniCamera()), Plain());
  auto corners_of = [](const RenderedFrame& frame, int tag) {
    int n = 0;
    for (const TagCornerAnnotation& a : frame.tag_corners) n += a.corner.tag_id == tag;
    return n;
  };
  ASSERT_EQ(corners_of(renderer.RenderRobotView(world, 1), 3), 4);
  // A robot 0.3 m tall at 70 % of the way from robot 1's camera to tag 3.
  const Vec2 tag = Vec2(0.25 * std::cos(kPi / 3), 0.25 * std::sin(kPi / 3)) / 2;
  RenderRobot blocker;
  blocker.id = 9;
  blocker.footprint = Footprint::Circle(0.08);
  blocker.world_from_robot = Pose2(world.robots[0].world_from_robot.t * 0.3 + tag * 0.7, 0);
  world.robots.push_back(blocker);
  const RenderedFrame blocked = renderer.RenderRobotView(world, 1);
  EXPECT_EQ(corners_of(blocked, 3), 0);
  bool blocker_collar = false;
  for (const CollarAnnotation& a : blocked.collars) blocker_collar |= a.robot_id == 9;
  EXPECT_TRUE(blocker_collar);
}

TEST(RendererTest, FacesTurnedAwayHaveNoCorners) {
  const RenderWorld world = TriangleWorld();
  const Renderer renderer(MakeRenderCamera(OmniCamera()), Plain());
  for (const TagCornerAnnotation& a : renderer.RenderRobotView(world, 1).tag_corners) {
    EXPECT_EQ(a.corner.tag_id, 3) << "robot 1 faces face 0 (tag 3); the others turn away";
  }
}

TEST(RendererTest, RendersAreBitIdentical) {
  const RenderWorld world = TriangleWorld();
  RenderOptions options = Plain();
  options.blur_sigma = 0.8;
  options.noise_sigma = 3;
  options.vignetting = 0.3;
  const Renderer a(MakeRenderCamera(OmniCamera()), options);
  const Renderer b(MakeRenderCamera(OmniCamera()), options);
  const RenderedFrame fa = a.RenderRobotView(world, 2, 42);
  const RenderedFrame fb = b.RenderRobotView(world, 2, 42);
  EXPECT_EQ(cv::norm(fa.image, fb.image, cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(fa.image, a.RenderRobotView(world, 2, 42).image, cv::NORM_INF), 0);
  EXPECT_GT(cv::norm(fa.image, a.RenderRobotView(world, 2, 43).image, cv::NORM_INF), 0);
  ASSERT_EQ(fa.tag_corners.size(), fb.tag_corners.size());
  for (size_t i = 0; i < fa.tag_corners.size(); ++i) {
    EXPECT_EQ(fa.tag_corners[i].px, fb.tag_corners[i].px);
  }
}

// xi = 1.5: pixels beyond |m|^2 = 1 / (xi^2 - 1) have no preimage.
TEST(RendererTest, InvalidCameraRegionIsBlack) {
  const RenderWorld world = TriangleWorld();
  RenderOptions options = Plain();
  options.blur_sigma = 1.5;
  options.noise_sigma = 5;
  options.exposure = 1.3;
  const Renderer renderer(MakeRenderCamera(OmniCamera(1.5, 150, 640, 480)), options);
  const RenderedFrame frame = renderer.RenderRobotView(world, 1, 7);
  int invalid = 0, lit = 0;
  for (int y = 0; y < 480; ++y) {
    for (int x = 0; x < 640; ++x) {
      Eigen::Vector3d bearing;
      const cv::Vec3b c = frame.image.at<cv::Vec3b>(y, x);
      if (renderer.camera().unproject(Eigen::Vector2d(x, y), &bearing)) {
        lit += c != cv::Vec3b(0, 0, 0);
      } else {
        ++invalid;
        EXPECT_EQ(c, cv::Vec3b(0, 0, 0)) << x << "," << y;
      }
    }
  }
  EXPECT_GT(invalid, 10000);
  EXPECT_GT(lit, 10000);
}

// A pinhole camera 0.45 m in front of face f, at the tag's height, rolled by
// `roll` about its optical axis.
Eigen::Isometry3d FacingFace(const RenderObject& object, int f, double roll) {
  const ConvexPolygon p = object.polygon.Transformed(object.world_from_object);
  const Vec2 along = p.Edge(f).normalized(), normal(along.y(), -along.x());
  const Vec2 mid = p.vertex(f) + p.Edge(f) / 2;
  Eigen::Matrix3d r;
  r.col(0) << along, 0;    // image x: the tag's x
  r.col(1) << 0, 0, -1;    // image y: down
  r.col(2) << -normal, 0;  // looking at the face
  Eigen::Isometry3d world_from_camera = Eigen::Isometry3d::Identity();
  world_from_camera.linear() =
      r * Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  world_from_camera.translation() << mid + 0.45 * normal, object.height / 2;
  return world_from_camera;
}

TEST(RendererTest, AprilTagDetectorDecodesRenderedTags) {
  const RenderWorld world = TriangleWorld();
  const Renderer renderer(MakeRenderCamera(PinholeCamera(600, 640, 480)), Plain());
  std::unique_ptr<apriltag_family_t, void (*)(apriltag_family_t*)> family(tag36h11_create(),
                                                                          tag36h11_destroy);
  std::unique_ptr<apriltag_detector_t, void (*)(apriltag_detector_t*)> detector(
      apriltag_detector_create(), apriltag_detector_destroy);
  apriltag_detector_add_family(detector.get(), family.get());
  detector->nthreads = 1;
  for (int face = 0; face < 3; ++face) {
    for (const double roll : {0.0, 0.5, 2.0}) {
      const RenderedFrame frame = renderer.Render(world, FacingFace(*world.object, face, roll));
      cv::Mat grey;
      cv::cvtColor(frame.image, grey, cv::COLOR_BGR2GRAY);
      image_u8_t im{grey.cols, grey.rows, static_cast<int32_t>(grey.step), grey.data};
      std::unique_ptr<zarray_t, void (*)(zarray_t*)> detections(
          apriltag_detector_detect(detector.get(), &im), apriltag_detections_destroy);
      ASSERT_EQ(zarray_size(detections.get()), 1) << "face " << face << " roll " << roll;
      apriltag_detection_t* det;
      zarray_get(detections.get(), 0, &det);
      EXPECT_EQ(det->id, world.object->tag_ids[face]);
      EXPECT_EQ(det->hamming, 0);
      ASSERT_EQ(frame.tag_corners.size(), 4u);
      for (const TagCornerAnnotation& a : frame.tag_corners) {
        // The detector puts pixel centres at (u + 0.5, v + 0.5).
        const Eigen::Vector2d detected(det->p[a.corner.corner][0] - 0.5,
                                       det->p[a.corner.corner][1] - 0.5);
        EXPECT_LT((detected - a.px).norm(), 0.4)
            << "face " << face << " roll " << roll << " corner " << a.corner.corner;
      }
    }
  }
}

TEST(RendererTest, RefusesWhatCannotBeRendered) {
  std::string error;
  RenderOptions options;
  options.supersampling = 0;
  EXPECT_FALSE(options.IsValid(&error));
  options = RenderOptions();
  options.tag_family = "tag99h1";
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_NE(error.find("tag99h1"), std::string::npos);

  const Renderer renderer(MakeRenderCamera(OmniCamera(1.0, 100, 64, 48)), Plain());
  RenderWorld world = TriangleWorld();
  EXPECT_TRUE(renderer.WorldValid(world, &error)) << error;
  world.object->tag_size = 0.19;  // with its margins taller than the face
  EXPECT_FALSE(renderer.WorldValid(world, &error));
  EXPECT_NE(error.find("face 0"), std::string::npos) << error;
  world = TriangleWorld();
  world.object->tag_ids[1] = 587;  // tag36h11 has 587 codes
  EXPECT_FALSE(renderer.WorldValid(world, &error));
  world = TriangleWorld();
  world.robots[0].collar_z1 = 0.5;  // above the robot
  EXPECT_FALSE(renderer.WorldValid(world, &error));
  EXPECT_NE(error.find("robot 1"), std::string::npos) << error;
}

}  // namespace
}  // namespace corral
