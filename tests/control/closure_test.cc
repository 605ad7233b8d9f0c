// Tests of the decentralized closure test: D_theta, g_j, J_i, polygonal
// robots, the ring check, against independent computations.
#include "corral/control/closure.h"

#include <gtest/gtest.h>

#include "test_util.h"

namespace corral {
namespace {

using testing::RandomConvexPolygon;

ConvexPolygon Box(double hx, double hy) {
  return *ConvexPolygon::Create({{-hx, -hy}, {hx, -hy}, {hx, hy}, {-hx, hy}}, nullptr);
}

TEST(ObjectModel, DifferenceBodyIsCentrallySymmetricWithParallelEdgePairs) {
  std::mt19937 rng(10);
  for (int m = 3; m <= 10; ++m) {
    const ConvexPolygon o = RandomConvexPolygon(rng, m);
    const ObjectModel object(Footprint::Polygon(o));
    const ConvexPolygon& d = *object.DifferenceCore();
    EXPECT_LE(d.size(), 2 * m);
    EXPECT_EQ(d.size() % 2, 0);
    const int e = d.size();
    for (int j = 0; j < e; ++j) {
      EXPECT_TRUE(d.vertex(j).isApprox(-d.vertex(j + e / 2), 1e-9)) << "m=" << m;
      EXPECT_TRUE(object.Normals()[j].isApprox(-object.Normals()[(j + e / 2) % e], 1e-9));
      EXPECT_NEAR(object.Offsets()[j], object.Offsets()[(j + e / 2) % e], 1e-12);
    }
    // D_0 is O (+) (-O): its support is h_O(u) + h_O(-u).
    const Vec2 u = Vec2(0.3, -0.8).normalized();
    EXPECT_NEAR(d.Support(u), o.Support(u) + o.Support(-u), 1e-12);
    EXPECT_NEAR(object.RhoMax(), d.MaxRadius(), 0.0);
  }
}

// A square object of half-side 0.5 has D_0 = [-1, 1]^2.
TEST(PointPairConstraint, HandCheckedSquare) {
  const ObjectModel square(Footprint::Polygon(Box(0.5, 0.5)));
  const RotationInterval zero = RotationInterval::Fixed(0.0);
  // Neighbours at (0.8, 0) and (0, 0.8) differ by (-0.8, 0.8): g = 0.8 - 1.
  PairConstraint g = PointPairConstraint(square, Vec2(-0.8, 0.8), 0.0, zero);
  EXPECT_NEAR(g.value, -0.2, 1e-12);
  EXPECT_TRUE(g.satisfied());
  // Equally close edges x = -1 and y = 1: the generalized gradient is their
  // normals' bisector; w.r.t. q_i it points away from the neighbour.
  EXPECT_TRUE(g.d_value_d_qi.isApprox(Vec2(1, -1).normalized(), 1e-9))
      << g.d_value_d_qi.transpose();
  // Outside D the margin is the Euclidean distance to D's corner.
  g = PointPairConstraint(square, Vec2(1.2, 1.2), 0.0, zero);
  EXPECT_NEAR(g.value, 0.2 * std::sqrt(2.0), 1e-12);
  EXPECT_FALSE(g.satisfied());
  EXPECT_TRUE(g.d_value_d_qi.isApprox(-Vec2(1, 1).normalized(), 1e-9));
  // Circles of radius 0.05 and 0.1 grow D by 0.15.
  g = PointPairConstraint(square, Vec2(1.1, 0.0), 0.15, zero);
  EXPECT_NEAR(g.value, -0.05, 1e-12);
  // The same square turned by 45 degrees: D's edges are at distance 1 along
  // the diagonals, so (0.8, 0.8) with |d| = 1.131 is outside.
  g = PointPairConstraint(square, Vec2(0.8, 0.8), 0.0,
                          RotationInterval::Fixed(std::numbers::pi / 4));
  EXPECT_NEAR(g.value, std::sqrt(0.8 * 0.8 * 2) - 1.0, 1e-12);
}

// Figure 6: over [-pi/4, pi/4] the arc of d sweeps 90 degrees.
TEST(PointPairConstraint, HandCheckedRotationInterval) {
  const ObjectModel square(Footprint::Polygon(Box(0.5, 0.5)));
  const RotationInterval quarter{-std::numbers::pi / 4, std::numbers::pi / 4};
  // d = (0.8, 0): the arc spans -45..45 deg, the farthest point along x is 0.8.
  PairConstraint g = PointPairConstraint(square, Vec2(0.8, 0.0), 0.0, quarter);
  EXPECT_NEAR(g.value, -0.2, 1e-12);
  EXPECT_TRUE(g.d_value_d_qi.isApprox(Vec2(-1, 0), 1e-9));  // radial: the circular arc
  // d = (0.8, 0.8): satisfied at theta = 0, but the arc reaches the x axis
  // with radius 1.131 > 1.
  EXPECT_TRUE(
      PointPairConstraint(square, Vec2(0.8, 0.8), 0.0, RotationInterval::Fixed(0.0)).satisfied());
  g = PointPairConstraint(square, Vec2(0.8, 0.8), 0.0, quarter);
  EXPECT_NEAR(g.value, std::sqrt(1.28) - 1.0, 1e-12);
  EXPECT_FALSE(g.satisfied());
  // d = (0.5, 0.5) (|d| = 0.707): over the interval the worst point is on an
  // axis at 0.707 - 1.
  g = PointPairConstraint(square, Vec2(0.5, 0.5), 0.0, quarter);
  EXPECT_NEAR(g.value, std::sqrt(0.5) - 1.0, 1e-12);
}

TEST(PointPairConstraint, CircularObjectIsRotationInvariant) {
  const ObjectModel disc(Footprint::Circle(0.3));
  for (double w : {0.0, 0.5, 3.0}) {
    const PairConstraint g =
        PointPairConstraint(disc, Vec2(0.5, 0.2), 0.1, RotationInterval::Around(0.0, w));
    EXPECT_NEAR(g.value, std::hypot(0.5, 0.2) - 0.6 - 0.1, 1e-12);  // Section 3.5
  }
}

// A fixed slice: the margin is the signed distance between C_obj_i and C_obj_k
// computed from the polygons themselves.
TEST(PointPairConstraint, SliceEqualsDistanceBetweenCObjs) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 2000; ++trial) {
    const ObjectModel object(Footprint::Polygon(RandomConvexPolygon(rng, 3 + trial % 8)));
    const double theta = 3.0 * u(rng);
    const double r_i = trial % 3 == 0 ? 0.0 : 0.05 * (1 + u(rng));
    const double r_k = trial % 2 == 0 ? 0.0 : 0.05 * (1 + u(rng));
    const Vec2 p_i(u(rng), u(rng));
    const Vec2 p_k = p_i + 0.7 * Vec2(u(rng), u(rng));
    const RoundedConvex c_i = CObj(object, theta, {std::nullopt, p_i, r_i});
    const RoundedConvex c_k = CObj(object, theta, {std::nullopt, p_k, r_k});
    const double expected = Closest(*c_i.core, *c_k.core).distance - r_i - r_k;
    const PairConstraint g =
        PointPairConstraint(object, p_k - p_i, r_i + r_k, RotationInterval::Fixed(theta));
    ASSERT_NEAR(g.value, expected, 1e-9) << "trial " << trial;
    EXPECT_NEAR(g.theta_star, theta, 0.0);
  }
}

