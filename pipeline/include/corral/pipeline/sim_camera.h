// Simulated robot cameras: a team's world as the renderer draws it (scene,
// looks and tags from the team file), and one robot's down-looking
// omnidirectional camera rendered from world poses. `corral render` records
// datasets through it; `corral node --camera sim` sees through it live.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <utility>

#include <Eigen/Geometry>
#include <opencv2/core/mat.hpp>

#include "corral/datasets/dataset.h"
#include "corral/perception/camera_model.h"
#include "corral/scene/team.h"
#include "corral/sim/renderer.h"

namespace corral {

// The world with the object and the robots at these world poses (id ->
// pose; team robots missing from the map are left out). Precondition: the
// team's object is a polygon.
RenderWorld TeamRenderWorld(const Team& team, const RenderFloor& floor, const Pose2& object,
                            const std::map<int, Pose2>& robots);

// The sensor.yaml of robot `look`'s down-looking camera (omni model, T_BS
// from its mount height and yaw) at `rate_hz`.
CameraSensor DownLookingSensor(const Camera& camera, const RobotLook& look, double rate_hz);

// The size a `--camera` spec asks for: "sim" (640x480) or "sim:WIDTHxHEIGHT"
// (each at least 16 px); nothing for anything else.
std::optional<std::pair<int, int>> SimCameraSize(const std::string& spec);

// What `corral node --camera sim` renders with: one ray per pixel (speed),
// noise sigma 2 grey levels, the team's tag family.
RenderOptions SimCameraOptions(const Team& team);

class SimCamera {
 public:
  // Robot `id`'s camera: DownLookingOmniCamera(width, height) on the mount
  // its look gives (height and yaw). Nothing, with the reason in *error, for
  // an id not in the team, an object without faces for tags, a size below
  // 16 px or invalid options.
  static std::optional<SimCamera> Create(const Team& team, int id, int width, int height,
                                         const RenderOptions& options, std::string* error);

  int id() const { return id_; }  // the robot whose camera this is
  const Camera& camera() const { return camera_; }
  const Eigen::Isometry3d& robot_from_camera() const { return robot_from_camera_; }
  CameraSensor Sensor(double rate_hz) const;

  // The robot's view (itself hidden) of the world at these poses at `stamp`,
  // into *image (BGR). The noise is seeded by the stamp and the robot, so
  // every process renders the same image of the same instant (a recorder
  // sees what the robot saw). False, with the reason in *error, when the
  // robot is not among `robots` or the world cannot be rendered.
  bool Render(Nanoseconds stamp, const Pose2& object, const std::map<int, Pose2>& robots,
              cv::Mat* image, std::string* error) const;

 private:
  SimCamera(Team team, int id, Camera camera, const Eigen::Isometry3d& robot_from_camera,
            Renderer renderer)
      : team_(std::move(team)),
        id_(id),
        camera_(std::move(camera)),
        robot_from_camera_(robot_from_camera),
        renderer_(std::move(renderer)) {}
  Team team_;
  int id_;  // of the robot whose camera this is
  Camera camera_;
  Eigen::Isometry3d robot_from_camera_;
  Renderer renderer_;
};

}  // namespace corral
