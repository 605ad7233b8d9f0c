// Tests of the convex geometry against brute-force oracles.
#include "corral/control/geometry.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "test_util.h"

namespace corral {
namespace {

using ::testing::HasSubstr;
using testing::RandomConvexPolygon;

ConvexPolygon Square(double s) {
  return *ConvexPolygon::Create({{-s, -s}, {s, -s}, {s, s}, {-s, s}}, nullptr);
}

std::string CreateError(std::vector<Vec2> v) {
  std::string error;
  EXPECT_FALSE(ConvexPolygon::Create(std::move(v), &error).has_value());
  return error;
}

TEST(ConvexPolygon, AcceptsCounterClockwiseConvex) {
  std::string error;
  auto p = ConvexPolygon::Create({{0, 0}, {1, 0}, {0, 1}}, &error);
  ASSERT_TRUE(p) << error;
  EXPECT_DOUBLE_EQ(p->Area(), 0.5);
}

TEST(ConvexPolygon, RefusesBadInputWithReason) {
  EXPECT_THAT(CreateError({{0, 0}, {0, 1}, {1, 0}}), HasSubstr("clockwise"));
  EXPECT_THAT(CreateError({{0, 0}, {2, 0}, {1, 0.2}, {1, 2}}), HasSubstr("not convex at vertex 2"));
  EXPECT_THAT(CreateError({{0, 0}, {1, 0}, {2, 0}, {1, 1}}), HasSubstr("collinear"));
  EXPECT_THAT(CreateError({{0, 0}, {1, 0}, {1, 0}, {0, 1}}), HasSubstr("repeats"));
  EXPECT_THAT(CreateError({{0, 0}, {1, 0}}), HasSubstr("at least 3"));
  EXPECT_THAT(CreateError({{0, 0}, {1, std::nan("")}, {0, 1}}), HasSubstr("finite"));
  // A pentagram turns left at every vertex but winds twice.
  std::vector<Vec2> star;
  for (int i = 0; i < 5; ++i) star.push_back(Rotate(Vec2(1, 0), 4.0 * std::numbers::pi * i / 5));
  EXPECT_THAT(CreateError(star), HasSubstr("winds"));
}

TEST(ConvexPolygon, HullContainsAllPointsAndUsesOnlyThem) {
  std::mt19937 rng(1);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<Vec2> pts(3 + trial % 30);
    for (Vec2& p : pts) p = Vec2(n(rng), n(rng));
    auto hull = ConvexPolygon::Hull(pts);
    ASSERT_TRUE(hull);
    for (const Vec2& p : pts) EXPECT_LE(hull->SignedDistance(p), 1e-12);
    for (const Vec2& v : hull->vertices()) {
      EXPECT_TRUE(std::any_of(pts.begin(), pts.end(), [&](const Vec2& p) { return p == v; }));
    }
  }
  EXPECT_FALSE(ConvexPolygon::Hull({{0, 0}, {1, 1}, {2, 2}}));
}

TEST(ConvexPolygon, TransformReflectHalfPlanesSupport) {
  std::mt19937 rng(2);
  const ConvexPolygon p = RandomConvexPolygon(rng, 7);
  const Pose2 pose(0.3, -1.2, 0.7);
  const ConvexPolygon q = p.Transformed(pose);
  EXPECT_NEAR(q.Area(), p.Area(), 1e-12);
  EXPECT_TRUE((q.vertex(3) - pose * p.vertex(3)).norm() < 1e-12);
  const ConvexPolygon r = p.Reflected();
  EXPECT_NEAR(r.Area(), p.Area(), 1e-12);
  EXPECT_EQ(r.vertex(2), -p.vertex(2));
  const auto planes = q.HalfPlanes();
  ASSERT_EQ(planes.size(), 7u);
  for (int j = 0; j < q.size(); ++j) {
    EXPECT_NEAR(planes[j].normal.norm(), 1.0, 1e-12);
    EXPECT_NEAR(planes[j].normal.dot(q.vertex(j)), planes[j].offset, 1e-12);
    EXPECT_NEAR(planes[j].normal.dot(q.vertex(j + 1)), planes[j].offset, 1e-12);
    EXPECT_NEAR(q.Support(planes[j].normal), planes[j].offset, 1e-12);
    for (const Vec2& v : q.vertices()) EXPECT_LE(planes[j].normal.dot(v), planes[j].offset + 1e-12);
  }
  EXPECT_NEAR(Square(1).Support(Vec2(1, 1).normalized()), std::sqrt(2.0), 1e-12);
}

// Distance from p to the polygon's boundary, brute force over segments.
double BoundaryDistance(const ConvexPolygon& poly, const Vec2& p) {
  double best = 1e300;
  for (int i = 0; i < poly.size(); ++i) {
    const Vec2 a = poly.vertex(i);
    const Vec2 e = poly.Edge(i);
    const double t = std::clamp((p - a).dot(e) / e.squaredNorm(), 0.0, 1.0);
    best = std::min(best, (p - a - t * e).norm());
  }
  return best;
}

TEST(ConvexPolygon, SignedDistanceMatchesBruteForceAndItsGradient) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.6, 0.6);
  for (int trial = 0; trial < 300; ++trial) {
    const ConvexPolygon poly = RandomConvexPolygon(rng, 3 + trial % 8);
    const Vec2 p(u(rng), u(rng));
    Vec2 grad;
    const double sd = poly.SignedDistance(p, &grad);
    const double expected = (poly.Contains(p) ? -1.0 : 1.0) * BoundaryDistance(poly, p);
    EXPECT_NEAR(sd, expected, 1e-12);
    EXPECT_EQ(poly.Contains(p), sd < 0.0);
    const double h = 1e-7;
    for (int axis = 0; axis < 2; ++axis) {
      Vec2 s = Vec2::Zero();
      s[axis] = h;
      const double fd = (poly.SignedDistance(p + s) - poly.SignedDistance(p - s)) / (2 * h);
      EXPECT_NEAR(fd, grad[axis], 1e-5);
    }
  }
}