// J_i (Section 3.3): the margin over an interval is the worst slice, so it
// agrees with dense sampling: never below any sample, and above the largest
// by no more than the sampling can miss (the point turns at speed |d|).
TEST(PointPairConstraint, IntervalAgreesWithDenseSampling) {
  std::mt19937 rng(12);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int satisfied = 0;
  int mismatched = 0;
  for (int trial = 0; trial < 1000; ++trial) {
    const ObjectModel object(Footprint::Polygon(RandomConvexPolygon(rng, 3 + trial % 8)));
    const double centre = 3.0 * u(rng);
    const double half = trial % 10 == 0 ? 3.5 : 0.6 * std::abs(u(rng));
    const RotationInterval interval = RotationInterval::Around(centre, half);
    const Vec2 d = 0.7 * Vec2(u(rng), u(rng));
    const double radius = trial % 2 ? 0.0 : 0.08 * (1 + u(rng));
    const PairConstraint g = PointPairConstraint(object, d, radius, interval);
    constexpr int kSamples = 4000;
    double sampled = -1e300;
    for (int s = 0; s <= kSamples; ++s) {
      const double theta = interval.theta_min + interval.Width() * s / kSamples;
      sampled = std::max(
          sampled, PointPairConstraint(object, d, radius, RotationInterval::Fixed(theta)).value);
    }
    const double step = interval.Width() / kSamples;
    EXPECT_GE(g.value, sampled - 1e-9) << "trial " << trial;
    EXPECT_LE(g.value, sampled + d.norm() * step + 1e-9) << "trial " << trial;
    EXPECT_TRUE(interval.Contains(g.theta_star));
    EXPECT_NEAR(PointPairConstraint(object, d, radius, RotationInterval::Fixed(g.theta_star)).value,
                g.value, 1e-9);
    satisfied += g.satisfied();
    mismatched += g.satisfied() != (sampled < 0.0);
  }
  EXPECT_GT(satisfied, 100);
  EXPECT_LT(satisfied, 900);
  EXPECT_LE(mismatched, 2);  // only where the worst slice falls between samples
}

