// The exact caging oracle (docs/design.md, Closure geometry): the union of all C_OBJ_i (eq. 2)
// with Boost.Geometry, one orientation slice at a time, and a flood of the
// free region holding the object across neighbouring slices, through the
// positions that stay free while the object turns from one to the next.
#include "corral/control/oracle.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <numbers>
#include <optional>
#include <utility>
#include <vector>

// Plain floating-point overlay, without the integer rescaling Boost 1.74 applies
// by default (dropped upstream since): exact output coordinates, and faster.
#define BOOST_GEOMETRY_NO_ROBUSTNESS
#include <boost/geometry.hpp>
#include <boost/geometry/geometries/box.hpp>
#include <boost/geometry/geometries/multi_polygon.hpp>
#include <boost/geometry/geometries/polygon.hpp>
#include <boost/geometry/geometries/register/point.hpp>

#include "corral/base/check.h"

namespace corral {
namespace {

// A point type of this file alone, so the Boost templates instantiated here
// (with the configuration above) are never shared with another file's.
struct Point {
  double x = 0.0;  // [m]
  double y = 0.0;  // [m]
};

}  // namespace
}  // namespace corral

BOOST_GEOMETRY_REGISTER_POINT_2D(corral::Point, double, boost::geometry::cs::cartesian, x, y)

namespace corral {
namespace {

namespace bg = boost::geometry;
// Counter-clockwise outer rings, clockwise holes, closed rings.
using Polygon = bg::model::polygon<Point, /*ClockWise=*/false, /*Closed=*/true>;
using Ring = Polygon::ring_type;
using MultiPolygon = bg::model::multi_polygon<Polygon>;
using Box = bg::model::box<Point>;

void CheckOptions(const OracleOptions& options) {
  std::string error;
  CORRAL_CHECK(options.IsValid(&error), error.c_str());
}

// A polygon containing core (+) B(radius): when radius > 0, core (+) Q exactly,
// Q the regular n-gon with apothem `radius` (so Q contains B(radius)) and
// vertices q_k at angles 2 pi k / n. The sum's vertices are v + q_k for each
// core vertex v and each k whose normal cone [2 pi (k - 1/2) / n,
// 2 pi (k + 1/2) / n] meets v's normal cone. Overshoots the true set by at most
// radius * (1 / cos(pi / n) - 1) [m].
Polygon ToPolygon(const RoundedConvex& set, int n) {
  CORRAL_CHECK(set.core || set.radius > 0.0, "a C_OBJ has an area");
  Polygon polygon;
  Ring& ring = polygon.outer();
  const auto add = [&ring](const Vec2& p) { ring.push_back({p.x(), p.y()}); };
  const double step = 2.0 * std::numbers::pi / n;
  const double circumradius = set.radius / std::cos(step / 2.0);
  const auto q = [&](long k) {
    return Vec2(circumradius * std::cos(k * step), circumradius * std::sin(k * step));
  };
  if (!set.core) {
    for (int k = 0; k < n; ++k) add(set.centre + q(k));
  } else if (set.radius == 0.0) {
    for (const Vec2& v : set.core->vertices()) add(v);
  } else {
    const ConvexPolygon& core = *set.core;
    for (int i = 0; i < core.size(); ++i) {
      // Outward normal angles of the edges into and out of vertex i (CCW core).
      const Vec2 in = core.Edge(i - 1);
      const Vec2 out = core.Edge(i);
      // Neighbouring vertices see the same value for their shared edge, so
      // they agree on which q_k they share, even on a cone boundary.
      const double lo = std::atan2(-in.x(), in.y());
      const double hi = std::atan2(-out.x(), out.y());
      const long first = std::lround(std::floor(lo / step + 0.5));
      const long last = std::lround(std::ceil(hi / step - 0.5)) + (hi < lo ? n : 0);
      for (long k = first; k <= last; ++k) add(core.vertex(i) + q(k));
    }
  }
  bg::correct(polygon);
  return polygon;
}

// The ring's points moved by `offset` [m].
std::vector<Vec2> ToVec2(const Ring& ring, const Vec2& offset) {
  std::vector<Vec2> points;
  // Closed ring: the last point repeats the first.
  for (std::size_t i = 0; i + 1 < ring.size(); ++i) {
    points.push_back(Vec2(ring[i].x, ring[i].y) + offset);
  }
  return points;
}

// A point inside a polygon of positive area, away from its boundary
// (Boost's point_on_surface can return a boundary point): on the horizontal
// line halfway up its bounding box, the middle of the widest span inside it.
Point InteriorPoint(const Polygon& polygon) {
  const Box box = bg::return_envelope<Box>(polygon);
  const double y = (box.min_corner().y + box.max_corner().y) / 2;
  std::vector<double> xs;  // where the line crosses the rings, half-open in y
  const auto cross = [&](const Ring& ring) {
    for (std::size_t i = 0; i + 1 < ring.size(); ++i) {
      const Point& a = ring[i];
      const Point& b = ring[i + 1];
      if ((a.y > y) != (b.y > y)) {
        xs.push_back(a.x + (y - a.y) * (b.x - a.x) / (b.y - a.y));
      }
    }
  };
  cross(polygon.outer());
  for (const Ring& inner : polygon.inners()) cross(inner);
  std::sort(xs.begin(), xs.end());
  std::size_t widest = 0;  // spans inside are [xs[2k], xs[2k + 1]]
  for (std::size_t k = 2; k + 1 < xs.size(); k += 2) {
    if (xs[k + 1] - xs[k] > xs[widest + 1] - xs[widest]) widest = k;
  }
  return Point{(xs[widest] + xs[widest + 1]) / 2, y};
}

// One orientation slice: the obstacle C_obj = union of all C_OBJ_i (eq. 2) and
// the bounded components of its complement (each one a candidate C_cls), as
// polygons whose holes are the parts of the obstacle inside them.
struct Slice {
  MultiPolygon obstacle;
  std::vector<Polygon> cells;
  std::vector<Box> cell_boxes;

