// Convex polygons, Minkowski sums and closest points in O(m + l).
#include "corral/control/geometry.h"

#include "geometry_internal.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace corral {
namespace {

using internal::BoundaryHit;
using internal::MergeByAngle;
using internal::NearestBoundaryToOrigin;

// A vertex of A (+) (-B) and the vertex pair it came from.
struct DiffVertex {
  Vec2 p;
  int ia;
  int ib;
};

// Removes repeated and collinear vertices from a convex counter-clockwise loop.
std::vector<Vec2> Simplify(const std::vector<Vec2>& loop) {
  std::vector<Vec2> out;
  double scale = 0.0;
  for (const Vec2& p : loop) scale = std::max(scale, p.cwiseAbs().maxCoeff());
  const double eps = 1e-12 * std::max(scale * scale, 1e-30);
  for (const Vec2& p : loop) {
    if (!out.empty() && (p - out.back()).squaredNorm() <= eps) continue;
    while (out.size() >= 2 && Cross(out.back() - out[out.size() - 2], p - out.back()) <= eps) {
      out.pop_back();
    }
    out.push_back(p);
  }
  while (out.size() >= 3) {
    const size_t n = out.size();
    if ((out[0] - out[n - 1]).squaredNorm() <= eps) {
      out.pop_back();
    } else if (Cross(out[n - 1] - out[n - 2], out[0] - out[n - 1]) <= eps) {
      out.pop_back();
    } else if (Cross(out[0] - out[n - 1], out[1] - out[0]) <= eps) {
      out.erase(out.begin());
    } else {
      break;
    }
  }
  return out;
}

}  // namespace

Vec2 Rotate(const Vec2& v, double theta) {
  const double c = std::cos(theta);
  const double s = std::sin(theta);
  return {c * v.x() - s * v.y(), s * v.x() + c * v.y()};
}

double WrapAngle(double theta) {
  double a = std::remainder(theta, 2.0 * std::numbers::pi);
  if (a <= -std::numbers::pi) a += 2.0 * std::numbers::pi;
  return a;
}

std::optional<ConvexPolygon> ConvexPolygon::Create(std::vector<Vec2> vertices, std::string* error) {
  auto fail = [&](const std::string& why) {
    if (error) *error = why;
    return std::nullopt;
  };
  const int n = static_cast<int>(vertices.size());
  if (n < 3) return fail("a polygon needs at least 3 vertices, got " + std::to_string(n));
  double scale = 0.0;
  for (int i = 0; i < n; ++i) {
    if (!vertices[i].allFinite()) {
      return fail("vertex " + std::to_string(i) + " is not a finite number");
    }
    scale = std::max(scale, vertices[i].cwiseAbs().maxCoeff());
  }
  const double eps = 1e-12 * std::max(scale, 1e-9);
  double turning = 0.0;
  int right = 0;
  int first_bad = -1;
  for (int i = 0; i < n; ++i) {
    const Vec2 e0 = vertices[i] - vertices[(i + n - 1) % n];
    const Vec2 e1 = vertices[(i + 1) % n] - vertices[i];
    if (e1.norm() <= eps) {
      return fail("vertex " + std::to_string((i + 1) % n) + " repeats vertex " + std::to_string(i));
    }
    // Turn at vertex i, relative to the edge lengths.
    const double c = Cross(e0, e1);
    if (std::abs(c) <= 1e-12 * e0.norm() * e1.norm()) {
      return fail("vertex " + std::to_string(i) + " is collinear with its neighbours (degenerate)");
    }
    if (c < 0.0) {
      ++right;
      if (first_bad < 0) first_bad = i;
    }
    turning += std::atan2(c, e0.dot(e1));
  }
  if (right == n) return fail("vertices are clockwise; polygons must be counter-clockwise");
  if (right > 0) return fail("not convex at vertex " + std::to_string(first_bad));
  if (std::abs(turning - 2.0 * std::numbers::pi) > 1e-6) {
    return fail("the boundary winds " + std::to_string(turning / (2.0 * std::numbers::pi)) +
                " times (self-intersecting)");
  }
  return ConvexPolygon(std::move(vertices));
}

std::optional<ConvexPolygon> ConvexPolygon::Hull(const std::vector<Vec2>& points) {
  std::vector<Vec2> p(points);
  std::sort(p.begin(), p.end(), [](const Vec2& a, const Vec2& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  if (p.size() < 3) return std::nullopt;
  // Andrew's monotone chain, dropping collinear points.
  std::vector<Vec2> h(2 * p.size());
  size_t k = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && Cross(h[k - 1] - h[k - 2], p[i] - h[k - 1]) <= 0.0) --k;
    h[k++] = p[i];
  }
  for (size_t i = p.size() - 1, t = k + 1; i-- > 0;) {
    while (k >= t && Cross(h[k - 1] - h[k - 2], p[i] - h[k - 1]) <= 0.0) --k;
    h[k++] = p[i];
  }
  h.resize(k - 1);
  std::vector<Vec2> s = Simplify(h);
  if (s.size() < 3) return std::nullopt;
  std::string error;
  return Create(std::move(s), &error);
}

ConvexPolygon ConvexPolygon::Regular(int n, double r, double phase) {
  std::vector<Vec2> v;
  for (int i = 0; i < n; ++i) {
    const double a = phase + 2.0 * std::numbers::pi * i / n;
    v.emplace_back(r * std::cos(a), r * std::sin(a));
  }
  return ConvexPolygon(std::move(v));
}