TEST(PointPairConstraint, LemmasOneAndTwoHold) {
  std::mt19937 rng(13);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 300; ++trial) {
    const ObjectModel object(Footprint::Polygon(RandomConvexPolygon(rng, 3 + trial % 8)));
    const RotationInterval interval =
        RotationInterval::Around(u(rng), trial % 2 ? 0.0 : 0.4 * std::abs(u(rng)));
    const Vec2 d = 0.7 * Vec2(u(rng), u(rng));
    const double radius = trial % 3 ? 0.0 : 0.05;
    EXPECT_PAIR_LEMMAS_HOLD(object, d, radius, interval);
  }
}

RoundedConvex PlacedBox(const Pose2& pose, double hx = 0.1, double hy = 0.06) {
  return Footprint::Polygon(Box(hx, hy)).At(pose);
}

// Exact polygonal test at one slice: the margin is the signed distance between
// C_OBJ_i and C_OBJ_k built as Minkowski sums (Section 3.4).
TEST(RobotPairConstraint, ExactSliceEqualsDistanceBetweenCOBJs) {
  std::mt19937 rng(14);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 1000; ++trial) {
    const ObjectModel object(Footprint::Polygon(RandomConvexPolygon(rng, 3 + trial % 8)));
    const double theta = 3.0 * u(rng);
    const Robot a{1, Pose2(u(rng), u(rng), 3 * u(rng)), testing::RandomFootprint(rng)};
    const Robot b{2, Pose2(a.pose.t + 0.8 * Vec2(u(rng), u(rng)), 3 * u(rng)),
                  testing::RandomFootprint(rng)};
    const RoundedConvex sa = a.footprint.At(a.pose);
    const RoundedConvex sb = b.footprint.At(b.pose);
    const RoundedConvex ca = CObj(object, theta, sa);
    const RoundedConvex cb = CObj(object, theta, sb);
    const double expected = Closest(ca, cb).distance;
    const PairConstraint g = RobotPairConstraint(object, sa, sb, RotationInterval::Fixed(theta));
    ASSERT_NEAR(g.value, expected, 1e-9) << "trial " << trial;
    // Proposition 3: the virtual points are conservative.
    ClosureOptions virtual_points;
    virtual_points.method = PolygonMethod::kVirtualPoints;
    const PairConstraint v =
        RobotPairConstraint(object, sa, sb, RotationInterval::Fixed(theta), virtual_points);
    EXPECT_GE(v.value, g.value - 1e-9);
    if (v.satisfied()) {
      EXPECT_LT(expected, 0.0);
    }
  }
}

