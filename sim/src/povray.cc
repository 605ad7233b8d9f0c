// POV-Ray scene writer, subprocess and lens effects.
#include "corral/sim/povray.h"

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "corral/base/check.h"
#include "tag_family.h"

namespace corral {
namespace {

namespace fs = std::filesystem;
using Eigen::Vector3d;

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.9g", std::abs(v) < 1e-12 ? 0.0 : v);
  return buf;
}

std::string V(const Vector3d& v) {
  return "<" + Num(v.x()) + ", " + Num(v.y()) + ", " + Num(v.z()) + ">";
}

std::string Srgb(const Rgb& c, double scale = 1.0) {
  return "srgb <" + Num(scale * c.r / 255.0) + ", " + Num(scale * c.g / 255.0) + ", " +
         Num(scale * c.b / 255.0) + ">";
}

// POV-Ray's `matrix`: a point p maps to p.x ex + p.y ey + p.z ez + origin.
std::string Matrix(const Vector3d& ex, const Vector3d& ey, const Vector3d& ez,
                   const Vector3d& origin) {
  std::string m = "matrix <";
  for (const Vector3d* v : {&ex, &ey, &ez, &origin}) {
    m += Num(v->x()) + ", " + Num(v->y()) + ", " + Num(v->z()) + (v == &origin ? ">" : ", ");
  }
  return m;
}

std::string PoseMatrix(const Pose2& p) {
  const double c = std::cos(p.theta), s = std::sin(p.theta);
  return Matrix({c, s, 0}, {-s, c, 0}, {0, 0, 1}, {p.t.x(), p.t.y(), 0});
}

std::string Box(const Vector3d& lo, const Vector3d& hi, const std::string& rest) {
  return "box { " + V(lo) + ", " + V(hi) + " " + rest + " }\n";
}

// A convex polygon (world, counter-clockwise) extruded over z in [z0, z1],
// its sides pushed out by `grow` [m]: an intersection of half-spaces.
std::string Prism(const ConvexPolygon& p, double z0, double z1, double grow,
                  const std::string& texture) {
  std::string s = "intersection {\n";
  for (int i = 0; i < p.size(); ++i) {
    const Vec2 e = p.Edge(i).normalized();
    const Vec2 n(e.y(), -e.x());
    s += "  plane { " + V({n.x(), n.y(), 0}) + ", " + Num(n.dot(p.vertex(i)) + grow) + " }\n";
  }
  s += "  plane { z, " + Num(z1) + " }\n  plane { -z, " + Num(-z0) + " }\n  " + texture + "\n}\n";
  return s;
}

std::string Texture(const Rgb& c, double diffuse = 0.8, double specular = 0.0) {
  std::string t = "texture { pigment { " + Srgb(c) + " } finish { diffuse " + Num(diffuse);
  if (specular > 0) t += " specular " + Num(specular) + " roughness 0.05";
  return t + " } }";
}

// The tag on face f of the object: a white sheet of the tag with its margin,
// the black cells 0.3 mm proud of it, on the face's outside.
std::string PovTag(const RenderObject& o, const ConvexPolygon& world_polygon, int f,
                   const sim_internal::TagFamily& family) {
  const int border = family.border();
  const std::vector<uint8_t> cells = family.Cells(o.tag_ids[f]);
  const Vec2 along = world_polygon.Edge(f).normalized();
  const Vec2 mid = world_polygon.vertex(f) + world_polygon.Edge(f) / 2;
  const Vector3d ex(along.x(), along.y(), 0), ey(0, 0, -1), ez(along.y(), -along.x(), 0);
  const double s = o.tag_size, c = s / border, m = o.tag_margin;
  const Vector3d top_left = Vector3d(mid.x(), mid.y(), o.height / 2 + s / 2) - ex * (s / 2);
  std::string t =
      "union {\n  " + Box({-m, -m, 0}, {s + m, s + m, 0.0004}, Texture({235, 235, 230}, 0.85));
  for (int y = 0; y < border; ++y) {
    for (int x = 0; x < border;) {
      if (cells[y * border + x]) {
        ++x;
        continue;
      }
      int x1 = x;
      while (x1 < border && !cells[y * border + x1]) ++x1;
      t += "  " + Box({x * c, y * c, 0}, {x1 * c, (y + 1) * c, 0.0007}, "texture { T_Black }");
      x = x1;
    }
  }
  return t + "  " + Matrix(ex, ey, ez, top_left) + "\n}\n";
}

std::string PovRobot(const RenderRobot& r, bool with_mast, const PovStyle& style) {
  const std::string body = Texture(r.body, 0.75, 0.15);
  std::string s;
  const Vec2 c = r.world_from_robot.t;
  const auto cylinder = [&](double z0, double z1, double radius, const std::string& tex) {
    return "cylinder { " + V({c.x(), c.y(), z0}) + ", " + V({c.x(), c.y(), z1}) + ", " +
           Num(radius) + " " + tex + " }\n";
  };
  const std::string collar = Texture(r.collar, 0.8);
  constexpr double kBand = 0.001;  // the collar band stands this far out of the body [m]
  switch (r.footprint.kind()) {
    case Footprint::Kind::kPolygon: {
      const ConvexPolygon p = r.footprint.polygon()->Transformed(r.world_from_robot);
      s += Prism(p, 0, r.height, 0, body);
      s += Prism(p, r.collar_z0, r.collar_z1, kBand, collar);
      break;
    }
    case Footprint::Kind::kCircle:
    case Footprint::Kind::kPoint: {
      const double radius = r.footprint.kind() == Footprint::Kind::kCircle
                                ? r.footprint.radius()
                                : RenderOptions{}.point_robot_radius;
      s += cylinder(0, r.height, radius, body);
      s += cylinder(r.collar_z0, r.collar_z1, radius + kBand, collar);
      break;
    }
  }
  if (with_mast) {
    const Eigen::Isometry3d world_from_camera =
        Eigen::Translation3d(c.x(), c.y(), 0) *
        Eigen::AngleAxisd(r.world_from_robot.theta, Vector3d::UnitZ()) * r.robot_from_camera;
    const Vector3d cam = world_from_camera.translation();
    constexpr double kBelowLens = 0.02;  // the mast stops under the lens [m]
    if (cam.z() - kBelowLens > r.height) {
      s += "cylinder { " + V({cam.x(), cam.y(), r.height - 0.001}) + ", " +
           V({cam.x(), cam.y(), cam.z() - kBelowLens}) + ", " + Num(style.mast_radius) + " " +
           Texture(style.mast, 0.7, 0.3) + " }\n";
    }
  }
  return s;
}

std::string Furniture(const PovFurniture& f) {
  const double hx = f.size.x() / 2, hy = f.size.y() / 2, h = f.height;
  const std::string tex = Texture(f.colour, 0.75, 0.05);
  std::string parts;
  switch (f.kind) {
    case PovFurniture::Kind::kCabinet:
      parts += Box({-hx, -hy, 0}, {hx, hy, h}, tex);
      parts += Box({-hx + 0.03, -hy - 0.004, 0.04}, {-0.005, -hy, h - 0.03}, tex);
      parts += Box({0.005, -hy - 0.004, 0.04}, {hx - 0.03, -hy, h - 0.03}, tex);
      parts += Box({-0.04, -hy - 0.02, h * 0.6}, {-0.02, -hy - 0.004, h * 0.6 + 0.12},
                   "texture { T_Metal }");
      parts += Box({0.02, -hy - 0.02, h * 0.6}, {0.04, -hy - 0.004, h * 0.6 + 0.12},
                   "texture { T_Metal }");
      break;
    case PovFurniture::Kind::kTable: {
      parts += Box({-hx, -hy, h - 0.035}, {hx, hy, h}, tex);
      constexpr double kLeg = 0.045;
      for (const double sx : {-1.0, 1.0}) {
        for (const double sy : {-1.0, 1.0}) {
          const double x = sx * (hx - 0.06), y = sy * (hy - 0.06);
          parts += Box({x - kLeg / 2, y - kLeg / 2, 0}, {x + kLeg / 2, y + kLeg / 2, h - 0.035},
                       "texture { T_Metal }");
        }
      }
      break;
    }
    case PovFurniture::Kind::kShelf: {
      constexpr double kBoard = 0.025;
      parts += Box({-hx, -hy, 0}, {-hx + kBoard, hy, h}, tex);
      parts += Box({hx - kBoard, -hy, 0}, {hx, hy, h}, tex);
      parts += Box({-hx, hy - 0.01, 0}, {hx, hy, h}, tex);
      for (int k = 0; k < 5; ++k) {
        const double z = 0.05 + k * (h - 0.05 - kBoard) / 4;
        parts += Box({-hx, -hy, z}, {hx, hy, z + kBoard}, tex);
        // Books of several colours on the shelves but the top one.
        if (k == 4) continue;
        static const Rgb kBooks[] = {{150, 40, 40}, {40, 70, 120}, {200, 190, 160}, {50, 100, 60}};
        double x = -hx + kBoard + 0.01;
        for (int b = 0; x < hx - kBoard - 0.05; ++b) {
          const double w = 0.025 + 0.015 * ((b * 7 + k * 3) % 3);
          const double bh = 0.16 + 0.04 * ((b * 5 + k) % 3);
          parts += Box({x, -hy + 0.03, z + kBoard}, {x + w, hy - 0.03, z + kBoard + bh},
                       Texture(kBooks[(b + k) % 4], 0.8));
          x += w + 0.004;
        }
      }
      break;
    }
  }
  return "union {\n" + parts + PoseMatrix(f.world_from_piece) + "\n}\n";
}

std::string Header(const PovStyle& style) {
  return "#version 3.7;\n"
         "global_settings { assumed_gamma 1.0 max_trace_level 5 }\n"
         "#default { finish { ambient " +
         Num(style.ambient) +
         " diffuse 0.8 } }\n"
         "#declare T_Black = texture { pigment { srgb <0.06, 0.06, 0.06> } finish { diffuse 0.8 } "
         "}\n"
         "#declare T_Metal = texture { pigment { srgb <0.55, 0.56, 0.58> } finish { diffuse 0.6 "
         "specular 0.4 roughness 0.02 } }\n";
}

}  // namespace

