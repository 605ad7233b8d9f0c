// TeamEstimate samples: an estimator's result reads back exactly, and a
// receiver refuses estimates it cannot trust, naming the field.
#include "corral/net/estimate.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace corral::net {
namespace {

TeamEstimate Estimate() {
  TeamEstimate e;
  e.stamp = Nanoseconds(4'200'000'000);
  for (int id : {2, 3}) {
    NeighbourEstimate n;
    n.estimate.robot.id = id;
    n.estimate.robot.pose = Pose2(0.5 * id, -0.25, 0.1 * id);
    n.estimate.covariance << 1e-4, 2e-5, 0, 2e-5, 3e-4, 1e-6, 0, 1e-6, 5e-3;
    n.estimate.stamp = Nanoseconds(4'100'000'000 + id);
    n.heading_observed = id == 2;
    e.neighbours.push_back(n);
  }
  ObjectEstimate& o = e.object.emplace();
  o.position = Vec2(0.7, 0.1);
  o.theta = -0.3;
  o.stamp = Nanoseconds(4'200'000'000);
  o.theta_stamp = Nanoseconds(4'000'000'000);
  e.object_fresh = true;
  e.object_covariance = Eigen::Vector3d(1e-6, 2e-6, 3e-5).asDiagonal();
  return e;
}

TEST(Estimate, AnEstimatorResultReadsBackExactly) {
  const TeamEstimate e = Estimate();
  EstimateMessage m;
  m.Assign(1, 9, e);
  std::string error;
  const std::optional<EstimateView> v = ReadEstimate(m.sample(), {1, 2, 3}, &error);
  ASSERT_TRUE(v) << error;
  EXPECT_EQ(v->robot, 1);
  EXPECT_EQ(v->stamp, e.stamp);
  EXPECT_EQ(v->seq, 9u);
  ASSERT_EQ(v->neighbours.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    const NeighbourEstimate& n = e.neighbours[i];
    EXPECT_EQ(v->neighbours[i].robot, n.estimate.robot.id);
    EXPECT_EQ(v->neighbours[i].estimate.pose.t, n.estimate.robot.pose.t);
    EXPECT_EQ(v->neighbours[i].estimate.pose.theta, n.estimate.robot.pose.theta);
    EXPECT_EQ(v->neighbours[i].estimate.covariance, n.estimate.covariance);
    EXPECT_EQ(v->neighbours[i].stamp, n.estimate.stamp);
    EXPECT_EQ(v->neighbours[i].heading_observed, n.heading_observed);
  }
  ASSERT_TRUE(v->object);
  EXPECT_EQ(v->object->pose.t, e.object->position);
  EXPECT_EQ(v->object->pose.theta, e.object->theta);
  EXPECT_EQ(v->object->covariance, e.object_covariance);
  EXPECT_EQ(v->object_stamp, e.object->stamp);
  EXPECT_EQ(v->object_theta_stamp, e.object->theta_stamp);
  EXPECT_TRUE(v->object_fresh);

  TeamEstimate empty;
  m.Assign(2, 0, empty);
  const std::optional<EstimateView> none = ReadEstimate(m.sample(), {}, &error);
  ASSERT_TRUE(none) << error;
  EXPECT_TRUE(none->neighbours.empty());
  EXPECT_FALSE(none->object);
}

TEST(Estimate, UntrustworthyEstimatesAreRefusedWithTheField) {
  std::string error;
  auto refused = [&](const TeamEstimate& e, int robot, const std::vector<int>& team,
                     const std::string& field) {
    EstimateMessage m;
    m.Assign(robot, 0, e);
    EXPECT_FALSE(ReadEstimate(m.sample(), team, &error)) << field;
    EXPECT_NE(error.find(field), std::string::npos) << error;
  };
  const TeamEstimate good = Estimate();
  refused(good, 4, {1, 2, 3}, "robot_id: not in the team");
  refused(good, 1, {1, 2}, "robot 3 not in the team");
  refused(good, 2, {1, 2, 3}, "robot 2 is the publisher");
  TeamEstimate e = good;
  e.neighbours[0].estimate.robot.pose.theta = std::nan("");
  refused(e, 1, {1, 2, 3}, "robot 2: pose not finite");
  e = good;
  e.neighbours[1].estimate.covariance(0, 1) = 1e-3;
  refused(e, 1, {1, 2, 3}, "robot 3: covariance asymmetric");
  e = good;
  e.object_covariance(2, 2) = -1e-6;
  refused(e, 1, {1, 2, 3}, "object: covariance: negative variance");
  e = good;
  e.object_covariance(0, 0) = std::numeric_limits<double>::infinity();
  refused(e, 1, {1, 2, 3}, "object: covariance not finite");

  EstimateMessage m;
  m.Assign(1, 0, good);
  corral_TeamEstimate s = m.sample();
  s.header.robot_id = 2;
  EXPECT_FALSE(ReadEstimate(s, {}, &error));
  EXPECT_NE(error.find("differs"), std::string::npos) << error;
}

}  // namespace
}  // namespace corral::net
