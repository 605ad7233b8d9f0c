// Tests of the exact caging oracle (docs/design.md, Closure geometry) on scenes whose answers are
// worked out by hand, and its invariants on random scenes.
#include "corral/control/oracle.h"

#include <cmath>
#include <cstdio>
#include <numbers>
#include <optional>
#include <random>
#include <string>

#include <gtest/gtest.h>

namespace corral {
namespace {

constexpr double kPi = std::numbers::pi;

ConvexPolygon Rectangle(double half_x, double half_y) {
  std::string error;
  auto p = ConvexPolygon::Create(
      {{half_x, -half_y}, {half_x, half_y}, {-half_x, half_y}, {-half_x, -half_y}}, &error);
  EXPECT_TRUE(p) << error;
  return *p;
}

Robot PointRobot(int id, double x, double y) { return {id, Pose2(x, y, 0.0), Footprint::Point()}; }

Robot CircleRobot(int id, double x, double y, double radius) {
  return {id, Pose2(x, y, 0.0), Footprint::Circle(radius)};
}

// A rectangular robot covering [x0, x1] x [y0, y1].
Robot Wall(int id, double x0, double y0, double x1, double y1) {
  return {id, Pose2((x0 + x1) / 2, (y0 + y1) / 2, 0.0),
          Footprint::Polygon(Rectangle((x1 - x0) / 2, (y1 - y0) / 2))};
}

// The square object of half-side s = 0.5 at the origin. At theta = 0 a point
// robot's C_obj(p) = p + (-O) is the same square centred at p.
ObjectModel Square() { return ObjectModel(Footprint::Polygon(Rectangle(0.5, 0.5))); }

// Robots at (+-a, 0) and (0, +-a). With point robots, the squares at (a, 0) and
// (0, a) overlap iff a - s < s, i.e. a < 2s = 1; the origin is free iff a > s.
// So the square is caged iff 0.5 < a < 1, and the cage is the square of
// half-side a - s.
template <typename MakeRobot>
std::vector<Robot> FourAround(double a, MakeRobot make) {
  return {make(1, a, 0.0), make(2, 0.0, a), make(3, -a, 0.0), make(4, 0.0, -a)};
}

std::vector<Robot> FourPoints(double a) { return FourAround(a, PointRobot); }

// With circle robots of radius r the C_OBJ are squares grown by r; neighbours'
// nearest points are square corners sqrt(2) (a - 2s) apart, so they overlap
// iff a < 2s + sqrt(2) r.
std::vector<Robot> FourCircles(double a, double r) {
  return FourAround(a, [r](int id, double x, double y) { return CircleRobot(id, x, y, r); });
}

double SignedArea(const std::vector<Vec2>& ring) {
  double twice = 0.0;
  for (std::size_t i = 0; i < ring.size(); ++i) {
    twice += Cross(ring[i], ring[(i + 1) % ring.size()]);
  }
  return twice / 2;
}

TEST(OracleCagedAt, FourPointRobotsCageTheSquareBetweenTheThresholds) {
  for (const double a : {0.55, 0.9, 0.98}) {
    const OracleSlice slice = OracleCagedAt(Square(), Pose2(), FourPoints(a));
    EXPECT_TRUE(slice.caged) << "a = " << a;
    EXPECT_FALSE(slice.object_in_collision) << "a = " << a;
  }
}

TEST(OracleCagedAt, FourPointRobotsTooFarApartLeaveGaps) {
  for (const double a : {1.02, 1.5, 3.0}) {
    const OracleSlice slice = OracleCagedAt(Square(), Pose2(), FourPoints(a));
    EXPECT_FALSE(slice.caged) << "a = " << a;
    EXPECT_FALSE(slice.object_in_collision) << "a = " << a;
  }
}

TEST(OracleCagedAt, FourPointRobotsTooCloseOverlapTheObject) {
  for (const double a : {0.2, 0.45}) {
    const OracleSlice slice = OracleCagedAt(Square(), Pose2(), FourPoints(a));
    EXPECT_FALSE(slice.caged) << "a = " << a;
    EXPECT_TRUE(slice.object_in_collision) << "a = " << a;
  }
}

TEST(OracleCagedAt, ThreeRobotsOnOneSideDoNotCage) {
  // Their squares overlap into one wall at x in [0.4, 1.4]: no hole at all.
  const std::vector<Robot> robots = {PointRobot(1, 0.9, -0.9), PointRobot(2, 0.9, 0.0),
                                     PointRobot(3, 0.9, 0.9)};
  const OracleSlice slice = OracleCagedAt(Square(), Pose2(), robots);
  EXPECT_FALSE(slice.caged);
  EXPECT_FALSE(slice.object_in_collision);
}

TEST(OracleCagedAt, ARobotOverlappingTheObjectInsideTheCageIsACollision) {
  std::vector<Robot> robots = FourPoints(0.9);
  robots.push_back(PointRobot(5, 0.2, 0.1));
  const OracleSlice slice = OracleCagedAt(Square(), Pose2(), robots);
  EXPECT_FALSE(slice.caged);
  EXPECT_TRUE(slice.object_in_collision);
}

// Sixteen point robots 0.75 m apart on the square of half-side 1.5 (their
// squares overlap: 0.75 < 2s) leave the hole [-1, 1]^2, and a robot at the
// origin an island [-0.5, 0.5]^2 inside it, apart from the ring.
std::vector<Robot> RingWithIsland() {
  std::vector<Robot> robots = {PointRobot(0, 0.0, 0.0)};
  int id = 1;
  for (int k = -2; k < 2; ++k) {
    const double t = 0.75 * k;
    robots.push_back(PointRobot(id++, t, -1.5));
    robots.push_back(PointRobot(id++, 1.5, t));
    robots.push_back(PointRobot(id++, -t, 1.5));
    robots.push_back(PointRobot(id++, -1.5, -t));
  }
  return robots;
}

TEST(OracleCagedAt, ARobotAloneInsideTheCageIsAnIsland) {
  const std::vector<Robot> robots = RingWithIsland();
  const OracleSlice on_island = OracleCagedAt(Square(), Pose2(0.2, 0.1, 0.0), robots);
  EXPECT_TRUE(on_island.object_in_collision);
  EXPECT_FALSE(on_island.caged);
  const OracleSlice beside = OracleCagedAt(Square(), Pose2(0.75, -0.75, 0.0), robots);
  EXPECT_FALSE(beside.object_in_collision);
  EXPECT_TRUE(beside.caged);

  const OracleRegions regions = OracleRegionsAt(Square(), Pose2(0.75, -0.75, 0.0), robots);
  ASSERT_EQ(regions.outers.size(), 2u);
  EXPECT_NEAR(SignedArea(regions.closure_region), 4.0, 1e-12);
}

TEST(OracleCagedAt, TheObjectPoseMovesWithTheScene) {
  // The caging square of half-side 0.1 around (3, -2): caged at its centre,
  // not 0.2 away from it (inside a C_obj), nor in the free space outside.
  std::vector<Robot> robots = FourPoints(0.6);
  for (Robot& r : robots) r.pose.t += Vec2(3.0, -2.0);
  EXPECT_TRUE(OracleCagedAt(Square(), Pose2(3.0, -2.0, 0.0), robots).caged);
  EXPECT_TRUE(OracleCagedAt(Square(), Pose2(3.2, -2.0, 0.0), robots).object_in_collision);
  EXPECT_FALSE(OracleCagedAt(Square(), Pose2(0.0, 0.0, 0.0), robots).caged);
}

TEST(OracleCagedAt, CircleRobotsCageOnlyBelowTheRoundedThreshold) {
  const double r = 0.1;
  const double threshold = 1.0 + std::sqrt(2.0) * r;  // 1.1414 m
  // The 64-gon overshoots a circle by r (1 / cos(pi / 64) - 1) = 1.2e-4 m.
  EXPECT_TRUE(OracleCagedAt(Square(), Pose2(), FourCircles(threshold - 0.01, r)).caged);
  EXPECT_FALSE(OracleCagedAt(Square(), Pose2(), FourCircles(threshold + 0.01, r)).caged);
  // The origin is free iff a - s > r.
  EXPECT_TRUE(OracleCagedAt(Square(), Pose2(), FourCircles(0.59, r)).object_in_collision);
  EXPECT_TRUE(OracleCagedAt(Square(), Pose2(), FourCircles(0.61, r)).caged);
}

TEST(OracleCagedAt, ACoarseCircumscribedPolygonErrsTowardCaged) {
  // An octagon's corners at 45 degrees reach r / cos(pi / 8): the neighbours'
  // corners then meet for a < 1 + sqrt(2) r / cos(pi / 8) = 1.1531 m, so a
  // scene the true circles leave open (a = 1.15 > 1.1414) reads as caged.
  OracleOptions octagons;
  octagons.circle_segments = 8;
  EXPECT_TRUE(OracleCagedAt(Square(), Pose2(), FourCircles(1.15, 0.1), octagons).caged);
  EXPECT_FALSE(OracleCagedAt(Square(), Pose2(), FourCircles(1.16, 0.1), octagons).caged);
  EXPECT_FALSE(OracleCagedAt(Square(), Pose2(), FourCircles(1.15, 0.1)).caged);
}

// The polygon standing for a rounded set (square core of half-side 0.5 centred
// at c, grown by r) contains it: on every edge's outward normal n its support
// n.c + s (|n_x| + |n_y|) + r is at most the edge's offset. It is tight: every
// vertex is at most r / cos(pi / N) from the core (and at least r).
void ExpectCircumscribes(const std::vector<Vec2>& ring, const Vec2& c, double r, int segments) {
  ASSERT_GE(ring.size(), 3u);
  EXPECT_GT(SignedArea(ring), 0.0);
  for (std::size_t i = 0; i < ring.size(); ++i) {
    const Vec2& v = ring[i];
    const Vec2 e = ring[(i + 1) % ring.size()] - v;
    const Vec2 n = Vec2(e.y(), -e.x()).normalized();
    const double support = n.dot(c) + 0.5 * (std::abs(n.x()) + std::abs(n.y())) + r;
    EXPECT_LE(support, n.dot(v) + 1e-12) << "edge " << i;
    const Vec2 outside = ((v - c).cwiseAbs() - Vec2(0.5, 0.5)).cwiseMax(0.0);
    EXPECT_LE(outside.norm(), r / std::cos(kPi / segments) + 1e-12) << "vertex " << i;
    EXPECT_GE(outside.norm(), r - 1e-12) << "vertex " << i;
  }
}

TEST(OracleRegionsAt, ARoundedCObjIsCircumscribed) {
  const Vec2 c(0.3, -0.2);
  for (const int segments : {7, 8, 64}) {
    OracleOptions options;
    options.circle_segments = segments;
    const OracleRegions regions = OracleRegionsAt(Square(), Pose2(5.0, 5.0, 0.0),
                                                  {CircleRobot(1, c.x(), c.y(), 0.1)}, options);
    ASSERT_EQ(regions.outers.size(), 1u);
    ExpectCircumscribes(regions.outers[0], c, 0.1, segments);
    EXPECT_TRUE(regions.holes[0].empty());
    EXPECT_TRUE(regions.closure_region.empty());
  }
}

TEST(OracleRegionsAt, ACircularObjectAroundAPointRobotIsARegularPolygon) {
  const ObjectModel disc(Footprint::Circle(0.3));
  const OracleRegions regions = OracleRegionsAt(disc, Pose2(), {PointRobot(1, 1.0, 2.0)});
  ASSERT_EQ(regions.outers.size(), 1u);
  ASSERT_EQ(regions.outers[0].size(), 64u);
  for (const Vec2& v : regions.outers[0]) {
    EXPECT_NEAR((v - Vec2(1.0, 2.0)).norm(), 0.3 / std::cos(kPi / 64), 1e-12);
  }
}

TEST(OracleRegionsAt, TheCageIsTheHoleOfOneCounterClockwiseOuter) {
  // a = 0.9: one ring of four squares around the square hole of half-side 0.4.
  const OracleRegions regions = OracleRegionsAt(Square(), Pose2(), FourPoints(0.9));
  ASSERT_EQ(regions.outers.size(), 1u);
  ASSERT_EQ(regions.holes.size(), 1u);
  ASSERT_EQ(regions.holes[0].size(), 1u);
  EXPECT_GT(SignedArea(regions.outers[0]), 0.0);
  EXPECT_NEAR(SignedArea(regions.holes[0][0]), -0.64, 1e-12);
  EXPECT_NEAR(SignedArea(regions.closure_region), 0.64, 1e-12);
  for (const Vec2& v : regions.closure_region) {
    EXPECT_NEAR(v.cwiseAbs().maxCoeff(), 0.4, 1e-12);
  }
}

TEST(OracleRegionsAt, SeparateCObjsHaveNoHoles) {
  const OracleRegions regions = OracleRegionsAt(Square(), Pose2(), FourPoints(1.1));
  ASSERT_EQ(regions.outers.size(), 4u);
  for (std::size_t i = 0; i < regions.outers.size(); ++i) {
    EXPECT_NEAR(SignedArea(regions.outers[i]), 1.0, 1e-12);
    EXPECT_TRUE(regions.holes[i].empty());
  }
  EXPECT_TRUE(regions.closure_region.empty());
}

// A stick of half-length 1 m and half-width 0.05 m along x at the origin.
ObjectModel Stick() { return ObjectModel(Footprint::Polygon(Rectangle(1.0, 0.05))); }

// Walls 0.2 m thick around the box [-hx, hx] x [-hy, hy], the top wall split by
// a slot x in (-0.2, 0.2).
std::vector<Robot> SlottedBox(double hx, double hy) {
  const double t = 0.2;
  return {Wall(1, -hx - t, -hy - t, hx + t, -hy), Wall(2, hx, -hy - t, hx + t, hy + t),
          Wall(3, 0.2, hy, hx + t, hy + t), Wall(4, -hx - t, hy, -0.2, hy + t),
          Wall(5, -hx - t, -hy - t, -hx, hy + t)};
}

// The box [-1.2, 1.2]^2: the stick turns freely inside it. Lying flat it is
// caged: its C_OBJs close the slot, leaving x in (-0.2, 0.2), y in (-1.15,
// 1.15). Upright (|theta| near pi / 2) it leaves through the slot; it cannot
// cross the 0.2 m deep slot at |theta| <= 0.3 (it would need 0.2 / tan(0.3) =
// 0.65 m > 0.4 m of slot).
TEST(OracleCagedOver, AStickThatCanTurnUprightEscapesThroughTheSlot) {
  const std::vector<Robot> box = SlottedBox(1.2, 1.2);
  const Pose2 pose(0.0, 0.0, 0.0);
  EXPECT_TRUE(OracleCagedAt(Stick(), pose, box).caged);
  EXPECT_FALSE(OracleCagedOver(Stick(), pose, box, RotationInterval::Around(0.0, kPi / 2)));
  // Either way round: the object's orientation at the interval's lower or
  // upper end.
  EXPECT_FALSE(OracleCagedOver(Stick(), pose, box, {0.0, kPi / 2}));
  EXPECT_FALSE(OracleCagedOver(Stick(), pose, box, {-kPi / 2, 0.0}));
  // Upright, the slice alone shows the way out.
  EXPECT_FALSE(OracleCagedAt(Stick(), Pose2(0.0, 0.0, kPi / 2), box).caged);
}

TEST(OracleCagedOver, AStickThatCannotTurnUprightStaysCaged) {
  const std::vector<Robot> box = SlottedBox(1.2, 1.2);
  EXPECT_TRUE(OracleCagedOver(Stick(), Pose2(), box, RotationInterval::Around(0.0, 0.2)));
  EXPECT_TRUE(OracleCagedOver(Stick(), Pose2(0.1, 0.3, 0.1), box, {-0.1, 0.2}));
}

// The low box [-1.1, 1.1] x [-0.2, 0.2] jams the stick: it turns at most
// asin(0.2) - 0.05 = 0.15 rad (2 sin(theta) + 2 w <= 0.4), beyond which the
// free region holding it vanishes. Blocked rotation is no escape, even though
// upright sticks poke out through the slot in the slices near pi / 2.
TEST(OracleCagedOver, RobotsThatBlockRotationStillCage) {
  const std::vector<Robot> box = SlottedBox(1.1, 0.2);
  EXPECT_TRUE(OracleCagedAt(Stick(), Pose2(), box).caged);
  EXPECT_TRUE(OracleCagedOver(Stick(), Pose2(), box, RotationInterval::Around(0.0, kPi / 2)));
  EXPECT_TRUE(OracleCagedAt(Stick(), Pose2(0.0, 0.0, 0.2), box).object_in_collision);
}

// A full turn or more is any orientation: one turn of slices closed on
// itself, whatever the width (no slice count that overflows), and the verdict
// of exactly one turn.
TEST(OracleCagedOver, AnIntervalOfMoreThanATurnIsOneTurn) {
  const std::vector<Robot> slotted = SlottedBox(1.2, 1.2);
  const std::vector<Robot> low = SlottedBox(1.1, 0.2);
  std::vector<Robot> ring;
  for (int k = 0; k < 8; ++k) {
    ring.push_back(PointRobot(k + 1, 0.75 * std::cos(k * kPi / 4), 0.75 * std::sin(k * kPi / 4)));
  }
  for (const RotationInterval& wide :
       {RotationInterval{-1e10, 1e10}, RotationInterval::Around(0.0, 1e6),
        RotationInterval::Around(0.0, kPi)}) {
    EXPECT_FALSE(OracleCagedOver(Stick(), Pose2(), slotted, wide)) << wide.Width();
    EXPECT_TRUE(OracleCagedOver(Stick(), Pose2(), low, wide)) << wide.Width();
    // Eight points on the circle of radius 0.75 m, outside the square's
    // circumradius 0.707 m and 0.574 m apart, narrower than its width 1 m:
    // it turns freely and stays caged, so the flood goes all the way round,
    // across the turn's seam, and holds.
    EXPECT_TRUE(OracleCagedOver(Square(), Pose2(0.0, 0.0, 0.3), ring, wide)) << wide.Width();
    EXPECT_FALSE(OracleCagedOver(Square(), Pose2(), FourPoints(0.9), wide)) << wide.Width();
  }
}

TEST(OracleCagedOver, ASingleSliceIsTheSliceVerdict) {
  for (const double a : {0.45, 0.9, 1.1}) {
    EXPECT_EQ(OracleCagedOver(Square(), Pose2(), FourPoints(a), RotationInterval::Fixed(0.0)),
              OracleCagedAt(Square(), Pose2(), FourPoints(a)).caged)
        << "a = " << a;
  }
}

TEST(OracleCagedOver, FourPointRobotsLoseTheSquareAsItTurns) {
  // Turned by 45 degrees, C_obj(p) is the diamond |x - p_x| + |y - p_y| <=
  // sqrt(2) s: those at (a, 0) and (0, a) overlap iff 2a < 2 sqrt(2) s, i.e.
  // a < 0.707 m. a = 0.9 cages the square only while it stays near theta = 0.
  EXPECT_TRUE(OracleCagedOver(Square(), Pose2(), FourPoints(0.9), {-0.05, 0.05}));
  EXPECT_FALSE(OracleCagedOver(Square(), Pose2(), FourPoints(0.9), {-kPi / 4, kPi / 4}));
}

// A scene from a random sweep (10 robots, the object turning by +-0.25 rad)
// whose verdict once depended on the slice density and on where the scene was:
// Boost's point_on_surface put the point standing for a free piece on the
// piece's boundary, inside the next slice's obstacle, and it read as an escape.
TEST(OracleCagedOver, ARandomSceneCagedAtEverySliceDensityAndPlace) {
  std::string error;
  const auto shape = ConvexPolygon::Create({{-0.48320229910820506, 0.39327777068532488},
                                            {-0.22226831816236303, -0.39236117489113409},
                                            {0.34806655878152704, -0.25221854923481013},
                                            {-0.034327584115184218, 0.36776172588426836}},
                                           &error);
  ASSERT_TRUE(shape) << error;
  const ObjectModel object(Footprint::Polygon(*shape));
  const Pose2 pose(0.080901700006713984, 0.26277504239707294, -1.7906257263982424);
  const Footprint box = Footprint::Polygon(Rectangle(0.08, 0.04));
  const std::vector<Robot> robots = {
      {0, {0.50675353903374232, 0.31182402677596838, 4.7138100784244168}, Footprint::Point()},
      {1,
       {0.68231898576953243, 0.7436207608861275, 5.4629059488729208},
       Footprint::Circle(0.052405240772173872)},
      {2, {0.15351892507148621, 0.77927227303004554, 4.4920821280237071}, box},
      {3, {-0.24124179091724546, 0.96350954540850131, 1.3921241577040622}, Footprint::Point()},
      {4,
       {-0.32647613888639399, 0.504226321174717, 0.49154677949396197},
       Footprint::Circle(0.029093929201228684)},
      {5, {-0.47797086538263783, 0.23867240206907511, 0.29306700457944185}, box},
      {6, {-0.30181592187164707, -0.019902739875409525, 0.45779821909837487}, Footprint::Point()},
      {7,
       {-0.11173976763349186, -0.43530358129506264, 4.7921432213081268},
       Footprint::Circle(0.020295108044009982)},
      {8, {0.31554040906444758, -0.37978779997081391, 3.2091287915849827}, box},
      {9, {0.80608432818882547, -0.11410827230957965, 0.66518658550870968}, Footprint::Point()}};
  for (const double slices_per_radian : {60.0, 90.0, 150.0, 400.0}) {
    OracleOptions options;
    options.slices_per_radian = slices_per_radian;
    for (const Vec2& shift : {Vec2(0.0, 0.0), Vec2(13.7, -6.85)}) {
      std::vector<Robot> moved = robots;
      for (Robot& r : moved) r.pose.t += shift;
      EXPECT_TRUE(OracleCagedOver(object, Pose2(pose.t + shift, pose.theta), moved,
                                  RotationInterval::Around(pose.theta, 0.25), options))
          << slices_per_radian << " slices per radian, shifted by " << shift.transpose();
    }
  }
}

// A scene from the closure property sweep where two C_OBJs overlap by only
// 5e-5 m at the worst orientation, far less than the ~5e-3 m they move between
// slices. Flooding a cell straight into the next slice's free space crossed
// that thin wall ("escaped") at some slice densities; going only through
// positions free while the object turns, it stays caged at every density.
TEST(OracleCagedOver, AThinWallMovingFasterThanItsThicknessHolds) {
  std::string error;
  const auto shape = ConvexPolygon::Create({{-0.22659619541089451, -0.016773563420648958},
                                            {-0.0036975630066803256, -0.23334036986611742},
                                            {0.16203843758348521, -0.13413809285081008},
                                            {0.18672257896909128, -0.097031874012563801},
                                            {0.21207486791667948, -0.030542689333625882},
                                            {0.21746803185380303, 0.024645964902127053},
                                            {0.18493787081929378, 0.12725275803028793},
                                            {0.10576632984730203, 0.19096279403848768},
                                            {-0.17975725713251856, 0.095541769567441703}},
                                           &error);
  ASSERT_TRUE(shape) << error;
  const ObjectModel object(Footprint::Polygon(*shape));
  const Pose2 pose(0.26879847338630958, -0.15729480969729243, -3.0820964721784372);
  const RotationInterval interval = {-3.3403916902368529, -2.8238012541200215};
  const std::vector<Robot> robots = {
      PointRobot(1, 0.56276189586484904, -0.2024820409750594),
      PointRobot(2, 0.42949445095150035, 0.060144772154362341),
      CircleRobot(3, 0.04522919893019095, 0.055092921687767471, 0.084035505463364552),
      CircleRobot(4, -0.012671407387344624, -0.32985377974331997, 0.093927856473672258),
      PointRobot(5, 0.2874226836854048, -0.47872537729560183)};
  for (const double slices_per_radian : {10.0, 30.0, 60.0, 200.0}) {
    OracleOptions options;
    options.slices_per_radian = slices_per_radian;
    EXPECT_TRUE(OracleCagedOver(object, pose, robots, interval, options))
        << slices_per_radian << " slices per radian";
  }
}

TEST(OracleCagedOverDeathTest, AnIntervalWithoutTheObjectsOrientationAborts) {
  EXPECT_DEATH(OracleCagedOver(Square(), Pose2(), FourPoints(0.9), {0.1, 0.2}),
               "must contain the object's orientation");
}

TEST(ShrinkFootprint, IsInsideTheOriginal) {
  const Footprint box = Footprint::Polygon(
      *ConvexPolygon::Create({{-0.1, -0.06}, {0.1, -0.06}, {0.1, 0.06}, {-0.1, 0.06}}, nullptr));
  const Footprint small = ShrinkFootprint(box, 0.01);
  ASSERT_EQ(small.kind(), Footprint::Kind::kPolygon);
  EXPECT_NEAR(small.polygon()->Area(), 0.18 * 0.10, 1e-12);
  EXPECT_EQ(ShrinkFootprint(Footprint::Circle(0.05), 0.01).radius(), 0.04);
  EXPECT_EQ(ShrinkFootprint(Footprint::Circle(0.005), 0.01).kind(), Footprint::Kind::kPoint);
  EXPECT_EQ(ShrinkFootprint(Footprint::Point(), 0.01).kind(), Footprint::Kind::kPoint);
}

// Four circle robots (r = 0.1) at a = 1.137 around the square: neighbours'
// grown squares are sqrt(2) (a - 1) = 0.194 m apart at the corners, less than
// 2r = 0.2, so the square is caged with gaps closed by 6 mm. Pushed 3 mm into
// robot 1, its position lies inside C_OBJ_1: releasing robot 1 alone by its
// depth keeps every gap closed; shrinking every robot by 1 cm opens them all.
TEST(OracleCagedInContact, AContactCostsOnlyItsOwnDepth) {
  const double a = 1.137, r = 0.1, depth = 0.003;
  const std::vector<Robot> robots = FourCircles(a, r);
  const Pose2 pushed(a - r - 0.5 + depth, 0.0, 0.0);
  ASSERT_TRUE(OracleCagedAt(Square(), pushed, robots).object_in_collision);

  const std::vector<Robot> released = ReleaseContacts(Square(), pushed, robots, 0.01);
  ASSERT_EQ(released.size(), 4u);
  // Cleared by 0.1 mm beyond the 64-gon's overshoot of the circle.
  const double clearance = 1e-4 + r * (1 / std::cos(kPi / 64) - 1);
  EXPECT_NEAR(released[0].footprint.radius(), r - depth - clearance, 1e-12);
  for (int i = 1; i < 4; ++i) EXPECT_EQ(released[i].footprint.radius(), r) << "robot " << i + 1;
  const OracleSlice slice = OracleCagedInContact(Square(), pushed, robots, 0.01);
  EXPECT_TRUE(slice.caged);
  EXPECT_FALSE(slice.object_in_collision);

  std::vector<Robot> flat = robots;
  for (Robot& robot : flat) robot.footprint = ShrinkFootprint(robot.footprint, 0.01);
  EXPECT_FALSE(OracleCagedAt(Square(), pushed, flat).caged);
  // The true shapes agree once the object is moved back off robot 1.
  EXPECT_TRUE(OracleCagedAt(Square(), Pose2(pushed.t.x() - 2 * depth, 0.0, 0.0), robots).caged);

  // Deeper than max_depth: a collision, not a contact.
  const OracleSlice deep = OracleCagedInContact(Square(), pushed, robots, 0.002);
  EXPECT_TRUE(deep.object_in_collision);
  EXPECT_FALSE(deep.caged);
  EXPECT_EQ(ReleaseContacts(Square(), pushed, robots, 0.002)[0].footprint.radius(), r);
}

TEST(OracleCagedInContact, AFreeObjectIsTheSliceVerdict) {
  for (const double a : {0.7, 1.1, 1.2}) {
    const std::vector<Robot> robots = FourCircles(a, 0.1);
    EXPECT_EQ(OracleCagedInContact(Square(), Pose2(), robots, 0.01).caged,
              OracleCagedAt(Square(), Pose2(), robots).caged)
        << a;
  }
}

// A random convex object of at least 0.05 m^2 at a random pose, and 6-10
// robots 0.45-0.85 m around it in counter-clockwise order, robot i's
// footprint footprint(i) (which may draw from rng); nullopt for a hull too
// small.
struct RandomRing {
  ObjectModel object;
  Pose2 pose;
  std::vector<Robot> robots;
};

template <typename MakeFootprint>
std::optional<RandomRing> MakeRandomRing(std::mt19937& rng, MakeFootprint footprint) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<Vec2> points;
  for (int k = 0; k < 6; ++k) points.emplace_back(unit(rng) - 0.5, unit(rng) - 0.5);
  const auto hull = ConvexPolygon::Hull(points);
  if (!hull || hull->Area() < 0.05) return std::nullopt;
  RandomRing ring{ObjectModel(Footprint::Polygon(*hull)),
                  Pose2(unit(rng), unit(rng), kPi * (2 * unit(rng) - 1)),
                  {}};
  const int n = 6 + static_cast<int>(unit(rng) * 5);
  for (int i = 0; i < n; ++i) {
    const double angle = 2 * kPi * (i + 0.3 * unit(rng)) / n;
    const double range = 0.45 + 0.4 * unit(rng);
    Robot robot = PointRobot(i, ring.pose.t.x() + range * std::cos(angle),
                             ring.pose.t.y() + range * std::sin(angle));
    robot.pose.theta = 2 * kPi * unit(rng);
    robot.footprint = footprint(i);
    ring.robots.push_back(robot);
  }
  return ring;
}

// Random scenes (as below) with one robot pushed 0.5-5 mm into the object and
// no other within 1 cm of it. Released, that robot clears the object and the
// rest keep their shapes; a cage found is one the true shapes have once the
// object is moved 2 mm clear of the contact; and it is found wherever
// shrinking every robot by 1 cm finds one, and in more scenes.
TEST(OracleProperty, ReleasedContactsAreSoundAndTighterThanAFlatShrink) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double max_depth = 0.006;
  int scenes = 0, caged = 0, flat_caged = 0;
  for (int scene = 0; scene < 400; ++scene) {
    std::optional<RandomRing> ring = MakeRandomRing(rng, [&](int i) {
      return i % 2 ? Footprint::Circle(0.03 + 0.07 * unit(rng))
                   : Footprint::Polygon(Rectangle(0.08, 0.04));
    });
    if (!ring) continue;
    const ObjectModel& object = ring->object;
    const Pose2 pose = ring->pose;
    std::vector<Robot>& robots = ring->robots;
    const int n = static_cast<int>(robots.size());
    const RoundedConvex body = object.At(pose);
    // Robot k moved along the closest points' line to `depth` inside.
    const int k = static_cast<int>(unit(rng) * n);
    const ClosestPoints before = Closest(robots[k].footprint.At(robots[k].pose), body);
    if (before.distance <= 0) continue;
    const double depth = 0.0005 + 0.0045 * unit(rng);
    const Vec2 normal = (before.point_b - before.point_a).normalized();  // robot to object
    robots[k].pose.t += (before.distance + depth) * normal;
    const double distance = Closest(robots[k].footprint.At(robots[k].pose), body).distance;
    bool others_clear = true;
    for (int i = 0; i < n; ++i) {
      if (i != k)
        others_clear &= Closest(robots[i].footprint.At(robots[i].pose), body).distance > 0.01;
    }
    if (!others_clear || distance > -0.0004) continue;
    ++scenes;
    SCOPED_TRACE("scene " + std::to_string(scene) + ", depth " + std::to_string(-distance));
    ASSERT_TRUE(OracleCagedAt(object, pose, robots).object_in_collision);

    const std::vector<Robot> released = ReleaseContacts(object, pose, robots, max_depth);
    EXPECT_GT(Closest(released[k].footprint.At(released[k].pose), body).distance, 0.0);
    for (int i = 0; i < n; ++i) {
      if (i == k) continue;
      EXPECT_EQ(released[i].footprint.kind(), robots[i].footprint.kind());
      EXPECT_EQ(released[i].footprint.radius(), robots[i].footprint.radius());
      if (robots[i].footprint.polygon()) {
        EXPECT_EQ(released[i].footprint.polygon()->Area(), robots[i].footprint.polygon()->Area());
      }
    }
    const OracleSlice slice = OracleCagedInContact(object, pose, robots, max_depth);
    EXPECT_FALSE(slice.object_in_collision);
    caged += slice.caged;
    if (slice.caged) {
      const Pose2 clear(pose.t + (-distance + 0.002) * normal, pose.theta);
      EXPECT_TRUE(OracleCagedAt(object, clear, robots).caged);
    }
    std::vector<Robot> flat = robots;
    for (Robot& r : flat) r.footprint = ShrinkFootprint(r.footprint, 0.01);
    const bool flat_cage = OracleCagedAt(object, pose, flat).caged;
    flat_caged += flat_cage;
    EXPECT_TRUE(!flat_cage || slice.caged);
  }
  std::printf(
      "%d scenes with a contact: %d caged with the contact released, %d with every robot "
      "1 cm smaller\n",
      scenes, caged, flat_caged);
  EXPECT_GT(scenes, 100);
  EXPECT_GT(flat_caged, 20);
  EXPECT_GT(caged, flat_caged);
}