std::string PovCamera(const Eigen::Isometry3d& world_from_camera, const PovFisheye& lens) {
  const Eigen::Matrix3d r = world_from_camera.linear();
  const double aspect = static_cast<double>(lens.width) / lens.height;
  return "camera { fisheye location " + V(world_from_camera.translation()) + " direction " +
         V(r.col(2)) + " right " + V(r.col(0) * aspect) + " up " + V(-r.col(1)) + " angle " +
         Num(lens.angle_deg) + " }\n";
}

double PovFisheye::Focal() const {
  return (height / 2.0) / (angle_deg / 2 * std::numbers::pi / 180);
}

bool PovFisheye::IsValid(std::string* error) const {
  if (width < 16 || height < 16 || width > 8192 || height > 8192) {
    if (error) *error = "lens: the image size must be 16..8192 px each way";
    return false;
  }
  if (!(angle_deg >= 60 && angle_deg <= 300)) {
    if (error) *error = "lens: angle must be in [60, 300] deg";
    return false;
  }
  return true;
}

Camera PovFisheyeCamera(const PovFisheye& lens) {
  const double f = lens.Focal();
  KannalaBrandtCamera<double>::Params p;
  p << f, f, (lens.width - 1) / 2.0, (lens.height - 1) / 2.0, 0, 0, 0, 0;
  return {KannalaBrandtCamera<double>(p), lens.width, lens.height};
}

