// Simulated robot cameras: a team's world as the renderer draws it (scene,
// looks and tags from the team file), and one robot's down-looking
// omnidirectional camera rendered from world poses. `corral render` records
// datasets through it; `corral node --camera sim` sees through it live.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>

#include <Eigen/Geometry>
#include <opencv2/core/mat.hpp>

#include "corral/perception/camera_model.h"
#include "corral/scene/team.h"
#include "corral/sim/renderer.h"

namespace corral {

// The world with the object and the robots at these world poses (id ->
// pose; team robots missing from the map are left out). Precondition: the
// team's object is a polygon.
RenderWorld TeamRenderWorld(const Team& team, const RenderFloor& floor, const Pose2& object,
                            const std::map<int, Pose2>& robots);

class SimCamera {
 public:
  // Robot `id`'s camera: DownLookingOmniCamera(width, height) on the mount
  // its look gives (height and yaw). Nothing, with the reason in *error, for
  // an id not in the team, an object without faces for tags, a size below
  // 16 px or invalid options.
  static std::optional<SimCamera> Create(const Team& team, int id, int width, int height,
                                         const RenderOptions& options, std::string* error);

  const Camera& camera() const { return camera_; }
  const Eigen::Isometry3d& robot_from_camera() const { return robot_from_camera_; }

  // The robot's view (itself hidden) of the world at these poses, into
  // *image (BGR). False, with the reason in *error, when the robot is not
  // among `robots` or the world cannot be rendered (a tag off its face).
  bool Render(const Pose2& object, const std::map<int, Pose2>& robots, uint64_t noise_seed,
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
  int id_;
  Camera camera_;
  Eigen::Isometry3d robot_from_camera_;
  Renderer renderer_;
};

}  // namespace corral