// Random scenes: 6-10 robots of every footprint kind around a random convex
// object. The verdicts do not depend on where the scene is; caged means not in
// collision; caged over an interval means caged in the object's own slice.
TEST(OracleProperty, RandomScenesAreConsistent) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  int caged = 0;
  int free = 0;
  for (int scene = 0; scene < 200; ++scene) {
    const std::optional<RandomRing> ring = MakeRandomRing(rng, [&](int i) {
      if (i % 3 == 1) return Footprint::Circle(0.02 + 0.05 * unit(rng));
      if (i % 3 == 2) return Footprint::Polygon(Rectangle(0.08, 0.04));
      return Footprint::Point();
    });
    if (!ring) continue;
    const ObjectModel& object = ring->object;
    const Pose2& pose = ring->pose;
    const std::vector<Robot>& robots = ring->robots;
    const OracleSlice slice = OracleCagedAt(object, pose, robots);
    (slice.caged ? caged : free) += 1;
    EXPECT_FALSE(slice.caged && slice.object_in_collision) << "scene " << scene;

    std::vector<Robot> moved = robots;
    const Vec2 shift(3.7, -2.1);
    for (Robot& r : moved) r.pose.t += shift;
    const OracleSlice moved_slice = OracleCagedAt(object, Pose2(pose.t + shift, pose.theta), moved);
    EXPECT_EQ(slice.caged, moved_slice.caged) << "scene " << scene;
    EXPECT_EQ(slice.object_in_collision, moved_slice.object_in_collision) << "scene " << scene;

    const RotationInterval turning = RotationInterval::Around(pose.theta, 0.1);
    const bool caged_over = OracleCagedOver(object, pose, robots, turning);
    EXPECT_EQ(caged_over,
              OracleCagedOver(object, Pose2(pose.t + shift, pose.theta), moved, turning))
        << "scene " << scene;
    EXPECT_TRUE(!caged_over || slice.caged) << "scene " << scene;
  }
  // Both verdicts are exercised.
  EXPECT_GT(caged, 30);
  EXPECT_GT(free, 30);
}

}  // namespace
}  // namespace corral
