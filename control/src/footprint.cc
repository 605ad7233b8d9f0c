// Footprints as rounded convex sets: placement, support, closest points.
#include "corral/control/footprint.h"

#include <cmath>
#include <utility>
#include <vector>

#include "corral/base/check.h"

namespace corral {

Footprint Footprint::Circle(double radius) {
  CORRAL_CHECK(radius > 0.0 && std::isfinite(radius), "a circle's radius must be positive");
  return Footprint(Kind::kCircle, radius, std::nullopt);
}

RoundedConvex Footprint::At(const Pose2& world_from_body) const {
  RoundedConvex s;
  s.centre = world_from_body.t;
  s.radius = radius_;
  if (polygon_) s.core = polygon_->Transformed(world_from_body);
  return s;
}

double Footprint::Reach() const { return polygon_ ? polygon_->MaxRadius() : radius_; }

Footprint ShrinkFootprint(const Footprint& f, double t) {
  switch (f.kind()) {
    case Footprint::Kind::kPoint:
      return f;
    case Footprint::Kind::kCircle:
      return f.radius() > t ? Footprint::Circle(f.radius() - t) : Footprint::Point();
    case Footprint::Kind::kPolygon:
      break;
  }
  const ConvexPolygon& p = *f.polygon();
  const std::vector<HalfPlane> planes = p.HalfPlanes();
  std::vector<Vec2> vertices;
  for (int i = 0; i < p.size(); ++i) {
    const HalfPlane& a = planes[p.Index(i - 1)];
    const HalfPlane& b = planes[i];
    const double det = Cross(a.normal, b.normal);
    const double oa = a.offset - t, ob = b.offset - t;
    vertices.push_back(
        Vec2(oa * b.normal.y() - ob * a.normal.y(), ob * a.normal.x() - oa * b.normal.x()) / det);
  }
  auto shrunk = ConvexPolygon::Create(std::move(vertices), nullptr);
  return shrunk ? Footprint::Polygon(*std::move(shrunk)) : Footprint::Point();
}

const char* ToString(Footprint::Kind kind) {
  switch (kind) {
    case Footprint::Kind::kPoint:
      return "point";
    case Footprint::Kind::kCircle:
      return "circle";
    case Footprint::Kind::kPolygon:
      return "polygon";
  }
  return "?";
}

double RoundedConvex::SignedDistance(const Vec2& p) const {
  return (core ? core->SignedDistance(p) : (p - centre).norm()) - radius;
}

double RoundedConvex::Support(const Vec2& u) const {
  return (core ? core->Support(u) : u.dot(centre)) + radius;
}

ClosestPoints Closest(const RoundedConvex& a, const RoundedConvex& b) {
  ClosestPoints c;
  if (a.core && b.core) {
    c = Closest(*a.core, *b.core);
  } else if (a.core) {
    c = Closest(*a.core, b.centre);
  } else if (b.core) {
    // Moving B by delta moves the point a by -delta relative to it.
    const ClosestPoints r = Closest(*b.core, a.centre);
    c = {r.point_b, r.point_a, r.distance, -r.direction};
  } else {
    const Vec2 d = b.centre - a.centre;
    const double n = d.norm();
    c = {a.centre, b.centre, n, n > 0.0 ? Vec2(d / n) : Vec2(1.0, 0.0)};
  }
  // Grow by the radii along the witness direction.
  c.point_a += a.radius * c.direction;
  c.point_b -= b.radius * c.direction;
  c.distance -= a.radius + b.radius;
  return c;
}

}  // namespace corral
