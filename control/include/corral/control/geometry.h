// Planar convex geometry: poses, convex polygons, Minkowski sums, closest
// points. Lengths in metres, angles in radians, polygons counter-clockwise.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace corral {

using Vec2 = Eigen::Vector2d;

// The 2D cross product a.x * b.y - a.y * b.x.
inline double Cross(const Vec2& a, const Vec2& b) { return a.x() * b.y() - a.y() * b.x(); }

// Rotation of v by theta [rad].
Vec2 Rotate(const Vec2& v, double theta);

// Angle wrapped into (-pi, pi].
double WrapAngle(double theta);

// A planar rigid transform (x, y, theta). Named after its frames, as in
// Sophus: world_from_body * point_in_body = point_in_world.
struct Pose2 {
  Vec2 t = Vec2::Zero();  // translation [m]
  double theta = 0.0;     // rotation [rad]

  Pose2() = default;
  Pose2(double x, double y, double th) : t(x, y), theta(th) {}
  Pose2(const Vec2& translation, double th) : t(translation), theta(th) {}

  Vec2 operator*(const Vec2& p) const { return Rotate(p, theta) + t; }
  Pose2 operator*(const Pose2& b) const { return {(*this) * b.t, theta + b.theta}; }
  Pose2 Inverse() const { return {Rotate(-t, -theta), -theta}; }
};

// A half-plane {x : normal . x <= offset}, normal a unit vector.
struct HalfPlane {
  Vec2 normal;
  double offset;  // [m]
};

// Closest points between two convex sets A and B. distance > 0 when they are
// apart; when they overlap, distance = -(penetration depth), the length of the
// shortest translation of B that separates them, and point_a - point_b is
// that translation. direction is the unit gradient of distance with respect to
// a translation of B (from point_a toward point_b when apart).
struct ClosestPoints {
  Vec2 point_a;
  Vec2 point_b;
  double distance;  // [m], signed
  Vec2 direction;
};

// A convex polygon: at least three vertices, counter-clockwise, strictly
// convex (no repeated or collinear vertices), turning once.
class ConvexPolygon {
 public:
  // Validates vertices; on failure returns nullopt and says why in *error
  // (which vertex, and what is wrong with it).
  static std::optional<ConvexPolygon> Create(std::vector<Vec2> vertices, std::string* error);
  // The convex hull of raw points (any order, duplicates and interior points
  // allowed); nullopt when they span no area.
  static std::optional<ConvexPolygon> Hull(const std::vector<Vec2>& points);
  // A regular n-gon of circumradius r centred at the origin, first vertex at
  // angle phase [rad].
  static ConvexPolygon Regular(int n, double r, double phase = 0.0);

  const std::vector<Vec2>& vertices() const { return vertices_; }
  int size() const { return static_cast<int>(vertices_.size()); }
  const Vec2& vertex(int i) const { return vertices_[Index(i)]; }
  // Edge i runs from vertex(i) to vertex(i + 1); indices wrap.
  Vec2 Edge(int i) const { return vertex(i + 1) - vertex(i); }
  int Index(int i) const { return ((i % size()) + size()) % size(); }

  // pose * P (rotate, then translate).
  ConvexPolygon Transformed(const Pose2& pose) const;
  ConvexPolygon Translated(const Vec2& t) const;
  // -P, the reflection through the origin (Figure 2: C_obj of a point robot is
  // the object reflected).
  ConvexPolygon Reflected() const;

  // One half-plane per edge, in edge order.
  std::vector<HalfPlane> HalfPlanes() const;
  // h(u) = max over vertices v of u . v.
  double Support(const Vec2& u) const;
  // Signed Euclidean distance from p to the boundary: negative inside [m].
  double SignedDistance(const Vec2& p, Vec2* d_sd_d_p = nullptr) const;
  // True when p lies in the interior.
  bool Contains(const Vec2& p) const;
  double Area() const;
  Vec2 Centroid() const;
  // The largest distance from the origin to a vertex [m].
  double MaxRadius() const;

 private:
  friend ConvexPolygon MinkowskiSum(const ConvexPolygon& a, const ConvexPolygon& b);
  explicit ConvexPolygon(std::vector<Vec2> vertices) : vertices_(std::move(vertices)) {}
  std::vector<Vec2> vertices_;
};

// A (+) B in O(m + l), merging edges by angle (Lozano-Perez 1983).
ConvexPolygon MinkowskiSum(const ConvexPolygon& a, const ConvexPolygon& b);

// Closest points and signed distance between two convex polygons, through
// their Minkowski difference A (+) (-B), in O(m + l).
ClosestPoints Closest(const ConvexPolygon& a, const ConvexPolygon& b);

// Closest point of a convex polygon to a point (the point itself when inside,
// then distance is minus the depth).
ClosestPoints Closest(const ConvexPolygon& a, const Vec2& p);

// Winding number of the closed polyline loop around p (loop[i] -> loop[i+1],
// last back to first). p on the loop gives an unspecified value.
int WindingNumber(const std::vector<Vec2>& loop, const Vec2& p);

}  // namespace corral
