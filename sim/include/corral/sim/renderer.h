// The synthetic camera renderer: what each robot's (omnidirectional)
// camera sees of a world state, by per-pixel ray casting through the camera
// model, with the exact pixel of every visible tag corner and collar centre.
// World frame: z up, the floor at z = 0; lengths in metres.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core/mat.hpp>

#include "corral/control/footprint.h"
#include "corral/control/geometry.h"
#include "corral/perception/camera_model.h"
#include "corral/scene/team.h"

namespace corral {

// What the renderer needs of a camera model. Pixel coordinates put the
// centre of pixel (u, v) at (u, v), as Kalibr and OpenCV do.
struct RenderCamera {
  int width = 0;   // [px]
  int height = 0;  // [px]
  // The unit bearing in the camera frame of a pixel; false outside the
  // model's valid region.
  std::function<bool(const Eigen::Vector2d& px, Eigen::Vector3d* bearing)> unproject;
  // The pixel of a point in the camera frame [m]; false outside the valid region.
  std::function<bool(const Eigen::Vector3d& point_in_cam, Eigen::Vector2d* px)> project;
};

// Adapts a perception camera. Precondition: camera.width, camera.height > 0.
RenderCamera MakeRenderCamera(const Camera& camera);

// The camera `corral render` gives every robot: unified (Mei), xi = 1,
// f = 0.48 min(width, height), centred, no distortion; looking straight
// down, its horizon is a circle of radius f around the image centre.
Camera DownLookingOmniCamera(int width, int height);

// A robot: a vertical prism of its footprint (a point robot is a cylinder of
// RenderOptions::point_robot_radius) with a coloured collar band on its side.
struct RenderRobot {
  int id = 0;
  Pose2 world_from_robot;
  Footprint footprint = Footprint::Point();
  double height = 0.3;  // [m]
  // The collar band covers the side surface for z in [collar_z0, collar_z1] [m].
  double collar_z0 = 0.15;
  double collar_z1 = 0.22;
  Rgb collar{220, 40, 40};
  Rgb body{90, 90, 90};
  Eigen::Isometry3d robot_from_camera = Eigen::Isometry3d::Identity();  // T_BS
};

// The object: a vertical prism of a convex polygon with one AprilTag per side
// face, centred on the face. Face i runs from vertex i to vertex i + 1 (body
// frame, counter-clockwise); seen from outside, the tag's image x axis runs
// along that edge and its y axis points down.
struct RenderObject {
  ConvexPolygon polygon = ConvexPolygon::Regular(3, 0.2);  // body frame
  Pose2 world_from_object;
  double height = 0.2;  // [m]
  Rgb colour{200, 170, 90};
  // Tag id per face (-1: no tag); shorter than the face count leaves the
  // remaining faces bare.
  std::vector<int> tag_ids;
  double tag_size = 0.1;     // edge of the tag's black square, AprilTag's `tagsize` [m]
  double tag_margin = 0.02;  // white border around the black square [m]
};

// A vertical wall of the given thickness centred on the segment a-b.
struct RenderWall {
  Vec2 a = Vec2::Zero();
  Vec2 b = Vec2(1, 0);
  double height = 0.5;      // [m]
  double thickness = 0.05;  // [m]
  Rgb colour{170, 180, 190};
};

// A clutter box on the floor.
struct RenderBox {
  Pose2 world_from_box;
  Vec2 size = Vec2(0.2, 0.2);  // x, y extent in the box frame [m]
  double height = 0.2;         // [m]
  Rgb colour{60, 110, 160};
};

// The goal marker: a disc painted on the floor.
struct RenderGoal {
  Vec2 centre = Vec2::Zero();
  double radius = 0.15;  // [m]
  Rgb colour{40, 170, 60};
};

// The floor: a checkerboard of square cells, each cell's brightness jittered
// by a hash of (cell, seed) and each of its 4 x 4 sub-cells jittered again,
// so the texture is deterministic and has detail at two scales. Beyond
// half_extent, and above the horizon, rays see the background.
struct RenderFloor {
  uint64_t seed = 1;
  double cell = 0.25;        // [m]
  double half_extent = 6.0;  // the floor covers |x|, |y| <= half_extent [m]
  Rgb light{185, 180, 170};
  Rgb dark{120, 115, 110};
  double jitter = 0.15;  // relative brightness jitter per cell and sub-cell
  Rgb background{50, 55, 65};
};

struct RenderWorld {
  RenderFloor floor;
  std::optional<RenderObject> object;
  std::vector<RenderRobot> robots;
  std::optional<RenderGoal> goal;
  std::vector<RenderWall> walls;
  std::vector<RenderBox> boxes;
};

struct RenderOptions {
  int supersampling = 2;  // k: k x k rays per pixel, averaged (anti-aliasing)
  // AprilTag family of the tags: tag36h11, tag25h9 or tag16h5.
  std::string tag_family = "tag36h11";
  double point_robot_radius = 0.05;  // [m]
  // Shading of a surface with unit normal n: ambient + diffuse * max(0, n . light).
  Eigen::Vector3d light_direction = Eigen::Vector3d(0.4, 0.3, 1.0);  // toward the light, world
  double ambient = 0.45;
  double diffuse = 0.55;
  double exposure = 1.0;  // gain on every channel
  // Vignetting: brightness times 1 - vignetting * (r / r_corner)^2, r the
  // distance from the image centre, r_corner that of the image corner.
  double vignetting = 0.0;
  double blur_sigma = 0.0;  // Gaussian blur of the 8-bit image [px]; 0 none
  // Additive, approximately Gaussian noise (a sum of four uniform variates),
  // standard deviation [8-bit grey levels], after the blur; 0 none.
  double noise_sigma = 0.0;
  // A robot's collar is annotated when at least this many of the frame's
  // sample rays (k^2 per pixel) first hit its band.
  int min_collar_samples = 1;