bool PovStyle::IsValid(std::string* error) const {
  auto fail = [&](const std::string& why) {
    if (error) *error = "povray style: " + why;
    return false;
  };
  if (!(room_max.x() > room_min.x() && room_max.y() > room_min.y())) {
    return fail("the room must have room_max > room_min");
  }
  if (!(room_height > 0.5)) return fail("room_height must be > 0.5 m");
  if (!(light_size > 0) || light_samples < 1 || light_samples > 16) {
    return fail("light_size must be > 0 and light_samples 1..16");
  }
  if (!(ambient >= 0 && ambient <= 1)) return fail("ambient must be in [0, 1]");
  if (!(antialias >= 0) || antialias_depth < 1 || antialias_depth > 9) {
    return fail("antialias must be >= 0 and antialias_depth 1..9");
  }
  if (!(mast_radius > 0)) return fail("mast_radius must be > 0");
  return true;
}

PovStyle RoomAround(const std::vector<Vec2>& points, double margin, const Rgb& collar_like) {
  PovStyle s;
  Vec2 lo = points.empty() ? Vec2::Zero() : points[0], hi = lo;
  for (const Vec2& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  s.room_min = lo - Vec2(margin, margin);
  s.room_max = hi + Vec2(margin, margin);
  s.light_xy = (lo + hi) / 2;
  const Vec2& a = s.room_min;
  const Vec2& b = s.room_max;
  // Backs to the walls: a cabinet in the collar's colour on the -y wall, a
  // table in the +x, +y corner, a shelf on the -x wall.
  s.furniture.push_back({PovFurniture::Kind::kCabinet,
                         Pose2(a.x() + 0.35 * (b.x() - a.x()), a.y() + 0.23, 0), Vec2(0.8, 0.45),
                         0.85, collar_like});
  s.furniture.push_back({PovFurniture::Kind::kTable, Pose2(b.x() - 0.7, b.y() - 0.5, 0),
                         Vec2(1.2, 0.7), 0.74, Rgb{140, 100, 60}});
  s.furniture.push_back({PovFurniture::Kind::kShelf,
                         Pose2(a.x() + 0.18, a.y() + 0.6 * (b.y() - a.y()), -std::numbers::pi / 2),
                         Vec2(0.9, 0.34), 1.8, Rgb{170, 150, 120}});
  return s;
}

std::string PovScene(const RenderWorld& world, const Eigen::Isometry3d& world_from_camera,
                     const PovFisheye& lens, const PovStyle& style, const std::string& tag_family,
                     int camera_robot) {
  std::string error;
  CORRAL_CHECK(lens.IsValid(&error), error.c_str());
  CORRAL_CHECK(style.IsValid(&error), error.c_str());
  std::ostringstream s;
  s << Header(style) << PovCamera(world_from_camera, lens);
  const double lz = style.room_height - 0.05, ls = style.light_size;
  s << "light_source { " << V({style.light_xy.x(), style.light_xy.y(), lz})
    << " color rgb <1, 0.97, 0.92> area_light " << V({ls, 0, 0}) << ", " << V({0, ls, 0}) << ", "
    << style.light_samples << ", " << style.light_samples << " adaptive 1 circular orient }\n";
  s << "light_source { " << V({style.light_xy.x() + 1.5, style.light_xy.y() - 1.0, lz - 0.2})
    << " color rgb 0.2 shadowless }\n";
  // Floor: tiles of the world's floor cell in its two tones, a grain over
  // them, a faint bump. The checker is moved half a cell up so that z = 0
  // lies inside one layer of its cubes.
  const RenderFloor& fl = world.floor;
  s << "plane { z, 0\n  texture { pigment { checker " << Srgb(fl.light) << ", " << Srgb(fl.dark)
    << " translate <0, 0, 0.5> scale " << Num(fl.cell)
    << " } finish { diffuse 0.8 specular 0.08 roughness 0.03 } normal { bumps 0.08 scale 0.01 } }\n"
    << "  texture { pigment { granite color_map { [0 rgbt <0, 0, 0, 1>] [1 rgbt <0.15, 0.1, "
       "0.05, 0.55>] } scale 0.35 } }\n}\n";
  // Ceiling and walls with a skirting board.
  const Vec2 a = style.room_min, b = style.room_max;
  const double h = style.room_height, t = 0.1;
  s << "plane { -z, " << Num(-h) << " " << Texture({230, 230, 228}, 0.7) << " }\n";
  const std::string wall = Texture(style.wall, 0.8);
  s << Box({a.x() - t, a.y() - t, 0}, {a.x(), b.y() + t, h}, wall)
    << Box({b.x(), a.y() - t, 0}, {b.x() + t, b.y() + t, h}, wall)
    << Box({a.x() - t, a.y() - t, 0}, {b.x() + t, a.y(), h}, wall)
    << Box({a.x() - t, b.y(), 0}, {b.x() + t, b.y() + t, h}, wall);
  const std::string skirting = Texture({70, 60, 55}, 0.7);
  s << Box({a.x(), a.y(), 0}, {a.x() + 0.015, b.y(), 0.08}, skirting)
    << Box({b.x() - 0.015, a.y(), 0}, {b.x(), b.y(), 0.08}, skirting)
    << Box({a.x(), a.y(), 0}, {b.x(), a.y() + 0.015, 0.08}, skirting)
    << Box({a.x(), b.y() - 0.015, 0}, {b.x(), b.y(), 0.08}, skirting);
  // A door on the +y wall, a picture on the +x wall.
  const double door_x = a.x() + 0.7 * (b.x() - a.x());
  s << Box({door_x - 0.45, b.y() - 0.03, 0}, {door_x + 0.45, b.y(), 2.05},
           Texture({120, 90, 60}, 0.75, 0.1));
  const double pic_y = (a.y() + b.y()) / 2;
  s << Box({b.x() - 0.02, pic_y - 0.5, 1.1}, {b.x(), pic_y + 0.5, 1.8},
           "texture { pigment { gradient z color_map { [0 srgb <0.2, 0.35, 0.6>] [0.5 srgb "
           "<0.85, 0.7, 0.4>] [1 srgb <0.3, 0.5, 0.3>] } scale 0.7 translate <0, 0, 1.1> } }");
  for (const PovFurniture& f : style.furniture) s << Furniture(f);
  if (world.goal) {
    const RenderGoal& g = *world.goal;
    s << "cylinder { " << V({g.centre.x(), g.centre.y(), 0}) << ", "
      << V({g.centre.x(), g.centre.y(), 0.0008}) << ", " << Num(g.radius) << " "
      << Texture(g.colour, 0.8) << " }\n";
  }
  if (world.object) {
    const RenderObject& o = *world.object;
    const ConvexPolygon p = o.polygon.Transformed(o.world_from_object);
    s << Prism(p, 0, o.height, 0, Texture(o.colour, 0.8, 0.05));
    const sim_internal::TagFamily family(tag_family);
    for (int f = 0; f < p.size() && f < static_cast<int>(o.tag_ids.size()); ++f) {
      if (o.tag_ids[f] >= 0) s << PovTag(o, p, f, family);
    }
  }
  for (const RenderRobot& r : world.robots) s << PovRobot(r, r.id == camera_robot, style);
  for (const RenderWall& w : world.walls) {
    const Vec2 d = w.b - w.a;
    const double len = d.norm();
    const Vec2 u = d / len;
    s << "box { <0, " << Num(-w.thickness / 2) << ", 0>, <" << Num(len) << ", "
      << Num(w.thickness / 2) << ", " << Num(w.height) << "> " << Texture(w.colour) << " "
      << PoseMatrix(Pose2(w.a, std::atan2(u.y(), u.x()))) << " }\n";
  }
  for (const RenderBox& bx : world.boxes) {
    s << Box({-bx.size.x() / 2, -bx.size.y() / 2, 0}, {bx.size.x() / 2, bx.size.y() / 2, bx.height},
             Texture(bx.colour) + " " + PoseMatrix(bx.world_from_box));
  }
  return s.str();
}

std::string PovRobotScene(const RenderWorld& world, int robot_id, const PovFisheye& lens,
                          const PovStyle& style, const std::string& tag_family) {
  const auto r = std::find_if(world.robots.begin(), world.robots.end(),
                              [&](const RenderRobot& x) { return x.id == robot_id; });
  CORRAL_CHECK(r != world.robots.end(), "the world has no such robot");
  const Eigen::Isometry3d world_from_camera =
      Eigen::Translation3d(r->world_from_robot.t.x(), r->world_from_robot.t.y(), 0) *
      Eigen::AngleAxisd(r->world_from_robot.theta, Vector3d::UnitZ()) * r->robot_from_camera;
  return PovScene(world, world_from_camera, lens, style, tag_family, robot_id);
}

std::string PovTargetScene(const CalibrationTarget& target,
                           const Eigen::Isometry3d& camera_from_target, const PovFisheye& lens,
                           const PovStyle& style) {
  CORRAL_CHECK(target.type == CalibrationTarget::Type::kCheckerboard,
               "PovTargetScene draws checkerboards");
  std::string error;
  CORRAL_CHECK(lens.IsValid(&error), error.c_str());
  CORRAL_CHECK(style.IsValid(&error), error.c_str());
  std::ostringstream s;
  // The camera frame is the scene's frame.
  s << Header(style) << PovCamera(Eigen::Isometry3d::Identity(), lens);
  s << "background { srgb <0.42, 0.43, 0.45> }\n";
  const double ls = style.light_size;
  s << "light_source { <0.3, -1.2, -1.0> color rgb 1 area_light " << V({ls, 0, 0}) << ", "
    << V({0, ls, 0}) << ", " << style.light_samples << ", " << style.light_samples
    << " adaptive 1 circular orient }\n";
  s << "light_source { <-0.5, 0.5, -0.8> color rgb 0.25 shadowless }\n";
  // A wall far behind the board with a faint texture, so the background is
  // not flat.
  s << "plane { -z, -4 texture { pigment { bozo color_map { [0 srgb <0.45, 0.44, 0.42>] [1 srgb "
       "<0.6, 0.58, 0.55>] } scale 0.3 } } }\n";
  const double cs = target.col_spacing, rs = target.row_spacing;
  // The sheet, from the margin's outer edge, 3 mm thick behind z = 0; the
  // black squares 0.2 mm proud of it, on the side z < 0 that faces the lens.
  std::string board =
      Box({-2 * cs, -2 * rs, 0}, {(target.cols + 1) * cs, (target.rows + 1) * rs, 0.003},
          Texture({240, 240, 235}, 0.85));
  for (int b = -1; b < target.rows; ++b) {
    for (int a = -1; a < target.cols; ++a) {
      if (((a + b) & 1) != 0) continue;
      board +=
          Box({a * cs, b * rs, -0.0002}, {(a + 1) * cs, (b + 1) * rs, 0}, "texture { T_Black }");
    }
  }
  const Eigen::Matrix3d r = camera_from_target.linear();
  s << "union {\n"
    << board << Matrix(r.col(0), r.col(1), r.col(2), camera_from_target.translation()) << "\n}\n";
  return s.str();
}

std::vector<Eigen::Isometry3d> TargetViewPoses(const CalibrationTarget& target,
                                               const PovFisheye& lens, int views, uint64_t seed,
                                               double max_off_axis_deg) {
  const std::vector<Vector3d> points = target.Points();
  Vector3d centre = Vector3d::Zero();
  for (const Vector3d& p : points) centre += p;
  centre /= static_cast<double>(points.size());
  const double width = (target.cols + 3) * target.col_spacing;
  const double height = (target.rows + 3) * target.row_spacing;
  const double diagonal = std::hypot(width, height);
  const Camera camera = PovFisheyeCamera(lens);
  constexpr double kDeg = std::numbers::pi / 180;
  const double max_theta = lens.angle_deg / 2 * kDeg - 4 * kDeg;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0, 1);
  std::vector<Eigen::Isometry3d> poses;
  for (int k = 0; k < views; ++k) {
    for (int attempt = 0; attempt < 200; ++attempt) {
      // Directions spread evenly over the cap up to max_off_axis_deg (areas
      // by sqrt), azimuths on a golden-angle spiral.
      const double shrink = attempt < 100 ? 1.0 : 0.7;
      const double theta =
          shrink * max_off_axis_deg * kDeg * std::sqrt((k + unit(rng)) / std::max(views, 1));
      const double phi = k * 2.399963 + 0.5 * (unit(rng) - 0.5);
      const Vector3d dir(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi),
                         std::cos(theta));
      // The board spans 60-85 deg of the view.
      const double span = (60 + 25 * unit(rng)) * kDeg;
      const double distance = diagonal / (2 * std::tan(span / 2));
      // Facing the lens: the target's z along the ray, its x across it,
      // then tilted about x and y and turned about z.
      const Vector3d z = dir;
      const Vector3d x = Vector3d::UnitY().cross(z).norm() > 1e-6
                             ? Vector3d::UnitY().cross(z).normalized()
                             : Vector3d::UnitX();
      Eigen::Matrix3d face;
      face.col(0) = x;
      face.col(1) = z.cross(x);
      face.col(2) = z;
      const Eigen::Matrix3d r =
          face * Eigen::AngleAxisd(35 * kDeg * (2 * unit(rng) - 1), Vector3d::UnitX()) *
          Eigen::AngleAxisd(35 * kDeg * (2 * unit(rng) - 1), Vector3d::UnitY()) *
          Eigen::AngleAxisd(30 * kDeg * (2 * unit(rng) - 1), Vector3d::UnitZ());
      Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
      pose.linear() = r;
      pose.translation() = distance * dir - r * centre;
      bool inside = true;
      for (const Vector3d& p : points) {
        const Vector3d q = pose * p;
        const double th = std::atan2(q.head<2>().norm(), q.z());
        Eigen::Vector2d px;
        if (th > max_theta || !camera.Project(q, &px) || px.x() < 8 || px.y() < 8 ||
            px.x() > lens.width - 9 || px.y() > lens.height - 9) {
          inside = false;
          break;
        }
      }
      if (inside) {
        poses.push_back(pose);
        break;
      }
    }
  }
  return poses;
}

