// Team files (docs/design.md, Formats): a scene whose robots also carry their look (body
// height, collar colour and band, camera mount) and whose object carries its
// tag layout, so the renderer draws what the detectors look for. Every key has
// a default, so any scene or scenario file is also a team file.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "corral/scene/scene.h"

namespace corral {

// A colour, 8 bits per channel, in RGB order.
struct Rgb {
  uint8_t r = 0, g = 0, b = 0;
  friend bool operator==(const Rgb&, const Rgb&) = default;
};

// An HSV box: hue in degrees [0, 360) (h_min > h_max wraps through 0),
// saturation and value in [0, 1].
struct HsvRange {
  double h_min = 0, h_max = 360;
  double s_min = 0, s_max = 1;
  double v_min = 0, v_max = 1;
  friend bool operator==(const HsvRange&, const HsvRange&) = default;
};

// A robot's coloured band: `robots[].collar: {rgb: [r, g, b], z: [z0, z1],
// hsv: {h: [..], s: [..], v: [..]}}`.
struct CollarLook {
  Rgb colour;                   // as rendered, and the detector's reference
  std::optional<HsvRange> hsv;  // the detector's range when given (learned or measured)
  double z0 = 0.15;             // band bottom above the floor [m]
  double z1 = 0.22;             // band top [m]
  double MidHeight() const { return (z0 + z1) / 2; }
};

struct RobotLook {
  int id = 0;
  double height = 0.3;  // `robots[].height`: the body prism [m]
  CollarLook collar;
  // `robots[].camera: {height, yaw}`: a down-looking camera on the robot's
  // axis at this height above the floor [m], turned by yaw [rad]; sensor.yaml's
  // T_BS is built from it (perception's DownLookingMount).
  double camera_height = 0.45;
  double camera_yaw = 0.0;
};

// `object.tags: {family, size, margin, ids: [...]}`: ids[i] is the tag
// centred on face i (vertex i to i + 1, body frame), -1 for a bare face. The
// faces are those of TaggedPolygon.
struct TagLayout {
  std::string family = "tag36h11";
  double size = 0.1;     // the tag's black square edge (AprilTag's tagsize) [m]
  double margin = 0.02;  // white border around it [m]
  std::vector<int> ids;
};

struct ObjectLook {
  double height = 0.2;  // `object.height`: the prism [m]
  Rgb colour{200, 170, 90};
  TagLayout tags;
};

// `goal_marker: {radius, rgb}`: a disc painted on the floor at the goal.
struct GoalLook {
  double radius = 0.15;  // [m]
  Rgb colour{40, 170, 60};
};

struct Team {
  Scene scene;
  std::vector<RobotLook> robots;  // per scene.robots entry, same order
  ObjectLook object;
  GoalLook goal_marker;

  // The look of robot `id`, nullptr when there is none.
  const RobotLook* Robot(int id) const;
};

// The prism the object's tags sit on and the renderer draws, body frame: the
// object's polygon; for a circular object the regular polygon inscribed in
// its circle, one face per tags.ids entry, vertex 0 on +x (a round body
// wearing flat tag plates: faces at most r (1 - cos(pi / n)) inside the
// circle the physics and the closure test use); nullopt for a point object.
std::optional<ConvexPolygon> TaggedPolygon(const Team& team);

// The 4 corners of a tag in the object's body frame [m], in the AprilTag
// library's order (apriltag_detection_t::p): seen from outside the face,
// bottom-left, bottom-right, top-right, top-left; the tag centred on its face
// at half the object's height.
struct ObjectTag {
  int id = 0;
  int face = 0;
  std::array<Eigen::Vector3d, 4> corners_in_object;
};
std::vector<ObjectTag> ObjectTags(const Team& team);

struct TeamDocument {
  int document = 0;
  std::optional<Team> team;
  std::optional<SceneError> error;
  std::vector<SceneError> warnings;
};

// Pairs (i, j), i < j, of indices into team.robots whose collars the collar
// detector cannot tell apart: the same colour (and HSV range, when both have
// one) and bands whose (z1 - z0) / (camera height - mid-band height) differ
// by less than 1.5x for some camera height of the team.
std::vector<std::pair<size_t, size_t>> LookAlikeCollars(const Team& team);

// Parses every document as a scene (ParseScenes) and then its team keys, with
// the defaults: collar colours from a palette of 11 well separated hues in
// robot order on the default band, robots 12-22 the same hues on the body's
// top 14 cm, and on a polygonal object a tag centred on every face, ids 0, 1, ...,
// sized to the shortest face (size = min(shortest face, height) / 1.4, margin
// 0.15 size). Refusals name the file, document, field and reason.
std::vector<TeamDocument> ParseTeams(std::string_view text, const std::string& file);
std::vector<TeamDocument> LoadTeams(const std::filesystem::path& path);

// The whole team as a YAML document with every key explicit (the scene's
// name, object, robots and goal, and each look); ParseTeams reads it back to
// the same Team.
std::string TeamYaml(const Team& team);

}  // namespace corral