  bool IsValid(std::string* error) const;
};

// A tag corner, in the AprilTag library's order (apriltag_detection_t::p):
// in the tag's own image (x right, y down) corner 0 is bottom-left, 1
// bottom-right, 2 top-right, 3 top-left, i.e. tag coordinates (-1, 1),
// (1, 1), (1, -1), (-1, -1), counter-clockwise as a person sees the tag.
struct TagCorner {
  int tag_id = 0;
  int corner = 0;  // 0..3
  int face = 0;    // object face (edge) index
  Eigen::Vector3d point_in_world;
};

// The 3D corners of every tag of the object at its pose, face by face, corner
// by corner.
std::vector<TagCorner> ObjectTagCorners(const RenderObject& object);

struct TagCornerAnnotation {
  TagCorner corner;
  Eigen::Vector2d px;  // exact projection of the 3D corner [px]
};

struct CollarAnnotation {
  int robot_id = 0;
  // The point on the robot's vertical axis at mid-band height.
  Eigen::Vector3d point_in_world;
  Eigen::Vector2d px;    // its exact projection [px]
  int band_samples = 0;  // sample rays that first hit the band
};

struct RenderedFrame {
  cv::Mat image;  // CV_8UC3, BGR
  // Corners whose face is front-facing, whose projection lies in the image
  // and the camera's valid region, and whose ray from the camera centre
  // meets nothing nearer than the corner.
  std::vector<TagCornerAnnotation> tag_corners;
  // Robots (other than the hidden one) whose band is first hit by at least
  // RenderOptions::min_collar_samples sample rays and whose centre projects.
  std::vector<CollarAnnotation> collars;
};

// The first surface a ray meets.
struct RayHit {
  enum class Kind { kFloor, kGoal, kObject, kRobot, kWall, kBox };
  Kind kind = Kind::kFloor;
  int id = -1;          // robot id; wall or box index; object face index (-1 its top); -1 floor
  bool collar = false;  // a robot's side within its band
  double t = 0;         // distance along the unit direction [m]
  Eigen::Vector3d point_in_world;
  Eigen::Vector3d normal;  // unit, world
};

// Renders frames of one camera. Construction caches the k x k unit rays of
// every pixel (they depend on the camera only), so a renderer is made once
// per camera and reused for every frame. Rendering is single-threaded and
// deterministic: the same inputs give bit-identical images.
class Renderer {
 public:
  // Preconditions: options.IsValid, camera size > 0 with both maps set.
  Renderer(RenderCamera camera, const RenderOptions& options);
  ~Renderer();
  Renderer(Renderer&&) noexcept;
  Renderer& operator=(Renderer&&) noexcept;

  const RenderCamera& camera() const;
  const RenderOptions& options() const;

  // Whether the world can be rendered: positive sizes, collar bands within
  // their robots' height, tags (with their margins) inside their faces and
  // their ids in the family; else says why.
  bool WorldValid(const RenderWorld& world, std::string* error) const;

  // The view from world_from_camera (camera frame: the model's, z along the
  // optical axis). hidden_robot: the id of a robot left out of the scene
  // (the camera's own), -1 for none. noise_seed seeds the additive noise.
  // Invalid pixels (their centre ray outside the model's valid region) are
  // black. Precondition: WorldValid(world).
  RenderedFrame Render(const RenderWorld& world, const Eigen::Isometry3d& world_from_camera,
                       int hidden_robot = -1, uint64_t noise_seed = 0) const;

  // Robot robot_id's view: world_from_robot * robot_from_camera, the robot
  // itself hidden. Precondition: the world holds that robot.
  RenderedFrame RenderRobotView(const RenderWorld& world, int robot_id,
                                uint64_t noise_seed = 0) const;

  // The first surface hit by origin + t * direction, t > 0 (direction a unit
  // vector, world frame), as the renderer sees the world; nullopt when the
  // ray meets nothing (the background).
  std::optional<RayHit> CastRay(const RenderWorld& world, const Eigen::Vector3d& origin,
                                const Eigen::Vector3d& direction, int hidden_robot = -1) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace corral
