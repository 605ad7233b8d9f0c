// Tests of the switched controller: Propositions 4 and 5 numerically over many
// seeds (holonomic robots, noise-free), the mode switching of Figure 8, the
// age-widened interval, the stop before an obstacle and the unicycle tracker.
#include "corral/control/controller.h"

#include <gtest/gtest.h>

#include "test_util.h"

namespace corral {
namespace {

ConvexPolygon Box(double hx, double hy) {
  return *ConvexPolygon::Create({{-hx, -hy}, {hx, -hy}, {hx, hy}, {-hx, hy}}, nullptr);
}

// Inputs for every robot from the shared truth (noise-free), the object at the
// robots' centroid (a caged object travels with the group), fresh estimates.
std::vector<ControllerInput> TruthInputs(const std::vector<Robot>& robots, double theta,
                                         const Vec2& goal, Nanoseconds now) {
  Vec2 centroid = Vec2::Zero();
  for (const Robot& r : robots) centroid += r.pose.t / static_cast<double>(robots.size());
  std::vector<ControllerInput> inputs;
  for (size_t i = 0; i < robots.size(); ++i) {
    ControllerInput in;
    in.now = now;
    in.self.robot = robots[i];
    for (size_t k = 0; k < robots.size(); ++k) {
      if (k != i) in.others.push_back({robots[k], Eigen::Matrix3d::Zero(), now});
    }
    in.object.position = centroid;
    in.object.theta = theta;
    in.object.stamp = now;
    in.object.theta_stamp = now;
    in.goal = goal;
    inputs.push_back(in);
  }
  return inputs;
}

// A caged random start: robots on a ring around a random convex object.
struct Start {
  ObjectModel object;
  std::vector<Robot> robots;
  double theta;
};

std::optional<Start> CagedStart(std::mt19937& rng, bool polygons) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const ConvexPolygon body = testing::RandomConvexPolygon(rng, 3 + static_cast<int>(6 * u(rng)));
  ObjectModel object(Footprint::Polygon(body));
  const int n = 4 + static_cast<int>(4 * u(rng));
  const double theta = 0.5 * (u(rng) - 0.5);
  std::vector<Robot> robots;
  const double reach = body.MaxRadius();
  for (int i = 0; i < n; ++i) {
    const double a = 2 * std::numbers::pi * (i + 0.2 * (u(rng) - 0.5)) / n;
    const Footprint f = polygons ? Footprint::Polygon(Box(0.06, 0.04)) : Footprint::Point();
    const double r = reach * (1.05 + 0.15 * u(rng)) + (polygons ? 0.07 : 0.0);
    robots.push_back({i + 1, Pose2(r * std::cos(a), r * std::sin(a), a), f});
  }
  if (!TestTeam(object, Pose2(0, 0, theta), robots, RotationInterval::Around(theta, 0.05)).caged) {
    return std::nullopt;
  }
  return Start{object, robots, theta};
}

ControllerOptions PropositionOptions() {
  ControllerOptions o;
  o.max_speed = 10.0;  // no saturation: the propositions are about eqs. (5), (6)
  o.k_sigma = 0.0;
  o.omega_max = 0.5;  // J_i over theta -+ 0.025 rad
  o.control_period = 0.05;
  return o;
}

// Proposition 4: once closure is achieved, eq. (5) keeps every constraint
// negative; Proposition 5: the group velocity is k2 u_T exactly.
void RunPropositions(bool polygons, int seeds) {
  std::mt19937 rng(polygons ? 41 : 40);
  int runs = 0;
  int maintain_steps = 0;
  int group_checks = 0;
  while (runs < seeds) {
    const auto start = CagedStart(rng, polygons);
    if (!start) continue;
    ++runs;
    const ControllerOptions options = PropositionOptions();
    std::vector<ClosureController> controllers(start->robots.size(),
                                               ClosureController(start->object, options));
    std::vector<Robot> robots = start->robots;
    const Vec2 goal(2.0, 1.0);
    const double dt = 0.01;
    for (int step = 0; step < 400; ++step) {
      const auto inputs = TruthInputs(robots, start->theta, goal, FromSeconds(step * dt));
      Vec2 sum = Vec2::Zero();
      bool all_closed = true;
      std::vector<Vec2> u(robots.size());
      for (size_t i = 0; i < robots.size(); ++i) {
        const ControllerOutput out = controllers[i].Step(inputs[i]);
        ASSERT_TRUE(out.closure.satisfied())
            << "Prop. 4: closure lost, run " << runs << " step " << step << " robot " << i
            << " margin " << out.closure.margin();
        all_closed = all_closed && out.mode != Mode::kEnclose;
        maintain_steps += out.mode == Mode::kMaintainClosure;
        u[i] = out.u;
        sum += out.u / static_cast<double>(robots.size());
      }
      if (all_closed) {
        // Prop. 5: the constraint terms cancel in pairs (Lemma 2).
        const Vec2 u_T = inputs[0].object.position == goal
                             ? Vec2::Zero()
                             : GoalVelocity(inputs[0].object.position, goal, options);
        const Vec2 v_T = Vec2(-u_T.y(), u_T.x()).normalized();
        EXPECT_NEAR(v_T.dot(sum), 0.0, 1e-9) << "Prop. 5 (b), step " << step;
        EXPECT_NEAR(u_T.dot(sum), options.k2 * u_T.squaredNorm(), 1e-9) << "Prop. 5 (a)";
        ++group_checks;
      }
      for (size_t i = 0; i < robots.size(); ++i) robots[i].pose.t += dt * u[i];
    }
  }
  EXPECT_GT(maintain_steps, 100) << "the runs never exercised MaintainClosure";
  EXPECT_GT(group_checks, seeds * 200) << "Prop. 5 was checked too rarely";
  std::printf("%d runs: %d robot-steps in MaintainClosure, %d group-velocity checks\n", runs,
              maintain_steps, group_checks);
}

TEST(Controller, PropositionsFourAndFivePointRobots) { RunPropositions(false, 25); }

TEST(Controller, PropositionsFourAndFivePolygonalRobots) { RunPropositions(true, 10); }

TEST(Controller, ModesFollowFigure8) {
  const ObjectModel square(Footprint::Polygon(Box(0.5, 0.5)));
  ControllerOptions options;
  ClosureController c(square, options);
  // Four robots whose neighbours are 0.8 (1, 1) apart: g = -0.2 <= delta2
  // (too close, jamming): closure achieved, MaintainClosure pushes apart.
  std::vector<Robot> robots;
  for (int i = 0; i < 4; ++i) {
    const double a = std::numbers::pi / 2 * i;
    robots.push_back({i + 1, Pose2(0.8 * std::cos(a), 0.8 * std::sin(a), 0), Footprint::Point()});
  }
  auto inputs = TruthInputs(robots, 0.0, Vec2(3, 0), Nanoseconds(0));
  ControllerOutput out = c.Step(inputs[0]);
  EXPECT_TRUE(out.closure_achieved);
  EXPECT_EQ(out.mode, Mode::kMaintainClosure);
  EXPECT_EQ(out.a, -1);
  EXPECT_EQ(out.b, -1);
  EXPECT_EQ(out.left_id, 4);
  EXPECT_EQ(out.right_id, 2);
  // In the safe band (-0.08 < g < -0.02): GoToGoal, u = k2 u_T.
  for (int i = 0; i < 4; ++i) {
    const double a = std::numbers::pi / 2 * i;
    robots[i].pose.t = 0.95 * Vec2(std::cos(a), std::sin(a));
  }
  inputs = TruthInputs(robots, 0.0, Vec2(3, 0), Nanoseconds(0));
  out = c.Step(inputs[0]);
  EXPECT_EQ(out.mode, Mode::kGoToGoal);
  EXPECT_TRUE(out.u.isApprox(options.k2 * out.u_T));
  // Spread out of closure: back to Enclose.
  for (int i = 0; i < 4; ++i) robots[i].pose.t *= 1.3;
  inputs = TruthInputs(robots, 0.0, Vec2(3, 0), Nanoseconds(0));
  out = c.Step(inputs[0]);
  EXPECT_EQ(out.mode, Mode::kEnclose);
  EXPECT_FALSE(out.closure.satisfied());
  EXPECT_EQ(out.a, 1);
}

// Robot 1's own pairs closed, robot 3's across the square open: robot 1 keeps
// its mode (its constraints steer it), but claims no closure until that gap
// closes too.
TEST(Controller, TheClaimNeedsEveryPairOfTheEstimatedRing) {
  const ObjectModel square(Footprint::Polygon(Box(0.5, 0.5)));
  ClosureController c(square, ControllerOptions());
  // Point robots' grown squares overlap iff they are less than 1 m apart in
  // x and in y (corner to corner along the diagonal).
  std::vector<Robot> robots = {{1, Pose2(0.9, 0.0, 0), Footprint::Point()},
                               {2, Pose2(0.0, 0.9, 0), Footprint::Point()},
                               {3, Pose2(-0.9, 0.0, 0), Footprint::Point()},
                               {4, Pose2(0.0, -0.9, 0), Footprint::Point()}};
  ControllerOutput out = c.Step(TruthInputs(robots, 0.0, Vec2(3, 0), Nanoseconds(0))[0]);
  ASSERT_TRUE(out.closure_achieved);
  robots[2].pose.t = Vec2(-1.2, 0.0);  // 1.2 m from 2 and 4 in x: two gaps
  std::vector<ControllerInput> inputs = TruthInputs(robots, 0.0, Vec2(3, 0), Nanoseconds(0));
  inputs[0].object.position = Vec2::Zero();
  out = c.Step(inputs[0]);
  EXPECT_TRUE(out.closure.satisfied());
  EXPECT_NE(out.mode, Mode::kEnclose);
  EXPECT_FALSE(out.closure_achieved);
  robots[2].pose.t = Vec2(-0.9, 0.0);
  inputs = TruthInputs(robots, 0.0, Vec2(3, 0), Nanoseconds(0));
  inputs[0].object.position = Vec2::Zero();
  EXPECT_TRUE(c.Step(inputs[0]).closure_achieved);
}

// A ring of four point robots around the unit square, neighbours 0.97 m apart
// in x and y: every pair closed by 3 cm.
std::vector<Robot> SquareRing() {
  return {{1, Pose2(0.97, 0.0, 0), Footprint::Point()},
          {2, Pose2(0.0, 0.97, 0), Footprint::Point()},
          {3, Pose2(-0.97, 0.0, 0), Footprint::Point()},
          {4, Pose2(0.0, -0.97, 0), Footprint::Point()}};
}

// Robot 1's view with robot `id` known to sigma [m] per axis.
ControllerInput WithSigma(const std::vector<Robot>& robots, int id, double sigma) {
  ControllerInput in = TruthInputs(robots, 0.0, Vec2(3, 0), Nanoseconds(0))[0];
  in.object.position = Vec2::Zero();
  for (RobotEstimate& o : in.others) {
    if (o.robot.id == id)
      o.covariance.topLeftCorner<2, 2>() = sigma * sigma * Eigen::Matrix2d::Identity();
  }
  return in;
}

// Closed by 3 cm: a neighbour known to 2 cm still holds (one sigma), one known
// to 4 cm does not: robot 1 claims nothing, but its modes and motion follow g
// itself, so it squeezes no harder. The same uncertainty on a robot across
// the square leaves robot 1's own pairs alone but withholds the claim.
TEST(Controller, UncertainNeighboursOnlyUnderClaim) {
  const ObjectModel square(Footprint::Polygon(Box(0.5, 0.5)));
  ControllerOptions options;
  ASSERT_EQ(options.neighbour_k_sigma, 1.0);
  options.omega_max = 0.0;  // one slice: g is the Euclidean signed distance
  const std::vector<Robot> robots = SquareRing();
  {
    ClosureController c(square, options);
    const ControllerOutput out = c.Step(WithSigma(robots, 2, 0.0));
    EXPECT_TRUE(out.closure_achieved);
    EXPECT_NEAR(out.closure.right.value, -0.03, 1e-9);
    EXPECT_NEAR(out.vouched.right.value, -0.03, 1e-9);
  }
  {
    ClosureController c(square, options);
    const ControllerOutput out = c.Step(WithSigma(robots, 2, 0.02));
    EXPECT_TRUE(out.closure_achieved);
    EXPECT_NEAR(out.closure.right.value, -0.03, 1e-9);  // the motion's g: unchanged
    EXPECT_NEAR(out.vouched.right.value, -0.03 + 0.02, 1e-9);
  }
  {
    ClosureController c(square, options);
    const ControllerOutput out = c.Step(WithSigma(robots, 2, 0.04));
    EXPECT_FALSE(out.closure_achieved);
    EXPECT_NE(out.mode, Mode::kEnclose);  // the modes follow g itself
    EXPECT_EQ(out.a, 0);                  // in the safe band: no harder squeeze
    EXPECT_FALSE(out.vouched.satisfied());
  }
  {
    ClosureController c(square, options);
    const ControllerOutput out = c.Step(WithSigma(robots, 3, 0.04));
    EXPECT_TRUE(out.vouched.satisfied());
    EXPECT_FALSE(out.closure_achieved);
  }
  options.neighbour_k_sigma = 0.0;  // the estimates taken as exact: claimed
  ClosureController c(square, options);
  EXPECT_TRUE(c.Step(WithSigma(robots, 2, 0.04)).closure_achieved);
}

// A neighbour not observed for longer than max_neighbour_age holds no
// constraint, however well it was placed.
TEST(Controller, AStaleNeighbourHoldsNoConstraint) {
  const ObjectModel square(Footprint::Polygon(Box(0.5, 0.5)));
  ControllerOptions options;
  options.omega_max = 0.0;
  options.max_neighbour_age = 0.5;
  const std::vector<Robot> robots = SquareRing();
  for (const int id : {2, 3}) {
    SCOPED_TRACE("stale robot " + std::to_string(id));
    ClosureController c(square, options);
    ControllerInput in = WithSigma(robots, id, 0.0);
    in.now = FromSeconds(10.0);
    in.self.stamp = in.now;
    in.object.stamp = in.object.theta_stamp = in.now;
    for (RobotEstimate& o : in.others)
      o.stamp = in.now - (o.robot.id == id ? FromSeconds(0.6) : Nanoseconds(0));
    EXPECT_FALSE(c.Step(in).closure_achieved);
    for (RobotEstimate& o : in.others) o.stamp = in.now - FromSeconds(0.4);
    EXPECT_TRUE(c.Step(in).closure_achieved);
  }
}

// A teammate whose own test failed (its status says Enclose) voids the claim,
// whether it is a neighbour or across the ring, and changes no motion; one
// not among the robots it estimates changes nothing.
TEST(Controller, ATeammateInEncloseVoidsTheClaim) {
  const ObjectModel square(Footprint::Polygon(Box(0.5, 0.5)));
  ControllerOptions options;
  options.omega_max = 0.0;
  const ControllerInput in = WithSigma(SquareRing(), 2, 0.0);
  const ControllerOutput free = ClosureController(square, options).Step(in);
  ASSERT_TRUE(free.closure_achieved);
  for (const std::vector<int>& enclosing :
       {std::vector<int>{2}, std::vector<int>{3}, std::vector<int>{9, 4}}) {
    SCOPED_TRACE("enclosing " + std::to_string(enclosing.front()));
    ControllerInput told = in;
    told.enclosing = enclosing;
    const ControllerOutput out = ClosureController(square, options).Step(told);
    EXPECT_FALSE(out.closure_achieved);
    EXPECT_EQ(out.mode, free.mode);
    EXPECT_EQ(out.u, free.u);
  }
  ControllerInput stranger = in;
  stranger.enclosing = {9};
  EXPECT_TRUE(ClosureController(square, options).Step(stranger).closure_achieved);
}

// sigma_g against an independent oracle: the spread of g over sampled
// neighbour positions (small errors, where g is linear), for point and
// polygonal robots and random covariances.
TEST(Controller, PairConstraintSigmaMatchesSampledSpread) {
  std::mt19937 rng(7);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const ObjectModel object(Footprint::Polygon(testing::RandomConvexPolygon(rng, 5)));
  for (int trial = 0; trial < 20; ++trial) {
    const Footprint f = trial % 2 ? Footprint::Polygon(Box(0.06, 0.04)) : Footprint::Circle(0.05);
    const double a = 2 * std::numbers::pi * u(rng);
    const double r = object.shape().Reach() + 0.1;
    const RobotEstimate self{{1, Pose2(r, 0.0, 0.0), f}, Eigen::Matrix3d::Zero(), Nanoseconds(0)};
    RobotEstimate other{{2, Pose2(r * std::cos(a), r * std::sin(a), u(rng)), f},
                        Eigen::Matrix3d::Zero(),
                        Nanoseconds(0)};
    Eigen::Matrix2d l;
    l << 1e-3 * (0.2 + u(rng)), 0.0, 1e-3 * (u(rng) - 0.5), 1e-3 * (0.2 + u(rng));
    other.covariance.topLeftCorner<2, 2>() = l * l.transpose();
    const RotationInterval interval = RotationInterval::Fixed(0.1);
    const PairConstraint g =
        RobotPairConstraint(object, self.robot.footprint.At(self.robot.pose),
                            other.robot.footprint.At(other.robot.pose), interval);
    std::vector<double> samples;
    for (int k = 0; k < 400; ++k) {
      Pose2 p = other.robot.pose;
      p.t += l * Vec2(gauss(rng), gauss(rng));
      samples.push_back(RobotPairConstraint(object, self.robot.footprint.At(self.robot.pose),
                                            other.robot.footprint.At(p), interval)
                            .value);
    }
    double mean = 0.0, var = 0.0;
    for (double s : samples) mean += s / samples.size();
    for (double s : samples) var += (s - mean) * (s - mean) / (samples.size() - 1);
    const double sigma = PairConstraintSigma(self, other, g.d_value_d_qi);
    EXPECT_NEAR(sigma, std::sqrt(var), 0.15 * sigma + 2e-5) << "trial " << trial;
  }
}

TEST(Controller, IntervalWidensWithTheEstimateAge) {
  ControllerOptions o;
  o.k_sigma = 2.0;
  o.omega_max = 0.5;
  o.control_period = 0.1;
  ObjectEstimate e;
  e.theta = 0.3;
  e.sigma_theta = 0.01;
  e.theta_stamp = FromSeconds(1.0);
  const RotationInterval fresh = OrientationInterval(e, FromSeconds(1.0), o);
  EXPECT_NEAR(fresh.Width(), 2 * (0.02 + 0.1 * 0.5), 1e-12);
  const RotationInterval stale = OrientationInterval(e, FromSeconds(2.0), o);
  EXPECT_NEAR(stale.Width(), 2 * (0.02 + 1.1 * 0.5), 1e-12);
  EXPECT_NEAR(0.5 * (stale.theta_min + stale.theta_max), 0.3, 1e-12);
}

TEST(Controller, GoalVelocityHasAUniqueZeroAtTheGoal) {
  ControllerOptions o;
  const Vec2 goal(1, 2);
  EXPECT_EQ(GoalVelocity(goal, goal, o), Vec2::Zero());
  EXPECT_NEAR(GoalVelocity(Vec2(5, 2), goal, o).norm(), o.goal_speed, 1e-12);
  EXPECT_TRUE(GoalVelocity(Vec2(5, 2), goal, o).normalized().isApprox(Vec2(-1, 0)));
  EXPECT_LT(GoalVelocity(Vec2(1.1, 2), goal, o).norm(), o.goal_speed);
}

// Circles, where the swept distance has a closed form: d(s) = |p + s a - q|
// - r_b - r_o is convex in s, so the body approaches the obstacle on
// (0, s*] with s* = (q - p).a, and is blocked iff s* > 0 and
// d(min(s*, L)) < margin. Cases within the sampling's resolution of the
// decision are left out.
TEST(Controller, ObstacleAheadMatchesTheSweptDistanceOfCircles) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  ControllerOptions o;
  const double step = 0.5 * o.obstacle_clearance;
  int blocked = 0, clear = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    const double rb = 0.05 + 0.3 * u(rng), ro = 0.05 + 0.1 * u(rng);
    const Vec2 p(u(rng) - 0.5, u(rng) - 0.5), q(2 * u(rng) - 1, 2 * u(rng) - 1);
    const double heading = 2 * std::numbers::pi * u(rng), speed = 0.05 + 0.25 * u(rng);
    const Vec2 a(std::cos(heading), std::sin(heading));
    const double sigma = u(rng) < 0.5 ? 0.0 : 0.05 * u(rng);
    RobotEstimate obstacle{{7, Pose2(q, 0.0), Footprint::Circle(ro)}, Eigen::Matrix3d::Zero(), {}};
    obstacle.covariance(0, 0) = obstacle.covariance(1, 1) = sigma * sigma;
    const double margin = o.obstacle_clearance + o.k_sigma * std::sqrt(2.0) * sigma;
    const double length = speed * o.obstacle_horizon;
    const double s_star = (q - p).dot(a);
    const double d_min = (p + std::clamp(s_star, 0.0, length) * a - q).norm() - rb - ro;
    if (std::abs(d_min - margin) < step || (s_star > 0.0 && s_star < step)) continue;
    const bool expected = s_star > 0.0 && d_min < margin;
    const int got =
        ObstacleAhead({{Footprint::Circle(rb), Pose2(p, heading)}}, speed * a, {obstacle}, o);
    EXPECT_EQ(got, expected ? 7 : -1) << "trial " << trial << " s* " << s_star << " d " << d_min;
    (expected ? blocked : clear) += 1;
  }
  EXPECT_GT(blocked, 200);
  EXPECT_GT(clear, 200);
}