// Over an interval the exact method's margin bounds every slice from above
// and is within its tolerance of the worst sampled slice (or the virtual
// points, whichever is tighter).
TEST(RobotPairConstraint, ExactIntervalIsSoundAndTight) {
  std::mt19937 rng(15);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  ClosureOptions options;
  ClosureOptions virtual_points;
  virtual_points.method = PolygonMethod::kVirtualPoints;
  int exact_only = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const ObjectModel object(Footprint::Polygon(RandomConvexPolygon(rng, 3 + trial % 8)));
    const RotationInterval interval = RotationInterval::Around(3 * u(rng), 0.5 * std::abs(u(rng)));
    const RoundedConvex sa = PlacedBox(Pose2(u(rng), u(rng), 3 * u(rng)));
    const RoundedConvex sb = PlacedBox(Pose2(sa.centre + 0.8 * Vec2(u(rng), u(rng)), 3 * u(rng)));
    const PairConstraint g = RobotPairConstraint(object, sa, sb, interval, options);
    const PairConstraint v = RobotPairConstraint(object, sa, sb, interval, virtual_points);
    double sampled = -1e300;
    for (int s = 0; s <= 500; ++s) {
      const double theta = interval.theta_min + interval.Width() * s / 500;
      sampled = std::max(sampled,
                         RobotPairConstraint(object, sa, sb, RotationInterval::Fixed(theta)).value);
    }
    EXPECT_GE(g.value, sampled - 1e-9) << "trial " << trial;
    EXPECT_LE(g.value, v.value + 1e-12);
    const double slack = object.RhoMax() * interval.Width() / 1000;
    EXPECT_LE(g.value, std::min(v.value, sampled + options.margin_tolerance + slack) + 1e-9)
        << "trial " << trial;
    if (v.satisfied()) {
      EXPECT_TRUE(g.satisfied());
    }
    exact_only += g.satisfied() && !v.satisfied();
  }
  EXPECT_GT(exact_only, 5);  // the exact test accepts scenes Proposition 3 does not
}

TEST(ClosureOptions, Validates) {
  std::string error;
  ClosureOptions o;
  EXPECT_TRUE(o.IsValid(&error));
  o.margin_tolerance = 0.0;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("margin_tolerance"), std::string::npos);
  o = {};
  o.max_slices = 0;
  EXPECT_FALSE(o.IsValid(&error));
}

std::vector<Robot> PointRing(int n, double radius, double phase = 0.0) {
  std::vector<Robot> robots;
  for (int i = 0; i < n; ++i) {
    const double a = phase + 2 * std::numbers::pi * i / n;
    robots.push_back(
        {i + 1, Pose2(radius * std::cos(a), radius * std::sin(a), 0.0), Footprint::Point()});
  }
  return robots;
}

TEST(CounterClockwiseOrder, SortsByAngleNotInputOrder) {
  std::vector<Robot> robots = PointRing(5, 1.0, 0.1);
  std::swap(robots[0], robots[3]);
  std::swap(robots[1], robots[4]);
  const std::vector<int> order = CounterClockwiseOrder(robots, Vec2::Zero());
  for (size_t k = 0; k + 1 < order.size(); ++k) {
    const Vec2 a = robots[order[k]].pose.t;
    const Vec2 b = robots[order[k + 1]].pose.t;
    EXPECT_LT(std::atan2(a.y(), a.x()), std::atan2(b.y(), b.x()));
  }
}

