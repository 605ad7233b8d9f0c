// WorldTruth samples: the world's state reads back, and a receiver refuses
// truth it cannot trust.
#include "corral/net/world_truth.h"

#include <gtest/gtest.h>

#include <cmath>

namespace corral::net {
namespace {

TEST(WorldTruth, TheWorldReadsBack) {
  TruthMessage m;
  m.Assign(Nanoseconds(2'500'000'000), 25, Pose2(0.5, -0.25, 0.1),
           {{1, Pose2(1, 2, 3)}, {3, Pose2(-1, 0, -2)}}, true);
  std::string error;
  const std::optional<TruthView> v = ReadTruth(m.sample(), {1, 2, 3}, &error);
  ASSERT_TRUE(v) << error;
  EXPECT_EQ(v->stamp, Nanoseconds(2'500'000'000));
  EXPECT_EQ(v->seq, 25u);
  EXPECT_EQ(v->object.t, Vec2(0.5, -0.25));
  EXPECT_EQ(v->object.theta, 0.1);
  ASSERT_EQ(v->robots.size(), 2u);
  EXPECT_EQ(v->robots.at(3).t, Vec2(-1, 0));
  EXPECT_EQ(v->robots.at(3).theta, -2);
  EXPECT_TRUE(v->done);
}

TEST(WorldTruth, UntrustworthyTruthIsRefusedWithTheField) {
  std::string error;
  auto refused = [&](const corral_WorldTruth& t, const std::string& field) {
    EXPECT_FALSE(ReadTruth(t, {1, 2}, &error));
    EXPECT_NE(error.find(field), std::string::npos) << error;
  };
  TruthMessage m;
  m.Assign(Nanoseconds(1), 0, Pose2(), {{1, Pose2()}, {2, Pose2()}}, false);
  corral_WorldTruth t = m.sample();
  t.header.robot_id = 1;
  refused(t, "header.robot_id");
  t = m.sample();
  t.object.theta = std::nan("");
  refused(t, "object: pose not finite");

  TruthMessage unknown;
  unknown.Assign(Nanoseconds(1), 0, Pose2(), {{1, Pose2()}, {7, Pose2()}}, false);
  refused(unknown.sample(), "robot 7: not in the team");
  TruthMessage twice;
  twice.Assign(Nanoseconds(1), 0, Pose2(), {{2, Pose2()}, {2, Pose2(1, 0, 0)}}, false);
  refused(twice.sample(), "robot 2: listed twice");
  TruthMessage infinite;
  infinite.Assign(Nanoseconds(1), 0, Pose2(), {{1, Pose2(INFINITY, 0, 0)}}, false);
  refused(infinite.sample(), "robot 1: pose not finite");
}

}  // namespace
}  // namespace corral::net