// The carrying team of ModesFollowFigure8 (GoToGoal toward +x): robot 1
// leads at (0.95, 0); a lost robot's body (r 0.08) stands in its way.
TEST(Controller, CarryingStopsBeforeAnObstacleAhead) {
  const ObjectModel square(Footprint::Polygon(Box(0.5, 0.5)));
  const ControllerOptions options;
  std::vector<Robot> robots;
  for (int i = 0; i < 4; ++i) {
    const double a = std::numbers::pi / 2 * i;
    robots.push_back({i + 1, Pose2(0.95 * std::cos(a), 0.95 * std::sin(a), 0), Footprint::Point()});
  }
  auto step = [&](int input, const Vec2& at, double sigma = 0.0) {
    ClosureController c(square, options);
    ControllerInput in = TruthInputs(robots, 0.0, Vec2(3, 0), Nanoseconds(0))[input];
    RobotEstimate body{{9, Pose2(at, 0.0), Footprint::Circle(0.08)}, Eigen::Matrix3d::Zero(), {}};
    body.covariance(0, 0) = body.covariance(1, 1) = sigma * sigma;
    in.obstacles.push_back(body);
    return c.Step(in);
  };
  // 0.17 m ahead of robot 1, which moves 0.2 m in the horizon: every robot
  // of the team stops, not only the one in front.
  for (int i = 0; i < 4; ++i) {
    const ControllerOutput out = step(i, Vec2(1.2, 0.0));
    EXPECT_EQ(out.mode, Mode::kGoToGoal) << i;
    EXPECT_EQ(out.blocked_by, 9) << i;
    EXPECT_EQ(out.u, Vec2::Zero()) << i;
  }
  // Behind the team, or beyond the horizon: carrying on.
  for (const Vec2& at : {Vec2(-1.2, 0.0), Vec2(1.6, 0.0), Vec2(1.2, 0.5)}) {
    const ControllerOutput out = step(0, at);
    EXPECT_EQ(out.blocked_by, -1) << at.transpose();
    EXPECT_TRUE(out.u.isApprox(options.k2 * out.u_T)) << at.transpose();
  }
  // 0.12 m short of the clearance after the horizon: blocked only when its
  // position is uncertain (k_sigma sqrt(2) 0.05 = 0.14 m more margin).
  EXPECT_EQ(step(0, Vec2(1.35, 0.0)).blocked_by, -1);
  EXPECT_EQ(step(0, Vec2(1.35, 0.0), 0.05).blocked_by, 9);
}

