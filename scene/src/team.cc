// Team files: the look of robots and object (the parsing lives with the
// scene parser in scene.cc), tag geometry and the complete YAML writer.
#include "corral/scene/team.h"

#include <cstdio>
#include <cstdlib>
#include <sstream>

namespace corral {
namespace {

// Shortest text that reads back to the same double.
std::string Num(double v) {
  char buf[32];
  for (int precision = 6; precision <= 17; ++precision) {
    std::snprintf(buf, sizeof(buf), "%.*g", precision, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}

std::string List(std::initializer_list<double> values) {
  std::string s = "[";
  for (const double v : values) s += (s.size() > 1 ? ", " : "") + Num(v);
  return s + "]";
}

std::string Colour(const Rgb& c) { return List({double(c.r), double(c.g), double(c.b)}); }

std::string PolygonYaml(const ConvexPolygon& p) {
  std::string s = "[";
  for (int i = 0; i < p.size(); ++i) {
    s += (i ? ", " : "") + List({p.vertex(i).x(), p.vertex(i).y()});
  }
  return s + "]";
}

std::string ShapeYaml(const Footprint& f) {
  if (f.polygon()) return "{polygon: " + PolygonYaml(*f.polygon()) + "}";
  if (f.kind() == Footprint::Kind::kPoint) return "point";
  return "{circle: " + Num(f.radius()) + "}";
}

std::string PoseYaml(const Pose2& p) { return List({p.t.x(), p.t.y(), p.theta}); }

}  // namespace

const RobotLook* Team::Robot(int id) const {
  for (const RobotLook& r : robots) {
    if (r.id == id) return &r;
  }
  return nullptr;
}

std::optional<ConvexPolygon> TaggedPolygon(const Team& team) {
  const Footprint& object = team.scene.object;
  if (object.polygon()) return *object.polygon();
  const int faces = static_cast<int>(team.object.tags.ids.size());
  if (object.kind() != Footprint::Kind::kCircle || faces < 3) return std::nullopt;
  return ConvexPolygon::Regular(faces, object.radius());
}

std::vector<ObjectTag> ObjectTags(const Team& team) {
  // Tag coordinates of corner c (apriltag.c): x right, y down on the tag.
  static constexpr int kCornerX[4] = {-1, 1, 1, -1};
  static constexpr int kCornerY[4] = {1, 1, -1, -1};
  std::vector<ObjectTag> tags;
  const std::optional<ConvexPolygon> polygon = TaggedPolygon(team);
  if (!polygon) return tags;
  const TagLayout& layout = team.object.tags;
  for (int f = 0; f < polygon->size() && f < static_cast<int>(layout.ids.size()); ++f) {
    if (layout.ids[f] < 0) continue;
    const Vec2 along = polygon->Edge(f).normalized();
    const Vec2 mid = polygon->vertex(f) + polygon->Edge(f) / 2;
    ObjectTag tag{layout.ids[f], f, {}};
    for (int c = 0; c < 4; ++c) {
      const Vec2 xy = mid + along * (kCornerX[c] * layout.size / 2);
      tag.corners_in_object[c] = {xy.x(), xy.y(),
                                  team.object.height / 2 - kCornerY[c] * layout.size / 2};
    }
    tags.push_back(tag);
  }
  return tags;
}

std::string TeamYaml(const Team& team) {
  const Scene& s = team.scene;
  std::ostringstream y;
  y << "name: " << s.name << "\n";
  y << "object:\n";
  if (const auto& p = s.object.polygon()) {
    y << "  polygon: " << PolygonYaml(*p) << "\n";
  } else {
    y << "  circle: " << Num(s.object.radius()) << "\n";
  }
  y << "  pose: " << PoseYaml(s.object_pose) << "\n";
  y << "  height: " << Num(team.object.height) << "\n";
  y << "  colour: " << Colour(team.object.colour) << "\n";
  if (TaggedPolygon(team)) {
    const TagLayout& t = team.object.tags;
    y << "  tags: {family: " << t.family << ", size: " << Num(t.size)
      << ", margin: " << Num(t.margin) << ", ids: [";
    for (size_t i = 0; i < t.ids.size(); ++i) y << (i ? ", " : "") << t.ids[i];
    y << "]}\n";
  }
  y << "robots:\n";
  for (size_t i = 0; i < s.robots.size(); ++i) {
    const corral::Robot& r = s.robots[i];
    const RobotLook& look = team.robots[i];
    y << "  - id: " << r.id << "\n";
    y << "    pose: " << PoseYaml(r.pose) << "\n";
    y << "    footprint: " << ShapeYaml(r.footprint) << "\n";
    y << "    height: " << Num(look.height) << "\n";
    y << "    collar: {rgb: " << Colour(look.collar.colour)
      << ", z: " << List({look.collar.z0, look.collar.z1});
    if (const auto& h = look.collar.hsv) {
      y << ", hsv: {h: " << List({h->h_min, h->h_max}) << ", s: " << List({h->s_min, h->s_max})
        << ", v: " << List({h->v_min, h->v_max}) << "}";
    }
    y << "}\n";
    y << "    camera: {height: " << Num(look.camera_height) << ", yaw: " << Num(look.camera_yaw)
      << "}\n";
  }
  if (s.rotation)
    y << "rotation: {theta_range: " << List({s.rotation->theta_min, s.rotation->theta_max})
      << "}\n";
  if (s.goal) y << "goal: " << List({s.goal->x(), s.goal->y()}) << "\n";
  y << "goal_marker: {radius: " << Num(team.goal_marker.radius)
    << ", rgb: " << Colour(team.goal_marker.colour) << "}\n";
  return y.str();
}

}  // namespace corral
