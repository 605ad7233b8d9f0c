// The switched controller of Figure 8 and the unicycle set-point tracker.
#include "corral/control/controller.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "corral/base/check.h"

namespace corral {
namespace {

// Eq. (4)'s coefficient: 1 when the constraint is active (g >= delta1), -1
// when the robots are too close (g <= delta2), 0 in the safe band between.
int Coefficient(double g, const ControllerOptions& o) {
  if (g >= o.delta1) return 1;
  if (g <= o.delta2) return -1;
  return 0;
}

Vec2 Saturate(const Vec2& u, double max_norm) {
  const double n = u.norm();
  return n > max_norm ? Vec2(u * (max_norm / n)) : u;
}

Vec2 Perp(const Vec2& v) { return {-v.y(), v.x()}; }

// Angle of b - c minus that of a - c, in (0, 2 pi].
double CounterClockwiseGap(const Vec2& a, const Vec2& b, const Vec2& c) {
  const Vec2 da = a - c;
  const Vec2 db = b - c;
  double g = std::atan2(Cross(da, db), da.dot(db));
  if (g <= 0.0) g += 2.0 * std::numbers::pi;
  return g;
}

}  // namespace

const char* ToString(Mode mode) {
  switch (mode) {
    case Mode::kEnclose:
      return "Enclose";
    case Mode::kMaintainClosure:
      return "MaintainClosure";
    case Mode::kGoToGoal:
      return "GoToGoal";
  }
  return "?";
}

bool ControllerOptions::IsValid(std::string* error) const {
  auto fail = [&](const char* why) {
    if (error) *error = why;
    return false;
  };
  if (!(k1 > 0.0)) return fail("k1 must be positive");
  if (!(k2 > 0.0)) return fail("k2 must be positive");
  if (!(delta2 < delta1 && delta1 < 0.0)) return fail("thresholds need delta2 < delta1 < 0");
  if (!(goal_speed > 0.0)) return fail("goal_speed must be positive");
  if (!(goal_slowdown > 0.0)) return fail("goal_slowdown must be positive");
  if (!(k_sigma >= 0.0)) return fail("k_sigma must not be negative");
  if (!(omega_max >= 0.0)) return fail("omega_max must not be negative");
  if (!(control_period > 0.0)) return fail("control_period must be positive");
  if (!(max_speed > 0.0)) return fail("max_speed must be positive");
  if (!(enclose_standoff >= 0.0)) return fail("enclose_standoff must not be negative");
  if (!(enclose_gain > 0.0)) return fail("enclose_gain must be positive");
  if (!(obstacle_horizon >= 0.0)) return fail("obstacle_horizon must not be negative");
  if (!(obstacle_clearance >= 0.0)) return fail("obstacle_clearance must not be negative");
  if (!(neighbour_k_sigma >= 0.0)) return fail("neighbour_k_sigma must not be negative");
  if (!(max_neighbour_age > 0.0)) return fail("max_neighbour_age must be positive");
  if (!(unicycle_lead >= 0.0) || !std::isfinite(unicycle_lead)) {
    return fail("unicycle_lead must be finite and not negative");
  }
  return closure.IsValid(error);
}

Vec2 GoalVelocity(const Vec2& position, const Vec2& goal, const ControllerOptions& options) {
  // phi = goal_speed * Huber(|q - goal|; goal_slowdown): quadratic near the
  // goal, conical outside, so u_T = -grad phi has a unique zero at the goal.
  const Vec2 e = goal - position;
  const double r = e.norm();
  if (r == 0.0) return Vec2::Zero();
  return e * (options.goal_speed / std::max(r, options.goal_slowdown));
}

double PairConstraintSigma(const RobotEstimate& a, const RobotEstimate& b, const Vec2& n) {
  const Eigen::Matrix2d sigma =
      a.covariance.topLeftCorner<2, 2>() + b.covariance.topLeftCorner<2, 2>();
  return std::sqrt(std::max(0.0, n.dot(sigma * n)));
}

RotationInterval OrientationInterval(const ObjectEstimate& object, Nanoseconds now,
                                     const ControllerOptions& options) {
  const double age =
      options.widen_with_age ? std::max(0.0, ToSeconds(now - object.theta_stamp)) : 0.0;
  const double dt = age + options.control_period;
  return RotationInterval::Around(object.theta,
                                  options.k_sigma * object.sigma_theta + dt * options.omega_max);
}

int ObstacleAhead(const std::vector<PlacedFootprint>& bodies, const Vec2& velocity,
                  const std::vector<RobotEstimate>& obstacles, const ControllerOptions& options) {
  const double length = velocity.norm() * options.obstacle_horizon;  // [m]
  if (!(length > 0.0)) return -1;
  const Vec2 along = velocity / velocity.norm();
  // Distance is 1-Lipschitz in translation: samples `step` apart see the
  // swept distance to within step / 2.
  const double step = 0.5 * std::max(options.obstacle_clearance, 1e-3);
  const int samples = static_cast<int>(std::ceil(length / step));
  for (const RobotEstimate& obstacle : obstacles) {
    const RoundedConvex there = obstacle.robot.footprint.At(obstacle.robot.pose);
    // sqrt(trace) bounds the largest standard deviation of the position.
    const double sigma =
        std::sqrt(std::max(0.0, obstacle.covariance.topLeftCorner<2, 2>().trace()));
    const double margin = options.obstacle_clearance + options.k_sigma * sigma;
    for (const PlacedFootprint& body : bodies) {
      const double now = Closest(body.footprint.At(body.pose), there).distance;
      for (int k = 1; k <= samples; ++k) {
        const Pose2 ahead(body.pose.t + std::min(length, k * step) * along, body.pose.theta);
        const double d = Closest(body.footprint.At(ahead), there).distance;
        if (d < margin && d < now) return obstacle.robot.id;
      }
    }
  }
  return -1;
}

ClosureController::ClosureController(ObjectModel object, ControllerOptions options)
    : object_(std::move(object)), options_(std::move(options)) {
  std::string error;
  CORRAL_CHECK(options_.IsValid(&error), error.c_str());
}

void ClosureController::Vouch(const RobotEstimate& a, const RobotEstimate& b, Nanoseconds now,
                              PairConstraint* g) const {
  g->value += options_.neighbour_k_sigma * PairConstraintSigma(a, b, g->d_value_d_qi);
  const Nanoseconds max_age = FromSeconds(options_.max_neighbour_age);
  if (now - a.stamp > max_age || now - b.stamp > max_age) g->value = std::max(g->value, 0.0);
}

Vec2 ClosureController::EnclosePotential(const ControllerInput& input, const RobotEstimate& left,
                                         const RobotEstimate& right) const {
  const Vec2 c = input.object.position;
  const Vec2 p = input.self.robot.pose.t;
  const RoundedConvex self = input.self.robot.footprint.At(input.self.robot.pose);
  const RoundedConvex body = object_.At(Pose2(c, input.object.theta));
  // Toward the object until `standoff` from it: gap.direction is the distance's
  // gradient w.r.t. the object's translation, so minus it w.r.t. this robot's.
  const ClosestPoints gap = Closest(self, body);
  const Vec2 radial =
      options_.enclose_gain * (gap.distance - options_.enclose_standoff) * gap.direction;
  // Along the ring toward the larger angular gap (equal spacing is the
  // potential's minimum).
  const double ahead = CounterClockwiseGap(p, right.robot.pose.t, c);
  const double behind = CounterClockwiseGap(left.robot.pose.t, p, c);
  const double r = (p - c).norm();
  const Vec2 tangent = r > 0.0 ? Vec2(Perp(p - c) / r) : Vec2::Zero();
  const Vec2 spread = options_.enclose_gain * 0.5 * r * (ahead - behind) * tangent;
  return radial + spread;
}

ControllerOutput ClosureController::Step(const ControllerInput& input) {
  ControllerOutput out;
  out.interval = OrientationInterval(input.object, input.now, options_);
  out.u_T = GoalVelocity(input.object.position, input.goal, options_);
  if (input.others.empty()) {
    mode_ = Mode::kEnclose;
    out.mode = mode_;
    return out;
  }
  // The paper's numbering, computed from this robot's own estimates.
  std::vector<Robot> team{input.self.robot};
  for (const RobotEstimate& o : input.others) team.push_back(o.robot);
  const std::vector<int> order = CounterClockwiseOrder(team, input.object.position);
  const int n = static_cast<int>(order.size());
  const int k = static_cast<int>(std::find(order.begin(), order.end(), 0) - order.begin());
  const int left = order[(k + n - 1) % n];
  const int right = order[(k + 1) % n];
  const RobotEstimate& left_estimate = input.others[left - 1];
  const RobotEstimate& right_estimate = input.others[right - 1];
  out.left_id = team[left].id;
  out.right_id = team[right].id;

  const RoundedConvex self = input.self.robot.footprint.At(input.self.robot.pose);
  out.closure =
      TestRobot(object_, self, team[left].footprint.At(team[left].pose),
                team[right].footprint.At(team[right].pose), out.interval, options_.closure);
  // What the claim uses; the modes and eq. (4)'s coefficients keep the
  // constraints themselves, so uncertainty changes no motion (a tighter g
  // in the coefficients squeezed robots into the object). Robot i's own pose is its frame's origin:
  // only the neighbour can be stale.
  RobotEstimate self_now = input.self;
  self_now.stamp = input.now;
  out.vouched = out.closure;
  Vouch(self_now, left_estimate, input.now, &out.vouched.left);
  Vouch(self_now, right_estimate, input.now, &out.vouched.right);
  out.a = Coefficient(out.closure.right.value, options_);
  out.b = Coefficient(out.closure.left.value, options_);
  // Eq. (4)'s constraint term: unit gradients of the closest boundaries
  // (generalized on ties), w.r.t. this robot's position.
  const Vec2 constraint_term = -options_.k1 * (out.a * out.closure.right.d_value_d_qi +
                                               out.b * out.closure.left.d_value_d_qi);

  // Figure 8. The ring check needs the whole team's estimates, so it runs
  // only while enclosing, to decide the switch into MaintainClosure.
  if (mode_ == Mode::kEnclose) {
    const bool closed =
        out.closure.satisfied() &&
        RingEnclosesObject(object_, Pose2(input.object.position, input.object.theta), team, order);
    if (closed) mode_ = Mode::kMaintainClosure;
    out.closure_achieved = closed && out.vouched.satisfied();
  } else if (!out.closure.satisfied()) {
    mode_ = Mode::kEnclose;  // this robot's view of closure is lost: re-enclose
  } else {
    out.closure_achieved = out.vouched.satisfied();
  }
  // A teammate whose own test failed outranks this robot's estimate of it.
  for (const RobotEstimate& o : input.others) {
    if (std::count(input.enclosing.begin(), input.enclosing.end(), o.robot.id) > 0) {
      out.closure_achieved = false;
    }
  }
  // The claim is Proposition 1 on this robot's estimates of the whole ring:
  // its own constraints steer it (eqs. 4-6), but a gap between two others is
  // a gap all the same.
  for (int j = 0; j < n && out.closure_achieved; ++j) {
    const int a = order[j], b = order[(j + 1) % n];
    if (a == 0 || b == 0) continue;  // this robot's own pairs, tested above
    PairConstraint g =
        RobotPairConstraint(object_, team[a].footprint.At(team[a].pose),
                            team[b].footprint.At(team[b].pose), out.interval, options_.closure);
    Vouch(input.others[a - 1], input.others[b - 1], input.now, &g);
    out.closure_achieved = g.satisfied();
  }
  if (mode_ != Mode::kEnclose) {
    mode_ = (out.a != 0 || out.b != 0) ? Mode::kMaintainClosure : Mode::kGoToGoal;
  }
  out.mode = mode_;

  switch (mode_) {
    case Mode::kEnclose:
      out.u = EnclosePotential(input, left_estimate, right_estimate) + constraint_term;  // eq. (4)
      break;
    case Mode::kMaintainClosure:
      out.u = constraint_term + options_.k2 * out.u_T;  // eq. (5)
      break;
    case Mode::kGoToGoal:
      out.u = options_.k2 * out.u_T;  // eq. (6)
      break;
  }
  if (mode_ != Mode::kEnclose && !input.obstacles.empty()) {
    // The whole cage moves with the object at about k2 u_T: every robot
    // tests every body, so the team stops together.
    std::vector<PlacedFootprint> bodies{
        {object_.shape(), Pose2(input.object.position, input.object.theta)},
        {input.self.robot.footprint, input.self.robot.pose}};
    for (const RobotEstimate& o : input.others) bodies.push_back({o.robot.footprint, o.robot.pose});
    out.blocked_by = ObstacleAhead(bodies, options_.k2 * out.u_T, input.obstacles, options_);
    if (out.blocked_by >= 0) out.u = Vec2::Zero();
  }
  out.u = Saturate(out.u, options_.max_speed);
  return out;
}

Vec2 UnicycleReferencePoint(const Pose2& pose, const UnicycleLimits& limits) {
  return pose * Vec2(limits.lookahead, 0.0);
}

UnicycleCommand TrackVelocity(const Pose2& pose, const Vec2& u, const UnicycleCommand& previous,
                              double dt, const UnicycleLimits& limits) {
  // The point l ahead moves at v (c, s) + l omega (-s, c): invert that.
  const Vec2 heading(std::cos(pose.theta), std::sin(pose.theta));
  UnicycleCommand cmd{u.dot(heading), u.dot(Perp(heading)) / limits.lookahead};
  cmd.v = std::clamp(cmd.v, previous.v - limits.max_accel * dt, previous.v + limits.max_accel * dt);
  cmd.v = std::clamp(cmd.v, -limits.max_speed, limits.max_speed);
  cmd.omega = std::clamp(cmd.omega, previous.omega - limits.max_turn_accel * dt,
                         previous.omega + limits.max_turn_accel * dt);
  cmd.omega = std::clamp(cmd.omega, -limits.max_turn_rate, limits.max_turn_rate);
  return cmd;
}

ControllerOptions ForUnicycle(ControllerOptions options, const UnicycleLimits& limits) {
  const double shift = std::min(0.0, -options.unicycle_lead * limits.lookahead - options.delta1);
  options.delta1 += shift;
  options.delta2 += shift;
  return options;
}

}  // namespace corral