TEST(Controller, OptionsValidate) {
  std::string error;
  ControllerOptions o;
  EXPECT_TRUE(o.IsValid(&error));
  o.delta2 = o.delta1 + 0.01;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("delta2 < delta1"), std::string::npos);
  o = ControllerOptions();
  o.obstacle_horizon = -1.0;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("obstacle_horizon"), std::string::npos);
  o = ControllerOptions();
  o.neighbour_k_sigma = -1.0;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("neighbour_k_sigma"), std::string::npos);
  o = ControllerOptions();
  o.max_neighbour_age = 0.0;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("max_neighbour_age"), std::string::npos);
}

TEST(Unicycle, TracksTheLookaheadPointVelocity) {
  UnicycleLimits limits;
  limits.max_accel = 1e9;
  limits.max_turn_accel = 1e9;
  limits.max_turn_rate = 1e9;
  const Pose2 pose(0.2, -0.1, 0.7);
  const Vec2 u(0.1, 0.05);
  const UnicycleCommand cmd = TrackVelocity(pose, u, {}, 0.01, limits);
  // Integrate a tiny step and compare the reference point's velocity.
  const double h = 1e-6;
  const Pose2 next(pose.t + h * cmd.v * Vec2(std::cos(pose.theta), std::sin(pose.theta)),
                   pose.theta + h * cmd.omega);
  const Vec2 vel =
      (UnicycleReferencePoint(next, limits) - UnicycleReferencePoint(pose, limits)) / h;
  EXPECT_NEAR((vel - u).norm(), 0.0, 1e-6);
  // Limits hold.
  UnicycleLimits tight;
  const UnicycleCommand slow = TrackVelocity(pose, Vec2(5, 5), {}, 0.1, tight);
  EXPECT_LE(std::abs(slow.v), tight.max_accel * 0.1 + 1e-12);
  EXPECT_LE(std::abs(slow.omega), tight.max_turn_accel * 0.1 + 1e-12);
}

