// Shapes of robots and objects: a point, a circle or a convex polygon, each a
// convex core (a point or a polygon) grown by a radius, so a circle is exact.
#pragma once

#include <optional>

#include "corral/control/geometry.h"

namespace corral {

// A convex set K (+) B(radius): core is a polygon, or absent for a point.
// Coordinates are those of whoever holds it (body or world frame).
struct RoundedConvex {
  std::optional<ConvexPolygon> core;  // absent: the single point `centre`
  Vec2 centre = Vec2::Zero();         // the reference point (the body origin)
  double radius = 0.0;                // [m]

  // Signed distance from p to the set's boundary [m], negative inside.
  double SignedDistance(const Vec2& p) const;
  // The support function h(u), u a unit vector.
  double Support(const Vec2& u) const;
};

// Closest points between the two sets (radii included), signed distance.
ClosestPoints Closest(const RoundedConvex& a, const RoundedConvex& b);

// A robot's (or the object's) footprint in its body frame.
class Footprint {
 public:
  enum class Kind { kPoint, kCircle, kPolygon };

  static Footprint Point() { return Footprint(Kind::kPoint, 0.0, std::nullopt); }
  // Precondition: radius > 0.
  static Footprint Circle(double radius);
  static Footprint Polygon(ConvexPolygon body) {
    return Footprint(Kind::kPolygon, 0.0, std::move(body));
  }

  Kind kind() const { return kind_; }
  double radius() const { return radius_; }  // [m]; 0 unless a circle
  const std::optional<ConvexPolygon>& polygon() const { return polygon_; }

  // The footprint placed at world_from_body.
  RoundedConvex At(const Pose2& world_from_body) const;
  // The largest distance from the body origin to a point of the footprint [m].
  double Reach() const;

 private:
  Footprint(Kind kind, double radius, std::optional<ConvexPolygon> polygon)
      : kind_(kind), radius_(radius), polygon_(std::move(polygon)) {}
  Kind kind_;
  double radius_;
  std::optional<ConvexPolygon> polygon_;
};

// The footprint shrunk by t [m]: polygon edges moved inward, a circle's
// radius reduced; a point when nothing is left (or for a point).
Footprint ShrinkFootprint(const Footprint& footprint, double t);

const char* ToString(Footprint::Kind kind);

}  // namespace corral
