// RobotStatus and VelocityCommand samples: what a controller output becomes,
// read back, and the statuses a receiver refuses.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "corral/net/status.h"

namespace corral::net {
namespace {

ControllerOutput Output() {
  ControllerOutput u;
  u.mode = Mode::kMaintainClosure;
  u.u = Vec2(0.1, -0.05);
  u.left_id = 3;
  u.right_id = 2;
  u.closure.left.value = -0.04;
  u.closure.right.value = -0.01;  // the larger: active
  u.closure.right.constraint = 5;
  u.closure_achieved = true;
  return u;
}

TEST(Status, AControllerOutputReadsBack) {
  const ControllerOutput u = Output();
  StatusMessage m;
  m.Assign(1, Nanoseconds(123), 7, &u, true);
  std::string error;
  const std::optional<StatusView> v = ReadStatus(m.sample(), {1, 2, 3}, &error);
  ASSERT_TRUE(v) << error;
  EXPECT_EQ(v->robot, 1);
  EXPECT_EQ(v->stamp, Nanoseconds(123));
  EXPECT_EQ(v->seq, 7u);
  EXPECT_STREQ(v->mode, "MaintainClosure");
  ASSERT_EQ(v->margins.size(), 2u);
  EXPECT_EQ(v->margins[0], (std::pair<int, double>{3, -0.04}));
  EXPECT_EQ(v->margins[1], (std::pair<int, double>{2, -0.01}));
  EXPECT_EQ(v->active_constraint, 5);
  EXPECT_TRUE(v->closure_satisfied);
  EXPECT_EQ(v->blocked_by, -1);
  EXPECT_TRUE(v->goal_known);
  ControllerOutput held = u;
  held.blocked_by = 3;
  held.u = Vec2::Zero();
  m.Assign(1, Nanoseconds(124), 8, &held, false);
  const std::optional<StatusView> h = ReadStatus(m.sample(), {1, 2, 3}, &error);
  ASSERT_TRUE(h) << error;
  EXPECT_EQ(h->blocked_by, 3);
  EXPECT_FALSE(h->goal_known);  // holds closure: no goal to carry to

  const corral_VelocityCommand c = MakeCommand(1, Nanoseconds(123), 7, &u);
  EXPECT_EQ(c.robot_id, 1u);
  EXPECT_DOUBLE_EQ(c.vx, 0.1);
  EXPECT_DOUBLE_EQ(c.vy, -0.05);
  EXPECT_EQ(MakeCommand(1, Nanoseconds(0), 0, nullptr).vx, 0.0);
  EXPECT_EQ(v->controller_mode, Mode::kMaintainClosure);

  const std::optional<CommandView> read = ReadCommand(c, {1, 2, 3}, &error);
  ASSERT_TRUE(read) << error;
  EXPECT_EQ(read->robot, 1);
  EXPECT_EQ(read->stamp, Nanoseconds(123));
  EXPECT_EQ(read->seq, 7u);
  EXPECT_EQ(read->u, Vec2(0.1, -0.05));
  EXPECT_EQ(read->omega, 0.0);
}

TEST(Status, MalformedCommandsAreRefusedWithTheField) {
  const ControllerOutput u = Output();
  std::string error;
  corral_VelocityCommand c = MakeCommand(1, Nanoseconds(1), 0, &u);
  EXPECT_FALSE(ReadCommand(c, {2, 3}, &error));
  EXPECT_NE(error.find("robot_id: not in the team"), std::string::npos) << error;
  c.header.robot_id = 2;
  EXPECT_FALSE(ReadCommand(c, {1, 2}, &error));
  EXPECT_NE(error.find("differs"), std::string::npos) << error;
  for (int k = 0; k < 3; ++k) {
    c = MakeCommand(1, Nanoseconds(1), 0, &u);
    (k == 0 ? c.vx : k == 1 ? c.vy : c.omega) = std::numeric_limits<double>::infinity();
    EXPECT_FALSE(ReadCommand(c, {1}, &error)) << k;
    EXPECT_NE(error.find("not finite"), std::string::npos) << error;
  }
}

TEST(Status, WithoutAnOutputTheRobotIsStopped) {
  StatusMessage m;
  m.Assign(2, Nanoseconds(5), 0, nullptr, false);
  std::string error;
  const std::optional<StatusView> v = ReadStatus(m.sample(), {}, &error);  // any id
  ASSERT_TRUE(v) << error;
  EXPECT_STREQ(v->mode, "Stopped");
  EXPECT_FALSE(v->controller_mode);
  EXPECT_TRUE(v->margins.empty());
  EXPECT_FALSE(v->closure_satisfied);
  EXPECT_EQ(v->blocked_by, -1);
}

TEST(Status, MalformedStatusesAreRefusedWithTheField) {
  const ControllerOutput u = Output();
  std::string error;
  auto refused = [&](const corral_RobotStatus& s, const std::vector<int>& team,
                     const std::string& field) {
    EXPECT_FALSE(ReadStatus(s, team, &error));
    EXPECT_NE(error.find(field), std::string::npos) << error;
  };
  StatusMessage m;
  m.Assign(1, Nanoseconds(1), 0, &u, true);
  corral_RobotStatus s = m.sample();
  refused(s, {1, 2}, "margins: robot 3");  // a neighbour outside the team
  s.header.robot_id = 2;
  refused(s, {1, 2, 3}, "robot_id");
  s = m.sample();
  refused(s, {2, 3}, "robot_id: not in the team");
  s.mode = static_cast<corral_ControlMode>(9);
  refused(s, {1, 2, 3}, "mode");
  s = m.sample();
  s.margins._length = 3;
  refused(s, {1, 2, 3}, "margins: malformed");
  corral_NeighbourMargin bad[2] = {{2, std::nan("")}, {3, 0.0}};
  s = m.sample();
  s.margins._buffer = bad;
  refused(s, {1, 2, 3}, "not finite");
  for (int32_t obstacle : {4, -2}) {
    s = m.sample();
    s.blocked_by = obstacle;
    refused(s, {1, 2, 3}, "blocked_by: robot " + std::to_string(obstacle));
  }
}

}  // namespace
}  // namespace corral::net