  // The bounded cell whose interior holds p, or -1 when p is in the obstacle,
  // on its boundary or in the unbounded component.
  int Locate(const Point& p) const {
    for (std::size_t c = 0; c < cells.size(); ++c) {
      if (bg::covered_by(p, cell_boxes[c]) && bg::within(p, cells[c])) return static_cast<int>(c);
    }
    return -1;
  }
};

// The robots placed once per query in the world frame translated to put
// `origin` (the object's position) at 0: the polygon overlays then see
// coordinates of the scene's own size, wherever the scene is in the world.
std::vector<RoundedConvex> PlaceRobots(const std::vector<Robot>& robots, const Vec2& origin) {
  std::vector<RoundedConvex> placed;
  placed.reserve(robots.size());
  for (const Robot& robot : robots) {
    placed.push_back(robot.footprint.At(Pose2(robot.pose.t - origin, robot.pose.theta)));
  }
  return placed;
}

MultiPolygon Union(const std::vector<Polygon>& parts) {
  MultiPolygon result;
  for (const Polygon& part : parts) {
    MultiPolygon merged;
    bg::union_(result, part, merged);
    result = std::move(merged);
  }
  return result;
}

Slice MakeSlice(const ObjectModel& object, double theta, const std::vector<RoundedConvex>& robots,
                const OracleOptions& options) {
  std::vector<Polygon> c_obj;
  for (const RoundedConvex& robot : robots) {
    c_obj.push_back(ToPolygon(CObj(object, theta, robot), options.circle_segments));
  }
  Slice slice;
  slice.obstacle = Union(c_obj);
  if (slice.obstacle.empty()) return slice;
  // The free space inside a frame around the obstacle: the one component that
  // reaches the frame is the unbounded one.
  Box frame;
  bg::envelope(slice.obstacle, frame);
  const double margin = 1.0 + std::max(frame.max_corner().x - frame.min_corner().x,
                                       frame.max_corner().y - frame.min_corner().y);
  frame.min_corner() = Point{frame.min_corner().x - margin, frame.min_corner().y - margin};
  frame.max_corner() = Point{frame.max_corner().x + margin, frame.max_corner().y + margin};
  Polygon frame_polygon;
  bg::convert(frame, frame_polygon);
  MultiPolygon free_space;
  bg::difference(frame_polygon, slice.obstacle, free_space);
  const Point outside{frame.min_corner().x + margin / 2, frame.min_corner().y + margin / 2};
  for (Polygon& cell : free_space) {
    if (bg::within(outside, cell)) continue;
    slice.cell_boxes.push_back(bg::return_envelope<Box>(cell));
    slice.cells.push_back(std::move(cell));
  }
  return slice;
}

// A set holding every C_OBJ_i(theta) for theta between theta_a and theta_b
// [rad], |theta_b - theta_a| <= pi: per robot, the hull of C_OBJ_i at both ends
// grown by rho (1 - cos(|theta_b - theta_a| / 2)) [m], rho the object's reach.
// Each point a - R(theta) o of C_OBJ_i lies within that sagitta of the chord
// from a - R(theta_a) o to a - R(theta_b) o, which is in the hull. A circular
// object's C_OBJ_i does not turn.
MultiPolygon SweptObstacle(const ObjectModel& object, double theta_a, double theta_b,
                           const std::vector<RoundedConvex>& robots, const OracleOptions& options) {
  const double sagitta = object.shape().Reach() * (1.0 - std::cos((theta_b - theta_a) / 2));
  std::vector<Polygon> swept;
  for (const RoundedConvex& robot : robots) {
    RoundedConvex c = CObj(object, theta_a, robot);
    // The growth of a sharp hull by the tiny sagitta needs few segments.
    const int segments = c.radius > 0.0 ? options.circle_segments : 8;
    if (object.shape().polygon()) {
      std::vector<Vec2> corners = c.core->vertices();
      const RoundedConvex b = CObj(object, theta_b, robot);
      corners.insert(corners.end(), b.core->vertices().begin(), b.core->vertices().end());
      c.core = ConvexPolygon::Hull(corners);
      c.radius += sagitta;
    }
    swept.push_back(ToPolygon(c, segments));
  }
  return Union(swept);
}

// Orientations [rad] covering the interval at most 1 / per_radian apart, in
// increasing order: a uniform grid on each side of `theta`, which is itself a
// slice, at index *own.
std::vector<double> SliceAngles(const RotationInterval& interval, double theta, double per_radian,
                                int* own) {
  const double below = theta - interval.theta_min;
  const double above = interval.theta_max - theta;
  const int n_below = static_cast<int>(std::ceil(below * per_radian));
  const int n_above = static_cast<int>(std::ceil(above * per_radian));
  std::vector<double> thetas;
  thetas.reserve(n_below + n_above + 1);
  for (int k = n_below; k > 0; --k) thetas.push_back(theta - below * k / n_below);
  *own = n_below;
  thetas.push_back(theta);
  for (int k = 1; k <= n_above; ++k) thetas.push_back(theta + above * k / n_above);
  return thetas;
}

}  // namespace

bool OracleOptions::IsValid(std::string* error) const {
  auto fail = [&](const char* why) {
    if (error) *error = why;
    return false;
  };
  if (circle_segments < 3) return fail("circle_segments: a polygon for a circle needs 3 or more");
  if (!(slices_per_radian * std::numbers::pi >= 1.0)) {
    return fail("slices_per_radian must be at least 1 / pi (steps of at most pi rad)");
  }
  if (!(min_region_area >= 0.0)) return fail("min_region_area must not be negative");
  return true;
}

OracleSlice OracleCagedAt(const ObjectModel& object, const Pose2& object_pose,
                          const std::vector<Robot>& robots, const OracleOptions& options) {
  CheckOptions(options);
  const Slice slice =
      MakeSlice(object, object_pose.theta, PlaceRobots(robots, object_pose.t), options);
  const Point position{0.0, 0.0};
  OracleSlice result;
  result.object_in_collision = bg::within(position, slice.obstacle);
  result.caged = slice.Locate(position) >= 0;
  return result;
}

double ContactDistance(const ObjectModel& object, const Pose2& object_pose, const Robot& robot) {
  // Both placed relative to the object's position: far from the origin the
  // world coordinates would cost the distance its digits.
  return Closest(robot.footprint.At(Pose2(robot.pose.t - object_pose.t, robot.pose.theta)),
                 object.At(Pose2(0.0, 0.0, object_pose.theta)))
      .distance;
}

std::vector<Robot> ReleaseContacts(const ObjectModel& object, const Pose2& object_pose,
                                   std::vector<Robot> robots, double max_depth,
                                   const OracleOptions& options) {
  CheckOptions(options);
  // The slice's polygons contain each circle (or rounded part) with an
  // overshoot of r (1 / cos(pi / n) - 1); clear it, and 0.1 mm more.
  const double overshoot = 1.0 / std::cos(std::numbers::pi / options.circle_segments) - 1.0;
  const double body_radius = object.At(Pose2(0.0, 0.0, object_pose.theta)).radius;
  for (Robot& r : robots) {
    const double clearance = 1e-4 + overshoot * (r.footprint.At(r.pose).radius + body_radius);
    const double distance = ContactDistance(object, object_pose, r);
    if (distance < clearance && distance >= -max_depth) {
      r.footprint = ShrinkFootprint(r.footprint, clearance - distance);
    }
  }
  return robots;
}

OracleSlice OracleCagedInContact(const ObjectModel& object, const Pose2& object_pose,
                                 const std::vector<Robot>& robots, double max_depth,
                                 const OracleOptions& options) {
  const OracleSlice slice = OracleCagedAt(object, object_pose, robots, options);
  if (!slice.object_in_collision) return slice;
  return OracleCagedAt(object, object_pose,
                       ReleaseContacts(object, object_pose, robots, max_depth, options), options);
}

bool OracleCagedOver(const ObjectModel& object, const Pose2& object_pose,
                     const std::vector<Robot>& robots, const RotationInterval& interval,
                     const OracleOptions& options) {
  CORRAL_CHECK(interval.Contains(object_pose.theta),
               "the rotation interval must contain the object's orientation");
  CheckOptions(options);
  const std::vector<RoundedConvex> placed = PlaceRobots(robots, object_pose.t);
  // A full turn or more: the slices of one turn, theta - pi up to (not
  // including) theta + pi, the last one joined to the first across the turn
  // (C_OBJ_i has period 2 pi in theta).
  const bool full_turn = interval.IsFullTurn();
  int own = 0;
  std::vector<double> thetas = SliceAngles(interval.ClampedToOneTurn(object_pose.theta),
                                           object_pose.theta, options.slices_per_radian, &own);
  if (full_turn) thetas.pop_back();
  const int n = static_cast<int>(thetas.size());

  // Slices and the obstacles swept between neighbours (steps[s]: from slice s
  // to s + 1, and with a full turn from the last to the first) are built on
  // first use, at most once; reached[s][c]: cell c of slice s belongs to the
  // object's component of free (x, y, theta) space.
  std::vector<std::optional<Slice>> slices(n);
  std::vector<std::optional<MultiPolygon>> steps(full_turn ? n : n - 1);
  std::vector<std::vector<char>> reached(n);
  const auto slice_at = [&](int s) -> const Slice& {
    if (!slices[s]) {
      slices[s] = MakeSlice(object, thetas[s], placed, options);
      reached[s].assign(slices[s]->cells.size(), 0);
    }
    return *slices[s];
  };
  const auto step_at = [&](int s) -> const MultiPolygon& {
    if (!steps[s]) {
      const double next = s + 1 < n ? thetas[s + 1] : thetas[0] + 2.0 * std::numbers::pi;
      steps[s] = SweptObstacle(object, thetas[s], next, placed, options);
    }
    return *steps[s];
  };

  const int start = slice_at(own).Locate(Point{0.0, 0.0});
  if (start < 0) return false;
  reached[own][start] = 1;
  std::deque<std::pair<int, int>> frontier = {{own, start}};
  while (!frontier.empty()) {
    const auto [s, c] = frontier.front();
    frontier.pop_front();
    for (const int direction : {-1, 1}) {
      int t = s + direction;
      if (full_turn) {
        t = (t + n) % n;
      } else if (t < 0 || t >= n) {
        continue;
      }
      // The step between s and t: s's own going up, t's coming down.
      const int step = direction > 0 ? s : t;
      const Slice& next = slice_at(t);
      // Where the cell stays free while the object turns to slice t: from
      // there it can turn in place, so every piece joins a real component
      // (no tunnelling through walls thinner than they move in one step).
      // A cell the swept obstacle covers leaves nothing: the robots block
      // that rotation, no escape.
      MultiPolygon pieces;
      bg::difference(slices[s]->cells[c], step_at(step), pieces);
      for (const Polygon& piece : pieces) {
        if (bg::area(piece) <= options.min_region_area) continue;
        const int cell = next.Locate(InteriorPoint(piece));
        if (cell < 0) return false;  // the unbounded component: an escape
        if (!reached[t][cell]) {
          reached[t][cell] = 1;
          frontier.emplace_back(t, cell);
        }
      }
    }
  }
  return true;
}

OracleRegions OracleRegionsAt(const ObjectModel& object, const Pose2& object_pose,
                              const std::vector<Robot>& robots, const OracleOptions& options) {
  CheckOptions(options);
  const Vec2& origin = object_pose.t;
  const Slice slice = MakeSlice(object, object_pose.theta, PlaceRobots(robots, origin), options);
  OracleRegions regions;
  for (const Polygon& part : slice.obstacle) {
    regions.outers.push_back(ToVec2(part.outer(), origin));
    std::vector<std::vector<Vec2>>& holes = regions.holes.emplace_back();
    for (const Ring& inner : part.inners()) holes.push_back(ToVec2(inner, origin));
  }
  const int cell = slice.Locate(Point{0.0, 0.0});
  if (cell >= 0) regions.closure_region = ToVec2(slice.cells[cell].outer(), origin);
  return regions;
}

}  // namespace corral