// A unicycle's constraint term starts unicycle_lead lookaheads before the
// boundary, its band [delta2, delta1] as wide as given; earlier thresholds
// stay.
TEST(Unicycle, TheConstraintTermLeadsTheBodysSlip) {
  UnicycleLimits limits;
  limits.lookahead = 0.1;
  ControllerOptions o;  // delta1 -0.02, delta2 -0.08
  const ControllerOptions led = ForUnicycle(o, limits);
  EXPECT_DOUBLE_EQ(led.delta1, -o.unicycle_lead * 0.1);
  EXPECT_DOUBLE_EQ(led.delta1 - led.delta2, o.delta1 - o.delta2);
  std::string error;
  EXPECT_TRUE(led.IsValid(&error)) << error;
  o.delta1 = -0.06;  // already earlier
  o.delta2 = -0.1;
  EXPECT_DOUBLE_EQ(ForUnicycle(o, limits).delta1, -0.06);
  EXPECT_DOUBLE_EQ(ForUnicycle(o, limits).delta2, -0.1);
  o = ControllerOptions();
  o.unicycle_lead = 0.0;  // off
  EXPECT_DOUBLE_EQ(ForUnicycle(o, limits).delta1, o.delta1);
  o.unicycle_lead = -1.0;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("unicycle_lead"), std::string::npos);
}

}  // namespace
}  // namespace corral