// Vertices of a and b match as sets (to tolerance).
void ExpectSameVertices(const ConvexPolygon& a, const ConvexPolygon& b) {
  ASSERT_EQ(a.size(), b.size());
  for (const Vec2& v : a.vertices()) {
    double best = 1e300;
    for (const Vec2& w : b.vertices()) best = std::min(best, (v - w).norm());
    EXPECT_LT(best, 1e-9);
  }
}

TEST(MinkowskiSum, EqualsHullOfPairwiseSums) {
  std::mt19937 rng(4);
  for (int trial = 0; trial < 2000; ++trial) {
    const ConvexPolygon a = RandomConvexPolygon(rng, 3 + trial % 8).Translated(Vec2(0.4, -0.1));
    const ConvexPolygon b = RandomConvexPolygon(rng, 3 + (trial / 8) % 8);
    std::vector<Vec2> sums;
    for (const Vec2& p : a.vertices()) {
      for (const Vec2& q : b.vertices()) sums.push_back(p + q);
    }
    ExpectSameVertices(MinkowskiSum(a, b), *ConvexPolygon::Hull(sums));
  }
  // Parallel edges merge: two axis-aligned squares give a square.
  ExpectSameVertices(MinkowskiSum(Square(1), Square(0.5)), Square(1.5));
}

// Brute-force signed distance between convex polygons: apart, the smallest
// vertex-to-edge distance; overlapping, minus the smallest overlap along an
// edge normal of either (separating axis theorem).
double BruteForceDistance(const ConvexPolygon& a, const ConvexPolygon& b) {
  double depth = 1e300;
  bool separated = false;
  for (const ConvexPolygon* p : {&a, &b}) {
    for (const HalfPlane& h : p->HalfPlanes()) {
      const double overlap = a.Support(h.normal) + b.Support(-h.normal);
      const double overlap2 = b.Support(h.normal) + a.Support(-h.normal);
      depth = std::min({depth, overlap, overlap2});
      separated = separated || overlap <= 0.0 || overlap2 <= 0.0;
    }
  }
  if (!separated) return -depth;
  double d = 1e300;
  for (const Vec2& v : a.vertices()) d = std::min(d, BoundaryDistance(b, v));
  for (const Vec2& v : b.vertices()) d = std::min(d, BoundaryDistance(a, v));
  return d;
}

TEST(Closest, AgreesWithBruteForceApartAndOverlapping) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-0.8, 0.8);
  int overlapping = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    const ConvexPolygon a = RandomConvexPolygon(rng, 3 + trial % 8);
    const ConvexPolygon b =
        RandomConvexPolygon(rng, 3 + (trial / 8) % 8).Translated(Vec2(u(rng), u(rng)));
    const ClosestPoints c = Closest(a, b);
    EXPECT_NEAR(c.distance, BruteForceDistance(a, b), 1e-9);
    EXPECT_NEAR((c.point_a - c.point_b).norm(), std::abs(c.distance), 1e-9);
    EXPECT_LE(a.SignedDistance(c.point_a), 1e-9);
    EXPECT_LE(b.SignedDistance(c.point_b), 1e-9);
    // Translating B along direction by |distance| makes them touch.
    const ConvexPolygon moved = b.Translated(-c.distance * c.direction);
    EXPECT_NEAR(Closest(a, moved).distance, 0.0, 1e-9);
    overlapping += c.distance < 0.0;
  }
  EXPECT_GT(overlapping, 200);
  EXPECT_LT(overlapping, 1800);
}

TEST(Closest, PolygonToPoint) {
  const ConvexPolygon s = Square(1);
  ClosestPoints c = Closest(s, Vec2(3, 0));
  EXPECT_NEAR(c.distance, 2.0, 1e-12);
  EXPECT_TRUE(c.point_a.isApprox(Vec2(1, 0)));
  c = Closest(s, Vec2(0.5, 0.1));
  EXPECT_NEAR(c.distance, -0.5, 1e-12);
  EXPECT_TRUE(c.point_a.isApprox(Vec2(1, 0.1)));
}

TEST(WindingNumber, CountsTurns) {
  const std::vector<Vec2> ccw{{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
  EXPECT_EQ(WindingNumber(ccw, Vec2(0.2, 0.3)), 1);
  EXPECT_EQ(WindingNumber(ccw, Vec2(2, 0)), 0);
  const std::vector<Vec2> cw(ccw.rbegin(), ccw.rend());
  EXPECT_EQ(WindingNumber(cw, Vec2(0, 0)), -1);
  std::vector<Vec2> twice(ccw);
  twice.insert(twice.end(), ccw.begin(), ccw.end());
  EXPECT_EQ(WindingNumber(twice, Vec2(0, 0)), 2);
}

TEST(Pose2, ComposesAndInverts) {
  const Pose2 a(1, 2, 0.5);
  const Pose2 b(-0.3, 0.7, -1.1);
  const Vec2 p(0.4, -0.9);
  EXPECT_TRUE(((a * b) * p).isApprox(a * (b * p)));
  EXPECT_TRUE((a.Inverse() * (a * p)).isApprox(p));
  EXPECT_NEAR(WrapAngle(3 * std::numbers::pi), std::numbers::pi, 1e-12);
  EXPECT_NEAR(WrapAngle(-0.5), -0.5, 1e-15);
}

}  // namespace
}  // namespace corral