std::optional<fs::path> FindPovray(std::string* error) {
  const char* path = std::getenv("PATH");
  std::istringstream dirs(path ? path : "/usr/bin:/bin");
  std::string dir;
  while (std::getline(dirs, dir, ':')) {
    if (dir.empty()) continue;
    const fs::path candidate = fs::path(dir) / "povray";
    if (::access(candidate.c_str(), X_OK) == 0) return candidate;
  }
  if (error) {
    *error =
        "povray: not found on PATH; install POV-Ray 3.7 (Debian package povray, in "
        "scripts/install-deps)";
  }
  return std::nullopt;
}

bool RenderPov(const fs::path& povray, const std::string& scene, const PovFisheye& lens,
               const PovStyle& style, const fs::path& work_dir, int threads, cv::Mat* image,
               std::string* error) {
  const fs::path pov = work_dir / "scene.pov", png = work_dir / "frame.png",
                 log = work_dir / "povray.log";
  {
    std::ofstream f(pov);
    f << scene;
    if (!f.flush()) {
      if (error) *error = pov.string() + ": cannot be written";
      return false;
    }
  }
  std::error_code ec;
  fs::remove(png, ec);
  std::vector<std::string> args = {povray.string(),
                                   "+Iscene.pov",
                                   "+Oframe.png",
                                   "+FN8",
                                   "+W" + std::to_string(lens.width),
                                   "+H" + std::to_string(lens.height),
                                   "-D",
                                   "-P",
                                   "-V",
                                   "+WT" + std::to_string(std::max(1, threads))};
  if (style.antialias > 0) {
    args.push_back("+A" + Num(style.antialias));
    args.push_back("+AM2");
    args.push_back("+R" + std::to_string(style.antialias_depth));
  } else {
    args.push_back("-A");
  }
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid < 0) {
    if (error) *error = "povray: fork failed";
    return false;
  }
  if (pid == 0) {
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) {
      ::dup2(fd, STDOUT_FILENO);
      ::dup2(fd, STDERR_FILENO);
      ::close(fd);
    }
    const int null = ::open("/dev/null", O_RDONLY);
    if (null >= 0) ::dup2(null, STDIN_FILENO);
    if (::chdir(work_dir.c_str()) != 0) ::_exit(126);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) break;
  }
  const auto log_tail = [&] {
    std::ifstream f(log);
    std::stringstream all;
    all << f.rdbuf();
    std::string text = all.str();
    if (text.size() > 1200) text = "..." + text.substr(text.size() - 1200);
    return text;
  };
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    if (error) {
      *error = povray.string() + " failed (" +
               (WIFEXITED(status) ? "exit status " + std::to_string(WEXITSTATUS(status))
                                  : std::string("killed")) +
               ") on " + pov.string() + ":\n" + log_tail();
    }
    return false;
  }
  cv::Mat read = cv::imread(png.string(), cv::IMREAD_COLOR);
  if (read.empty() || read.cols != lens.width || read.rows != lens.height) {
    if (error)
      *error = png.string() + ": povray wrote no " + std::to_string(lens.width) + "x" +
               std::to_string(lens.height) + " image:\n" + log_tail();
    return false;
  }
  fs::remove(png, ec);
  *image = read;
  return true;
}

