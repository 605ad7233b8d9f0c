// Scenes for POV-Ray 3.7, a renderer nobody on the team wrote: the
// renderer's worlds (and calibration targets) written as .pov files seen
// through POV-Ray's equidistant `fisheye` camera, rendered by the `povray`
// program as a subprocess, with lens effects added afterwards. World frame:
// z up, the floor at z = 0; lengths in metres.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core/mat.hpp>

#include "corral/calib/target.h"
#include "corral/control/geometry.h"
#include "corral/perception/camera_model.h"
#include "corral/scene/team.h"
#include "corral/sim/renderer.h"

namespace corral {

// POV-Ray's `fisheye` camera, an equidistant lens: a ray at angle theta from
// the optical axis and azimuth phi in the image (x right, y down) lands at
// (cu + f theta cos phi, cv + f theta sin phi) [px] with cu = (width - 1) / 2,
// cv = (height - 1) / 2 and f = (height / 2) / (angle / 2), angle in
// radians: the scene gives `right` width / height times as long as `up`, so
// the image circle of the full `angle` is round with diameter `height`
// (POV-Ray scales the horizontal image coordinate by |right| / |up|; with
// right and up of equal length the circle would be an ellipse filling the
// frame). Outside the circle POV-Ray traces no ray (black).
struct PovFisheye {
  int width = 640;         // [px]
  int height = 480;        // [px]
  double angle_deg = 200;  // full field of view across the image circle [deg]

  double Focal() const;  // f [px / rad]
  bool IsValid(std::string* error) const;
};

// The lens as a Kannala-Brandt camera (Kalibr's pinhole + equidistant) with
// k1..k4 = 0, which describes it exactly.
Camera PovFisheyeCamera(const PovFisheye& lens);

// The .pov `camera` statement of the lens at world_from_camera (the camera
// model's frame: z along the optical axis, x right and y down in the image).
std::string PovCamera(const Eigen::Isometry3d& world_from_camera, const PovFisheye& lens);

// Furniture on the floor of the room around the team.
struct PovFurniture {
  enum class Kind { kCabinet, kTable, kShelf };
  Kind kind = Kind::kCabinet;
  Pose2 world_from_piece;      // centre of its footprint
  Vec2 size = Vec2(0.6, 0.4);  // footprint extent along the piece's x, y [m]
  double height = 0.8;         // [m]
  Rgb colour{150, 110, 70};
};

// What POV-Ray adds to the renderer's world: a room with walls, a ceiling and
// furniture, an area light casting soft shadows, a textured floor, and the
// camera robot's own body and mast.
struct PovStyle {
  // The room's walls stand on the rectangle [room_min, room_max] (floor
  // frame) [m].
  Vec2 room_min = Vec2(-4, -4);
  Vec2 room_max = Vec2(4, 4);
  double room_height = 2.6;  // ceiling [m]
  Rgb wall{200, 196, 186};
  std::vector<PovFurniture> furniture;
  // A square area light of this edge under the ceiling above this point,
  // sampled light_samples x light_samples (adaptive), and a shadowless fill.
  Vec2 light_xy = Vec2(0, 0);
  double light_size = 1.2;  // [m]
  int light_samples = 3;
  double ambient = 0.12;  // every surface's ambient term
  // POV-Ray's adaptive anti-aliasing (+A threshold, +R depth); 0 none.
  double antialias = 0.2;
  int antialias_depth = 2;
  // The camera robot's mast from its body's top to just below the camera.
  double mast_radius = 0.012;  // [m]
  Rgb mast{60, 60, 64};

  bool IsValid(std::string* error) const;
};

// A room fitted around the points (start poses, the goal) with `margin` on
// each side, its light over their centre, and furniture along the walls:
// a cabinet coloured like collar_like (a decoy for the collar detector), a
// table and a shelf.
PovStyle RoomAround(const std::vector<Vec2>& points, double margin, const Rgb& collar_like);

// The .pov text of `world` seen from world_from_camera (the camera model's
// frame: z along the optical axis, x right and y down in the image) through
// `lens`: floor, goal marker, object with its tags (`tag_family`), robots
// with their collars, walls and boxes of the world, and the style's room.
// Robot camera_robot (-1: none) is drawn with its mast; the renderer's
// hidden-robot convention does not apply, a robot sees its own body.
// Preconditions: lens and style valid, `tag_family` one of tag36h11, tag25h9,
// tag16h5 with the world's tag ids in it.
std::string PovScene(const RenderWorld& world, const Eigen::Isometry3d& world_from_camera,
                     const PovFisheye& lens, const PovStyle& style, const std::string& tag_family,
                     int camera_robot = -1);

// Robot robot_id's view: its mount (RenderRobot::robot_from_camera) on its
// pose, its own body and mast in the scene. Precondition: the world holds it.
std::string PovRobotScene(const RenderWorld& world, int robot_id, const PovFisheye& lens,
                          const PovStyle& style, const std::string& tag_family);

// The .pov text of a checkerboard target (white sheet with a one-square white
// margin, its inner corners at target.Points()) at camera_from_target in front
// of the lens, before a plain wall, lit from behind the camera. Precondition:
// a checkerboard target.
std::string PovTargetScene(const CalibrationTarget& target,
                           const Eigen::Isometry3d& camera_from_target, const PovFisheye& lens,
                           const PovStyle& style);

// `views` poses of the target in front of the lens, spread over its field of
// view: the target spanning 60-85 deg, its centre in a direction up to
// max_off_axis_deg from the optical axis (evenly over that cap), facing the
// lens (its z away from the camera), tilted up to 35 deg about its x and y
// axes and turned up to 30 deg about z, every inner corner 4 deg inside the
// image circle and 8 px inside the image. Fewer poses than `views` when some
// cannot be placed (a target too large for the lens); deterministic in seed.
std::vector<Eigen::Isometry3d> TargetViewPoses(const CalibrationTarget& target,
                                               const PovFisheye& lens, int views, uint64_t seed,
                                               double max_off_axis_deg = 70);

// The povray program: $PATH searched for `povray`; nothing, with the reason,
// when it is not there.
std::optional<std::filesystem::path> FindPovray(std::string* error);

// Renders `scene` with `povray` into *image (CV_8UC3, BGR) at the lens's size,
// working in work_dir (an existing folder, which POV-Ray's file security
// allows: the child runs there), on `threads` threads. False with the reason
// (the end of POV-Ray's log) when povray fails.
bool RenderPov(const std::filesystem::path& povray, const std::string& scene,
               const PovFisheye& lens, const PovStyle& style, const std::filesystem::path& work_dir,
               int threads, cv::Mat* image, std::string* error);

// What a real lens and sensor add to a rendered frame, in this order:
// vignetting (brightness times 1 - vignetting (r / R)^2, r the distance from
// the lens centre, R the image circle's radius, clamped at R), a Gaussian
// blur of sigma blur_sigma [px], additive Gaussian noise of sigma
// noise_sigma [8-bit grey levels] drawn from seed.
struct LensEffects {
  double vignetting = 0.2;
  double blur_sigma = 0.0;
  double noise_sigma = 1.5;
};
void ApplyLensEffects(const PovFisheye& lens, const LensEffects& effects, uint64_t seed,
                      cv::Mat* image);

}  // namespace corral
