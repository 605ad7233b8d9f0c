// The team's world for the renderer, and one robot's simulated camera.
#include "corral/pipeline/sim_camera.h"

#include <sstream>

#include "corral/perception/mount.h"

namespace corral {

RenderWorld TeamRenderWorld(const Team& team, const RenderFloor& floor, const Pose2& object,
                            const std::map<int, Pose2>& robots) {
  RenderWorld w;
  w.floor = floor;
  RenderObject& o = w.object.emplace();
  o.polygon = *TaggedPolygon(team);
  o.world_from_object = object;
  o.height = team.object.height;
  o.colour = team.object.colour;
  o.tag_ids = team.object.tags.ids;
  o.tag_size = team.object.tags.size;
  o.tag_margin = team.object.tags.margin;
  for (size_t i = 0; i < team.scene.robots.size(); ++i) {
    const RobotLook& look = team.robots[i];
    const auto pose = robots.find(look.id);
    if (pose == robots.end()) continue;
    RenderRobot r;
    r.id = look.id;
    r.world_from_robot = pose->second;
    r.footprint = team.scene.robots[i].footprint;
    r.height = look.height;
    r.collar_z0 = look.collar.z0;
    r.collar_z1 = look.collar.z1;
    r.collar = look.collar.colour;
    r.robot_from_camera = DownLookingMount(look.camera_height, look.camera_yaw);
    w.robots.push_back(r);
  }
  if (team.scene.goal) {
    w.goal = RenderGoal{*team.scene.goal, team.goal_marker.radius, team.goal_marker.colour};
  }
  return w;
}

CameraSensor DownLookingSensor(const Camera& camera, const RobotLook& look, double rate_hz) {
  CameraSensor s;
  s.camera_model = "omni";
  const Eigen::VectorXd p = camera.Params();
  s.intrinsics = {p[0], p[1], p[2], p[3], p[4]};
  s.distortion_model = "radtan";
  s.distortion_coefficients = {p[5], p[6], p[7], p[8]};
  s.width = camera.width;
  s.height = camera.height;
  s.rate_hz = rate_hz;
  const Eigen::Matrix4d t = DownLookingMount(look.camera_height, look.camera_yaw).matrix();
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) s.T_BS[4 * r + c] = t(r, c);
  }
  return s;
}

std::optional<std::pair<int, int>> SimCameraSize(const std::string& spec) {
  if (spec == "sim") return std::pair{640, 480};
  if (spec.rfind("sim:", 0) != 0) return std::nullopt;
  std::istringstream in(spec.substr(4));
  int width = 0, height = 0;
  char x = 0;
  if (!(in >> width >> x >> height) || x != 'x' || in.peek() != EOF || width < 16 || height < 16) {
    return std::nullopt;
  }
  return std::pair{width, height};
}

RenderOptions SimCameraOptions(const Team& team) {
  RenderOptions o;
  o.supersampling = 1;
  o.noise_sigma = 2.0;
  o.tag_family = team.object.tags.family;
  return o;
}

std::optional<SimCamera> SimCamera::Create(const Team& team, int id, int width, int height,
                                           const RenderOptions& options, std::string* error) {
  const RobotLook* look = team.Robot(id);
  if (!look) {
    *error = "robot " + std::to_string(id) + ": not in the team";
    return std::nullopt;
  }
  if (!TaggedPolygon(team)) {
    *error = "object: a simulated camera needs an object with a body (a polygon or a circle)";
    return std::nullopt;
  }
  if (width < 16 || height < 16) {
    *error = "camera size " + std::to_string(width) + "x" + std::to_string(height) +
             ": at least 16x16 px";
    return std::nullopt;
  }
  std::string why;
  if (!options.IsValid(&why)) {
    *error = "render options: " + why;
    return std::nullopt;
  }
  Camera camera = DownLookingOmniCamera(width, height);
  Renderer renderer(MakeRenderCamera(camera), options);
  return SimCamera(team, id, std::move(camera),
                   DownLookingMount(look->camera_height, look->camera_yaw), std::move(renderer));
}

CameraSensor SimCamera::Sensor(double rate_hz) const {
  return DownLookingSensor(camera_, *team_.Robot(id_), rate_hz);
}

bool SimCamera::Render(Nanoseconds stamp, const Pose2& object, const std::map<int, Pose2>& robots,
                       cv::Mat* image, std::string* error) const {
  if (!robots.count(id_)) {
    *error = "robot " + std::to_string(id_) + ": no pose to render its camera from";
    return false;
  }
  const RenderWorld world = TeamRenderWorld(team_, RenderFloor{}, object, robots);
  if (!renderer_.WorldValid(world, error)) return false;
  const uint64_t noise_seed = static_cast<uint64_t>(stamp.count()) * 31 + id_;
  *image = renderer_.RenderRobotView(world, id_, noise_seed).image;
  return true;
}

}  // namespace corral