ConvexPolygon ConvexPolygon::Transformed(const Pose2& pose) const {
  std::vector<Vec2> v;
  v.reserve(vertices_.size());
  for (const Vec2& p : vertices_) v.push_back(pose * p);
  return ConvexPolygon(std::move(v));
}

ConvexPolygon ConvexPolygon::Translated(const Vec2& t) const {
  std::vector<Vec2> v(vertices_);
  for (Vec2& p : v) p += t;
  return ConvexPolygon(std::move(v));
}

ConvexPolygon ConvexPolygon::Reflected() const {
  std::vector<Vec2> v(vertices_);
  for (Vec2& p : v) p = -p;  // a half turn keeps the order counter-clockwise
  return ConvexPolygon(std::move(v));
}

std::vector<HalfPlane> ConvexPolygon::HalfPlanes() const {
  std::vector<HalfPlane> h;
  h.reserve(vertices_.size());
  for (int i = 0; i < size(); ++i) {
    const Vec2 e = Edge(i).normalized();
    const Vec2 normal(e.y(), -e.x());
    h.push_back({normal, normal.dot(vertex(i))});
  }
  return h;
}

double ConvexPolygon::Support(const Vec2& u) const {
  double h = -std::numeric_limits<double>::infinity();
  for (const Vec2& v : vertices_) h = std::max(h, u.dot(v));
  return h;
}

double ConvexPolygon::SignedDistance(const Vec2& p, Vec2* d_sd_d_p) const {
  std::vector<Vec2> shifted(vertices_);
  for (Vec2& v : shifted) v -= p;
  const BoundaryHit hit = NearestBoundaryToOrigin(shifted);
  // The distance of p to this polygon is that of the origin to (this - p),
  // and moving p moves the origin relative to it.
  if (d_sd_d_p) *d_sd_d_p = hit.normal;
  return hit.sd;
}

bool ConvexPolygon::Contains(const Vec2& p) const {
  for (int i = 0; i < size(); ++i) {
    if (Cross(Edge(i), p - vertex(i)) <= 0.0) return false;
  }
  return true;
}

double ConvexPolygon::Area() const {
  double a = 0.0;
  for (int i = 0; i < size(); ++i) a += Cross(vertex(i), vertex(i + 1));
  return 0.5 * a;
}

Vec2 ConvexPolygon::Centroid() const {
  Vec2 c = Vec2::Zero();
  double a = 0.0;
  for (int i = 0; i < size(); ++i) {
    const double w = Cross(vertex(i), vertex(i + 1));
    c += w * (vertex(i) + vertex(i + 1));
    a += w;
  }
  return c / (3.0 * a);
}

double ConvexPolygon::MaxRadius() const {
  double r = 0.0;
  for (const Vec2& v : vertices_) r = std::max(r, v.norm());
  return r;
}

ConvexPolygon MinkowskiSum(const ConvexPolygon& a, const ConvexPolygon& b) {
  std::vector<Vec2> loop;
  loop.reserve(a.size() + b.size());
  MergeByAngle(a.vertices(), b.vertices(), [&](const Vec2& p, int, int) { loop.push_back(p); });
  // The merge of two convex counter-clockwise loops is one; only parallel
  // edges leave collinear vertices to drop.
  return ConvexPolygon(Simplify(loop));
}

ClosestPoints Closest(const ConvexPolygon& a, const ConvexPolygon& b) {
  std::vector<Vec2> neg_b;
  neg_b.reserve(b.size());
  for (const Vec2& v : b.vertices()) neg_b.push_back(-v);
  std::vector<DiffVertex> diff;
  diff.reserve(a.size() + b.size());
  MergeByAngle(a.vertices(), neg_b, [&](const Vec2& p, int ia, int ib) {
    diff.push_back({p, ia, ib});
  });
  std::vector<Vec2> loop;
  loop.reserve(diff.size());
  for (const DiffVertex& d : diff) loop.push_back(d.p);
  const BoundaryHit hit = NearestBoundaryToOrigin(loop);
  const DiffVertex& v0 = diff[hit.edge];
  const DiffVertex& v1 = diff[(hit.edge + 1) % diff.size()];
  // z = (1 - t) (a_i - b_j) + t (a_i' - b_j') splits into a point of A and one
  // of B, both convex combinations of their own vertices.
  const Vec2 pa = (1.0 - hit.t) * a.vertex(v0.ia) + hit.t * a.vertex(v1.ia);
  const Vec2 pb = (1.0 - hit.t) * b.vertex(v0.ib) + hit.t * b.vertex(v1.ib);
  return {pa, pb, hit.sd, hit.normal};
}

ClosestPoints Closest(const ConvexPolygon& a, const Vec2& p) {
  Vec2 grad;
  const double sd = a.SignedDistance(p, &grad);
  // The nearest boundary point lies sd against the gradient from p.
  return {p - sd * grad, p, sd, grad};
}

int WindingNumber(const std::vector<Vec2>& loop, const Vec2& p) {
  int w = 0;
  const int n = static_cast<int>(loop.size());
  for (int i = 0; i < n; ++i) {
    const Vec2& a = loop[i];
    const Vec2& b = loop[(i + 1) % n];
    if (a.y() <= p.y()) {
      if (b.y() > p.y() && Cross(b - a, p - a) > 0.0) ++w;
    } else if (b.y() <= p.y() && Cross(b - a, p - a) < 0.0) {
      --w;
    }
  }
  return w;
}

}  // namespace corral
