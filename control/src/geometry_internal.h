// Internals shared by the geometry and the closure test: the angular edge
// merge behind Minkowski sums and the nearest boundary point of a loop.
#pragma once

#include <algorithm>
#include <limits>
#include <vector>

#include "corral/control/geometry.h"

namespace corral::internal {

// Index of the lowest vertex (then leftmost): the start of the angular merge.
inline int LowestVertex(const std::vector<Vec2>& v) {
  int best = 0;
  for (int i = 1; i < static_cast<int>(v.size()); ++i) {
    if (v[i].y() < v[best].y() || (v[i].y() == v[best].y() && v[i].x() < v[best].x())) best = i;
  }
  return best;
}

// Merges the edges of two counter-clockwise convex loops by polar angle. The
// result keeps collinear vertices, so every output edge comes from one input
// edge (or two parallel ones) and the vertex pairs stay known.
template <typename Emit>
void MergeByAngle(const std::vector<Vec2>& a, const std::vector<Vec2>& b, Emit emit) {
  const int m = static_cast<int>(a.size());
  const int l = static_cast<int>(b.size());
  const int a0 = LowestVertex(a);
  const int b0 = LowestVertex(b);
  int i = 0;
  int j = 0;
  while (i < m || j < l) {
    const int ia = (a0 + i) % m;
    const int ib = (b0 + j) % l;
    emit(a[ia] + b[ib], ia, ib);
    const Vec2 ea = a[(ia + 1) % m] - a[ia];
    const Vec2 eb = b[(ib + 1) % l] - b[ib];
    // Edges start at the lowest vertex with angle 0 and run up to 2 pi; an
    // exhausted loop never advances.
    const double c = (i < m && j < l) ? Cross(ea, eb) : (i < m ? 1.0 : -1.0);
    if (c > 0.0) {
      ++i;
    } else if (c < 0.0) {
      ++j;
    } else {
      ++i;
      ++j;
    }
  }
}

// Closest point to p on segment [a, b] and its parameter t in [0, 1].
inline Vec2 ClosestOnSegment(const Vec2& a, const Vec2& b, const Vec2& p, double* t) {
  const Vec2 e = b - a;
  const double len2 = e.squaredNorm();
  *t = len2 > 0.0 ? std::clamp((p - a).dot(e) / len2, 0.0, 1.0) : 0.0;
  return a + *t * e;
}
// The point of a convex loop's boundary nearest the origin, as the index of
// its edge and the parameter along it; sd is the signed distance of the origin.
struct BoundaryHit {
  int edge;
  double t;
  double sd;
  Vec2 normal;  // gradient of sd at the origin
};

inline BoundaryHit NearestBoundaryToOrigin(const std::vector<Vec2>& v) {
  const int n = static_cast<int>(v.size());
  // Inside: the edge line nearest the origin (its foot lies on the edge).
  BoundaryHit best{0, 0.0, -std::numeric_limits<double>::infinity(), Vec2::Zero()};
  for (int i = 0; i < n; ++i) {
    const Vec2 e = v[(i + 1) % n] - v[i];
    const double len = e.norm();
    if (len == 0.0) continue;
    const Vec2 normal(e.y() / len, -e.x() / len);
    const double g = -normal.dot(v[i]);  // normal . 0 - offset
    if (g > best.sd) {
      const double t = std::clamp(-v[i].dot(e) / (len * len), 0.0, 1.0);
      best = {i, t, g, normal};
    }
  }
  if (best.sd <= 0.0) return best;
  // Outside: the nearest point over all edges.
  best.sd = std::numeric_limits<double>::infinity();
  for (int i = 0; i < n; ++i) {
    double t;
    const Vec2 q = ClosestOnSegment(v[i], v[(i + 1) % n], Vec2::Zero(), &t);
    const double d = q.norm();
    if (d < best.sd) best = {i, t, d, d > 0.0 ? Vec2(-q / d) : Vec2(1.0, 0.0)};
  }
  return best;
}

}  // namespace corral::internal