// The square of half-side 0.5 with four point robots at distance a on the
// axes: consecutive robots differ by a (1, 1)-ish, so they cage iff a < 1.
TEST(TestTeam, FourPointRobotsAroundASquare) {
  const ObjectModel square(Footprint::Polygon(Box(0.5, 0.5)));
  const RotationInterval zero = RotationInterval::Fixed(0.0);
  TeamClosure t = TestTeam(square, Pose2(), PointRing(4, 0.8), zero);
  EXPECT_TRUE(t.all_satisfied);
  EXPECT_TRUE(t.encloses);
  EXPECT_TRUE(t.caged);
  ASSERT_EQ(t.robots.size(), 4u);
  for (const auto& r : t.robots) EXPECT_NEAR(r.closure.margin(), -0.2, 1e-12);
  t = TestTeam(square, Pose2(), PointRing(4, 1.2), zero);
  EXPECT_FALSE(t.caged);
  for (const auto& r : t.robots) EXPECT_FALSE(r.closure.satisfied());
  // The object shifted onto a robot: it overlaps, so no enclosure.
  t = TestTeam(square, Pose2(0.5, 0.0, 0.0), PointRing(4, 0.8), zero);
  EXPECT_FALSE(t.encloses);
  // Rotating by 45 degrees opens the gaps: D's half-width along the diagonal
  // is 1, and consecutive robots are 0.8 sqrt(2) = 1.13 apart.
  t = TestTeam(square, Pose2(), PointRing(4, 0.8),
               RotationInterval::Around(0.0, std::numbers::pi / 4));
  EXPECT_FALSE(t.caged);
}

TEST(TestTeam, RobotsOnOneSideDoNotEnclose) {
  const ObjectModel square(Footprint::Polygon(Box(0.5, 0.5)));
  std::vector<Robot> robots;
  for (int i = 0; i < 3; ++i)
    robots.push_back({i + 1, Pose2(0.7, -0.4 + 0.4 * i, 0.0), Footprint::Point()});
  const TeamClosure t = TestTeam(square, Pose2(), robots, RotationInterval::Fixed(0.0));
  EXPECT_FALSE(t.encloses);
  EXPECT_FALSE(t.caged);
  // Two robots can never cage: the union of two convex sets has no hole.
  EXPECT_FALSE(TestTeam(square, Pose2(), PointRing(2, 0.6), RotationInterval::Fixed(0.0)).caged);
}

TEST(TestTeam, ReportsNeighboursInCounterClockwiseOrder) {
  const ObjectModel square(Footprint::Polygon(Box(0.5, 0.5)));
  std::vector<Robot> robots = PointRing(4, 0.8);
  std::swap(robots[1], robots[3]);
  const TeamClosure t = TestTeam(square, Pose2(), robots, RotationInterval::Fixed(0.0));
  for (const auto& r : t.robots) {
    const Vec2 self = robots[r.index].pose.t;
    EXPECT_GT(Cross(self, robots[r.right].pose.t), 0.0);  // right = next counter-clockwise
    EXPECT_LT(Cross(self, robots[r.left].pose.t), 0.0);
  }
}

TEST(TestTeam, RectangularRobotsExactAcceptsWhatVirtualPointsRefuse) {
  // Three 0.2 x 0.12 m robots around a triangle (the paper's Figure 10): long
  // sides facing the gaps.
  const ObjectModel tri(Footprint::Polygon(
      *ConvexPolygon::Create({{0.3, 0}, {-0.15, 0.26}, {-0.15, -0.26}}, nullptr)));
  std::vector<Robot> robots;
  for (int i = 0; i < 3; ++i) {
    const double a = std::numbers::pi / 3 + 2 * std::numbers::pi * i / 3;
    robots.push_back({i + 1,
                      Pose2(0.36 * std::cos(a), 0.36 * std::sin(a), a + std::numbers::pi / 2),
                      Footprint::Polygon(Box(0.1, 0.06))});
  }
  ClosureOptions virtual_points;
  virtual_points.method = PolygonMethod::kVirtualPoints;
  const RotationInterval fixed = RotationInterval::Fixed(0.0);
  const TeamClosure exact = TestTeam(tri, Pose2(), robots, fixed);
  const TeamClosure virt = TestTeam(tri, Pose2(), robots, fixed, virtual_points);
  for (size_t k = 0; k < exact.robots.size(); ++k) {
    EXPECT_LE(exact.robots[k].closure.margin(), virt.robots[k].closure.margin() + 1e-12);
  }
  EXPECT_TRUE(exact.caged);
}

}  // namespace
}  // namespace corral
