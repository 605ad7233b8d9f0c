// Known answers from the paper's figures: Figure 3 (four robots cage a
// five-sided object) and Figure 4 (non-essential robots R3 and R5).
#include <gtest/gtest.h>

#include <numbers>

#include "corral/control/closure.h"
#include "corral/control/oracle.h"

namespace corral {
namespace {

// A regular pentagon of circumradius 0.3 m: D_0 is a decagon whose edges lie
// 0.3 (1 + cos 36 deg) = 0.543 m from its centre.
ObjectModel Pentagon() {
  return ObjectModel(Footprint::Polygon(ConvexPolygon::Regular(5, 0.3, std::numbers::pi / 2)));
}

Robot PointAt(int id, double angle_deg, double radius) {
  const double a = angle_deg * std::numbers::pi / 180.0;
  return {id, Pose2(radius * std::cos(a), radius * std::sin(a), 0.0), Footprint::Point()};
}

TEST(PaperFigures, DifferenceBodyOfThePentagon) {
  const ObjectModel o = Pentagon();
  EXPECT_EQ(o.DifferenceCore()->size(), 10);
  for (double h : o.Offsets()) EXPECT_NEAR(h, 0.3 * (1.0 + std::cos(std::numbers::pi / 5)), 1e-12);
}

// Figure 3: four robots 0.36 m from the centre, consecutive ones 0.509 m apart
// (inside the 0.543 m of D): every C_obj_i overlaps its neighbours and C_cls
// holds the object.
TEST(PaperFigures, Figure3FourRobotsCageThePentagon) {
  const ObjectModel o = Pentagon();
  const std::vector<Robot> robots{PointAt(1, 0, 0.36), PointAt(2, 90, 0.36), PointAt(3, 180, 0.36),
                                  PointAt(4, 270, 0.36)};
  const TeamClosure t = TestTeam(o, Pose2(), robots, RotationInterval::Fixed(0.0));
  EXPECT_TRUE(t.caged);
  for (const auto& r : t.robots) {
    EXPECT_LT(r.closure.margin(), -0.02);
    EXPECT_GT(r.closure.margin(), -0.05);
  }
  EXPECT_TRUE(OracleCagedAt(o, Pose2(), robots).caged);
  // Pulled out to 0.40 m (0.566 m apart) the gaps open: both agree.
  std::vector<Robot> wide{PointAt(1, 0, 0.40), PointAt(2, 90, 0.40), PointAt(3, 180, 0.40),
                          PointAt(4, 270, 0.40)};
  EXPECT_FALSE(TestTeam(o, Pose2(), wide, RotationInterval::Fixed(0.0)).caged);
  EXPECT_FALSE(OracleCagedAt(o, Pose2(), wide).caged);
}

// Figure 4: R3 and R5 stand behind the ring, each overlapping only one
// neighbour's C_obj. They are non-essential: without them the object is still
// caged. With them the decentralized test refuses (R3 and R4 do not overlap),
// which is Assumption A4 at work: the test is sufficient, not necessary.
TEST(PaperFigures, Figure4NonEssentialRobots) {
  const ObjectModel o = Pentagon();
  const std::vector<Robot> six{PointAt(1, 0, 0.36),   PointAt(2, 90, 0.36),  PointAt(3, 110, 0.70),
                               PointAt(4, 180, 0.36), PointAt(5, 250, 0.70), PointAt(6, 270, 0.36)};
  const RotationInterval fixed = RotationInterval::Fixed(0.0);
  EXPECT_TRUE(OracleCagedAt(o, Pose2(), six).caged);
  const TeamClosure with = TestTeam(o, Pose2(), six, fixed);
  EXPECT_FALSE(with.caged);
  for (const auto& r : with.robots) {
    const int id = six[r.index].id;
    if (id == 3) {
      EXPECT_TRUE(r.closure.left.satisfied());    // with R2
      EXPECT_FALSE(r.closure.right.satisfied());  // with R4
    }
    if (id == 1 || id == 2) {
      EXPECT_TRUE(r.closure.satisfied());
    }
  }
  const std::vector<Robot> four{six[0], six[1], six[3], six[5]};
  EXPECT_TRUE(OracleCagedAt(o, Pose2(), four).caged);
  EXPECT_TRUE(TestTeam(o, Pose2(), four, fixed).caged);
}

}  // namespace
}  // namespace corral