void ApplyLensEffects(const PovFisheye& lens, const LensEffects& effects, uint64_t seed,
                      cv::Mat* image) {
  CORRAL_CHECK(image->type() == CV_8UC3, "a BGR image");
  cv::Mat f;
  image->convertTo(f, CV_32FC3);
  if (effects.vignetting > 0) {
    const double cu = (lens.width - 1) / 2.0, cv = (lens.height - 1) / 2.0,
                 radius = lens.height / 2.0;
    for (int y = 0; y < f.rows; ++y) {
      auto* row = f.ptr<cv::Vec3f>(y);
      for (int x = 0; x < f.cols; ++x) {
        const double r = std::min(1.0, std::hypot(x - cu, y - cv) / radius);
        row[x] *= static_cast<float>(1 - effects.vignetting * r * r);
      }
    }
  }
  if (effects.blur_sigma > 0) cv::GaussianBlur(f, f, cv::Size(0, 0), effects.blur_sigma);
  if (effects.noise_sigma > 0) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<float> noise(0.0f, static_cast<float>(effects.noise_sigma));
    for (int y = 0; y < f.rows; ++y) {
      auto* row = f.ptr<cv::Vec3f>(y);
      for (int x = 0; x < f.cols; ++x) {
        for (int c = 0; c < 3; ++c) row[x][c] += noise(rng);
      }
    }
  }
  f.convertTo(*image, CV_8UC3);
}

}  // namespace corral
