// The Box2D world, the sensing model, the robots' controllers and the
// ground-truth bookkeeping of one simulated run.
#include "corral/sim/world.h"

#include <box2d/box2d.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <functional>
#include <limits>
#include <numbers>
#include <numeric>
#include <optional>
#include <random>

#include "corral/base/check.h"

namespace corral {
namespace {

constexpr double kGravity = 9.81;  // [m/s^2]
// Point robots collide as circles this big [m]: Box2D needs an area, and a
// contact then keeps the object's position clear of the point's C_OBJ.
constexpr double kPointRobotRadius = 0.01;
constexpr double kContactFriction = 0.5;  // robot-object Coulomb coefficient
constexpr double kAdversaryGain = 10.0;   // the adversary's velocity loop [1/s]

b2Vec2 B2(const Vec2& v) { return b2Vec2(static_cast<float>(v.x()), static_cast<float>(v.y())); }
Vec2 Eig(const b2Vec2& v) { return {v.x, v.y}; }

// Box2D polygons hold at most b2_maxPolygonVertices: larger ones become a fan
// of convex pieces sharing vertex 0.
void AddPolygonFixtures(b2Body* body, const ConvexPolygon& polygon, const b2FixtureDef& base) {
  const int n = polygon.size();
  const int step = b2_maxPolygonVertices - 2;
  for (int first = 1; first + 1 < n; first += step) {
    b2Vec2 v[b2_maxPolygonVertices];
    int count = 0;
    v[count++] = B2(polygon.vertex(0));
    for (int k = first; k < n && count < b2_maxPolygonVertices; ++k)
      v[count++] = B2(polygon.vertex(k));
    b2PolygonShape shape;
    shape.Set(v, count);
    b2FixtureDef def = base;
    def.shape = &shape;
    body->CreateFixture(&def);
  }
}

void AddFootprintFixtures(b2Body* body, const Footprint& footprint, const b2FixtureDef& base) {
  if (footprint.kind() == Footprint::Kind::kPolygon) {
    AddPolygonFixtures(body, *footprint.polygon(), base);
    return;
  }
  b2CircleShape circle;
  circle.m_radius = static_cast<float>(
      footprint.kind() == Footprint::Kind::kCircle ? footprint.radius() : kPointRobotRadius);
  b2FixtureDef def = base;
  def.shape = &circle;
  body->CreateFixture(&def);
}

double FootprintArea(const Footprint& f) {
  if (f.kind() == Footprint::Kind::kPolygon) return f.polygon()->Area();
  const double r = f.kind() == Footprint::Kind::kCircle ? f.radius() : kPointRobotRadius;
  return std::numbers::pi * r * r;
}

struct Snapshot {
  Nanoseconds t{0};
  Pose2 object;
  std::vector<Pose2> robots;
};

struct OrientationSample {
  Nanoseconds t{0};
  double theta = 0.0;
};

// What robot i believes about the object's orientation.
struct OrientationBelief {
  Nanoseconds stamp{-1};
  double theta = 0.0;
};

}  // namespace

struct World::Impl {
  Scenario scenario;
  SimOptions options;
  ObjectModel object_model;
  std::mt19937_64 rng;
  std::normal_distribution<double> gauss{0.0, 1.0};

  b2World world{b2Vec2(0.0f, 0.0f)};
  b2Body* object = nullptr;
  std::vector<b2Body*> robots;
  std::vector<ClosureController> controllers;
  std::vector<Mode> modes;
  std::vector<bool> claims;    // each robot's closure claim at the last control step
  std::vector<Vec2> commands;  // u_i of the last control step [m/s]
  struct External {
    Vec2 u = Vec2::Zero();
    Mode mode = Mode::kEnclose;
    bool closure = false;
  };
  std::vector<External> external;         // World::Command's, per robot
  std::vector<UnicycleCommand> unicycle;  // (v, omega) of the last control step
  std::vector<Robot> truth;               // ids, footprints, poses kept current
  // What the controllers are told of each robot: for a polygonal unicycle
  // the reference point it tracks u at (`lookahead` ahead of the axle), with
  // the footprint re-expressed about it, so eq. (4)-(6)'s q_i is the point
  // that really moves at u_i. Other robots: their body origin.
  std::vector<Footprint> controller_footprints;
  std::vector<double> reference_offsets;  // [m] ahead of the body origin
  std::vector<OrientationBelief> beliefs;
  // The live sensing model (SensingNoise::occlusion, dropout, goal_range,
  // bias_sigma), drawn from its own generator so that scenarios without it
  // draw the same noise as before.
  std::mt19937_64 sensing_rng;
  std::vector<int> component;                       // per robot: its linked group this step
  std::vector<bool> goal_known;                     // per robot
  std::vector<std::optional<Vec2>> team_file_goal;  // per robot, goal_from_team_file
  std::vector<std::vector<Vec2>> bias;              // [i][k]: i's error of k [m]
  std::vector<int64_t> own_goal_steps;              // control steps a robot saw the goal itself
  std::vector<int64_t> shared_goal_steps;           // ... knew it only from others
  std::deque<Snapshot> history;                     // the last `latency` of ground truth
  std::deque<OrientationSample> orientation_samples;

  int64_t step = 0;
  int control_every = 1;
  int orientation_every = 1;
  double dt = 0.01;
  int latency_steps = 0;
  bool done = false;
  double not_caged_outside_since = -1.0;
  // Where Box2D's origin is in the world: the object's start. Box2D works in
  // float, whose step at 1e4 m is 1 mm; relative to the object the scene
  // keeps its precision wherever it is [m].
  Vec2 origin = Vec2::Zero();
  // The oracle has caged the object at some step: only then can it escape.
  bool ever_caged = false;
  bool last_caged = false;

  SimResult result;
  std::vector<std::array<int64_t, 3>> mode_steps;
  std::vector<int> switches;
  int64_t control_steps = 0;

  Impl(const Scenario& s, uint64_t seed, const SimOptions& o)
      : scenario(s),
        options(o),
        object_model(s.scene.object),
        rng(seed),
        sensing_rng(seed ^ 0x5e4c1d9b2a7f3e61ULL) {
    const Scene& scene = scenario.scene;
    CORRAL_CHECK(scene.goal.has_value(), "a scenario has a goal");
    origin = scene.object_pose.t;
    CORRAL_CHECK(scenario.models.size() == scene.robots.size(), "one model per robot");
    dt = 1.0 / scenario.physics_rate;
    control_every =
        std::max(1, static_cast<int>(std::lround(scenario.physics_rate / scenario.control_rate)));
    orientation_every =
        scenario.noise.orientation_rate > 0.0
            ? std::max(1, static_cast<int>(
                              std::lround(scenario.physics_rate / scenario.noise.orientation_rate)))
            : control_every;
    latency_steps = static_cast<int>(std::lround(scenario.noise.latency * scenario.physics_rate));
    ControllerOptions controller = scenario.controller;
    controller.control_period = control_every * dt;

    const bool adversary = scenario.adversary.has_value();
    b2BodyDef ground_def;
    b2Body* ground = world.CreateBody(&ground_def);
    b2BodyDef object_def;
    object_def.type = b2_dynamicBody;
    object_def.position = B2(scene.object_pose.t - origin);
    object_def.angle = static_cast<float>(scene.object_pose.theta);
    object = world.CreateBody(&object_def);
    b2FixtureDef object_fixture;
    object_fixture.density = static_cast<float>(scenario.object_mass / FootprintArea(scene.object));
    object_fixture.friction = static_cast<float>(kContactFriction);
    AddFootprintFixtures(object, scene.object, object_fixture);
    if (!adversary && scenario.friction > 0.0) {
      // Planar friction against the floor: Coulomb force mu m g, and torque mu
      // m g r_eff with r_eff = 2/3 of the object's reach (a uniformly pressed
      // disc's mean lever arm).
      b2FrictionJointDef joint;
      joint.Initialize(ground, object, object->GetWorldCenter());
      const double force = scenario.friction * scenario.object_mass * kGravity;
      joint.maxForce = static_cast<float>(force);
      joint.maxTorque = static_cast<float>(force * 2.0 / 3.0 * scene.object.Reach());
      world.CreateJoint(&joint);
    }

    std::uniform_real_distribution<double> unit(0.0, 1.0);
    for (size_t i = 0; i < scene.robots.size(); ++i) {
      Robot r = scene.robots[i];
      if (scenario.start_jitter > 0.0) {
        const double radius = scenario.start_jitter * std::sqrt(unit(rng));
        const double angle = 2.0 * std::numbers::pi * unit(rng);
        r.pose.t += radius * Vec2(std::cos(angle), std::sin(angle));
      }
      b2BodyDef def;
      def.type = b2_kinematicBody;
      def.position = B2(r.pose.t - origin);
      def.angle = static_cast<float>(r.pose.theta);
      b2Body* body = world.CreateBody(&def);
      b2FixtureDef fixture;
      fixture.friction = static_cast<float>(kContactFriction);
      AddFootprintFixtures(body, r.footprint, fixture);
      robots.push_back(body);
      truth.push_back(r);
      const RobotModel& model = scenario.models[i];
      controllers.emplace_back(object_model, model.kind == RobotModel::Kind::kUnicycle
                                                 ? ForUnicycle(controller, model.limits)
                                                 : controller);
      if (model.kind == RobotModel::Kind::kUnicycle &&
          r.footprint.kind() == Footprint::Kind::kPolygon) {
        controller_footprints.push_back(Footprint::Polygon(
            r.footprint.polygon()->Translated(Vec2(-model.limits.lookahead, 0.0))));
        reference_offsets.push_back(model.limits.lookahead);
      } else {
        controller_footprints.push_back(r.footprint);
        reference_offsets.push_back(0.0);
      }
    }
    const size_t n = robots.size();
    modes.assign(n, Mode::kEnclose);
    commands.assign(n, Vec2::Zero());
    claims.assign(n, false);
    external.assign(n, External{});
    unicycle.assign(n, UnicycleCommand{});
    beliefs.assign(n, OrientationBelief{});
    component.assign(n, 0);
    goal_known.assign(n, std::isinf(scenario.noise.goal_range));
    team_file_goal.assign(n, std::nullopt);
    own_goal_steps.assign(n, 0);
    shared_goal_steps.assign(n, 0);
    bias.assign(n, std::vector<Vec2>(n, Vec2::Zero()));
    if (scenario.noise.bias_sigma > 0.0) {
      std::normal_distribution<double> g(0.0, scenario.noise.bias_sigma);
      for (auto& row : bias) {
        for (Vec2& b : row) b = Vec2(g(sensing_rng), g(sensing_rng));
      }
    }
    mode_steps.assign(n, {0, 0, 0});
    switches.assign(n, 0);
    result.name = scene.name;
    result.seed = seed;
    result.min_margin = std::numeric_limits<double>::quiet_NaN();
    RecordTruth();
  }

  Nanoseconds Now() const { return FromSeconds(step * dt); }

  Pose2 BodyPose(const b2Body* b) const {
    return Pose2(Eig(b->GetPosition()) + origin, b->GetAngle());
  }

  // Ground truth into the history (sensing reads it back `latency` later).
  void RecordTruth() {
    Snapshot s{Now(), BodyPose(object), {}};
    for (size_t i = 0; i < robots.size(); ++i) {
      truth[i].pose = BodyPose(robots[i]);
      s.robots.push_back(truth[i].pose);
    }
    if (step % orientation_every == 0) orientation_samples.push_back({s.t, s.object.theta});
    history.push_back(std::move(s));
    while (static_cast<int>(history.size()) > latency_steps + 1) history.pop_front();
  }

  Vec2 Noise2(double sigma) { return sigma * Vec2(gauss(rng), gauss(rng)); }

  // Whether the segment from (a, za) to (b, zb) [m] clears the prisms of the
  // object (unless skip_object) and of every robot but those skipped: where
  // it runs below a prism's top, sampled every centimetre.
  bool SightLine(const Snapshot& seen, const Vec2& a, double za, const Vec2& b, double zb,
                 size_t skip1, size_t skip2) const {
    const SensingNoise& noise = scenario.noise;
    const auto clear_of = [&](const RoundedConvex& body, double top) {
      // z(s) = za + (zb - za) s <= top on [s0, s1].
      double s0 = 0.0, s1 = 1.0;
      if (za > top && zb > top) return true;
      if (za > top) s0 = (za - top) / (za - zb);
      if (zb > top) s1 = (top - za) / (zb - za);
      const int samples = 1 + static_cast<int>(std::ceil((b - a).norm() * (s1 - s0) / 0.01));
      for (int k = 0; k <= samples; ++k) {
        const double t = s0 + (s1 - s0) * k / samples;
        if (body.SignedDistance(a + t * (b - a)) < 0.0) return false;
      }
      return true;
    };
    if (!clear_of(object_model.At(seen.object), noise.object_height)) return false;
    for (size_t j = 0; j < truth.size(); ++j) {
      if (j == skip1 || j == skip2) continue;
      if (!clear_of(truth[j].footprint.At(seen.robots[j]), noise.robot_height)) return false;
    }
    return true;
  }

  // The linked groups of this step (SensingNoise::occlusion): robots that see
  // each other's collars, less the sight lines dropped, and transitively;
  // then which groups have sighted the goal.
  void LinkRobots(const Snapshot& seen) {
    const SensingNoise& noise = scenario.noise;
    const size_t n = truth.size();
    if (!noise.occlusion && noise.dropout == 0.0 && std::isinf(noise.goal_range)) {
      component.assign(n, 0);  // one group: noise.range alone limits the view
      return;
    }
    std::iota(component.begin(), component.end(), 0);
    std::function<int(int)> root = [&](int i) {
      return component[i] == i ? i : component[i] = root(component[i]);
    };
    std::bernoulli_distribution drop(noise.dropout);
    for (size_t i = 0; i < n; ++i) {
      for (size_t k = i + 1; k < n; ++k) {
        const Vec2 a = seen.robots[i].t, b = seen.robots[k].t;
        if ((a - b).norm() > noise.range) continue;
        if (noise.dropout > 0.0 && drop(sensing_rng)) continue;
        // Either robot's camera on the other's collar.
        if (noise.occlusion &&
            !SightLine(seen, a, noise.camera_height, b, noise.collar_height, i, k) &&
            !SightLine(seen, b, noise.camera_height, a, noise.collar_height, i, k)) {
          continue;
        }
        component[root(static_cast<int>(i))] = root(static_cast<int>(k));
      }
    }
    for (size_t i = 0; i < n; ++i) component[i] = root(static_cast<int>(i));
    if (std::isinf(noise.goal_range)) return;
    const Vec2 goal = *scenario.scene.goal;
    std::vector<bool> sees(n, false), group_sees(n, false);
    for (size_t i = 0; i < n; ++i) {
      const Vec2 p = seen.robots[i].t;
      sees[i] = (goal - p).norm() <= noise.goal_range &&
                (!noise.occlusion || SightLine(seen, p, noise.camera_height, goal, 0.0, i, i)) &&
                !(noise.dropout > 0.0 && drop(sensing_rng));
      if (sees[i]) group_sees[component[i]] = true;
    }
    for (size_t i = 0; i < n; ++i) {
      if (noise.goal_shared ? group_sees[component[i]] : sees[i]) goal_known[i] = true;
      own_goal_steps[i] += sees[i];
      shared_goal_steps[i] += !sees[i] && noise.goal_shared && group_sees[component[i]];
    }
  }

  // One robot's estimates, built from the delayed truth plus noise (never the
  // truth itself): the sigma it reports is the sigma drawn with.
  ControllerInput Sense(size_t i, const Snapshot& seen) {
    const SensingNoise& noise = scenario.noise;
    const double var = noise.position_sigma * noise.position_sigma;
    ControllerInput in;
    in.now = Now();
    in.goal = *scenario.scene.goal;
    const auto estimate = [&](size_t k) {
      RobotEstimate e;
      e.robot = {truth[k].id, seen.robots[k], controller_footprints[k]};
      e.robot.pose.t = seen.robots[k] * Vec2(reference_offsets[k], 0.0) +
                       Noise2(noise.position_sigma) + bias[i][k];
      e.robot.pose.theta += noise.theta_sigma * gauss(rng);
      e.covariance = Eigen::Vector3d(var, var, noise.theta_sigma * noise.theta_sigma).asDiagonal();
      e.stamp = seen.t;
      return e;
    };
    in.self = estimate(i);
    for (size_t k = 0; k < robots.size(); ++k) {
      if (k == i) continue;
      if ((seen.robots[k].t - seen.robots[i].t).norm() > noise.range) continue;
      if (component[k] != component[i]) continue;
      in.others.push_back(estimate(k));
    }
    in.object.position = seen.object.t + Noise2(noise.position_sigma);
    in.object.position_covariance = var * Eigen::Matrix2d::Identity();
    in.object.stamp = seen.t;
    // The newest orientation measurement that has arrived (latency included).
    OrientationBelief& belief = beliefs[i];
    for (auto it = orientation_samples.rbegin(); it != orientation_samples.rend(); ++it) {
      if (it->t > seen.t) continue;
      if (it->t > belief.stamp) {
        belief.stamp = it->t;
        belief.theta = it->theta + noise.theta_sigma * gauss(rng);
      }
      break;
    }
    in.object.theta = belief.theta;
    in.object.sigma_theta = noise.theta_sigma;
    in.object.theta_stamp = belief.stamp;
    if (!goal_known[i] && noise.goal_from_team_file) {
      if (!team_file_goal[i]) {
        const Pose2 first(in.object.position,
                          seen.object.theta + noise.theta_sigma * gauss(sensing_rng));
        team_file_goal[i] = first * (scenario.scene.object_pose.Inverse() * *scenario.scene.goal);
      }
      in.goal = *team_file_goal[i];
    } else if (!goal_known[i]) {
      in.goal = in.object.position;  // holds until the goal is known
    }
    return in;
  }

  void Control() {
    const Snapshot& seen = history.front();  // `latency` old (or the start)
    if (!options.external_control) LinkRobots(seen);
    std::vector<int> enclosing;  // as the statuses of the last control step say
    for (size_t k = 0; k < robots.size() && options.teammate_statuses; ++k) {
      if (modes[k] == Mode::kEnclose) enclosing.push_back(truth[k].id);
    }
    for (size_t i = 0; i < robots.size(); ++i) {
      Vec2 u;
      Mode mode;
      Pose2 reference;  // the point u moves
      if (options.external_control) {
        u = external[i].u;
        mode = external[i].mode;
        claims[i] = external[i].closure;
        reference = Pose2(truth[i].pose * Vec2(reference_offsets[i], 0.0), truth[i].pose.theta);
      } else {
        ControllerInput in = Sense(i, seen);
        in.enclosing = enclosing;
        const ControllerOutput out = controllers[i].Step(in);
        u = out.u;
        mode = out.mode;
        claims[i] = out.closure_achieved;
        reference = in.self.robot.pose;
      }
      if (control_steps > 0 && mode != modes[i]) ++switches[i];
      modes[i] = mode;
      commands[i] = u;
      ++mode_steps[i][static_cast<int>(mode)];
      const RobotModel& model = scenario.models[i];
      if (model.kind == RobotModel::Kind::kUnicycle) {
        const Pose2 axle(reference * Vec2(-reference_offsets[i], 0.0), reference.theta);
        unicycle[i] = TrackVelocity(axle, u, unicycle[i], control_every * dt, model.limits);
      }
    }
    // Drop orientation samples no robot can still need.
    Nanoseconds oldest = Nanoseconds::max();
    for (const OrientationBelief& b : beliefs) oldest = std::min(oldest, b.stamp);
    while (orientation_samples.size() > 1 && orientation_samples[1].t <= oldest &&
           orientation_samples[1].t <= seen.t) {
      orientation_samples.pop_front();
    }
    ++control_steps;
  }

  void DriveRobots() {
    for (size_t i = 0; i < robots.size(); ++i) {
      b2Body* body = robots[i];
      const RobotModel& model = scenario.models[i];
      if (model.kind == RobotModel::Kind::kUnicycle) {
        const double th = body->GetAngle();
        body->SetLinearVelocity(B2(unicycle[i].v * Vec2(std::cos(th), std::sin(th))));
        body->SetAngularVelocity(static_cast<float>(unicycle[i].omega));
        continue;
      }
      // q_dot = u, within the base's limits.
      const Vec2 v = Eig(body->GetLinearVelocity());
      Vec2 dv = commands[i] - v;
      const double max_dv = model.limits.max_accel * dt;
      if (dv.norm() > max_dv) dv *= max_dv / dv.norm();
      Vec2 next = v + dv;
      if (next.norm() > model.limits.max_speed) next *= model.limits.max_speed / next.norm();
      body->SetLinearVelocity(B2(next));
      body->SetAngularVelocity(0.0f);
    }
  }

  // Extension 5's Nomad: a velocity loop toward the widest angular gap between
  // the robots, pushed away from the robots within avoid_radius.
  void DriveAdversary() {
    const AdversaryOptions& a = *scenario.adversary;
    const Vec2 p = BodyPose(object).t;
    std::vector<double> angles;
    Vec2 away = Vec2::Zero();
    for (const Robot& r : truth) {
      const Vec2 d = r.pose.t - p;
      const double dist = d.norm();
      if (dist == 0.0) continue;
      angles.push_back(std::atan2(d.y(), d.x()));
      if (dist < a.avoid_radius) away -= d / dist * (a.avoid_radius - dist) / a.avoid_radius;
    }
    Vec2 dir = Vec2::Zero();
    if (!angles.empty()) {
      std::sort(angles.begin(), angles.end());
      double best = -1.0, heading = 0.0;
      for (size_t k = 0; k < angles.size(); ++k) {
        const double from = angles[k];
        const double to = k + 1 < angles.size() ? angles[k + 1] : angles[0] + 2 * std::numbers::pi;
        if (to - from > best) {
          best = to - from;
          heading = 0.5 * (from + to);
        }
      }
      dir = Vec2(std::cos(heading), std::sin(heading)) + 2.0 * away;
      if (dir.norm() > 0.0) dir.normalize();
    }
    const double m = object->GetMass();
    Vec2 force = m * kAdversaryGain * (a.speed * dir - Eig(object->GetLinearVelocity()));
    if (force.norm() > m * a.max_accel) force *= m * a.max_accel / force.norm();
    object->ApplyForceToCenter(B2(force), true);
    const double inertia = object->GetInertia();
    const double reach = std::max(0.05, scenario.scene.object.Reach());
    double torque = inertia * kAdversaryGain * (a.spin - object->GetAngularVelocity());
    const double max_torque = inertia * a.max_accel / reach;
    torque = std::clamp(torque, -max_torque, max_torque);
    object->ApplyTorque(static_cast<float>(torque), true);
  }

  bool OracleCaged(const Pose2& object_pose) const {
    return OracleCagedInContact(object_model, object_pose, truth, options.contact_tolerance,
                                options.oracle_options)
        .caged;
  }

  // How far the deepest robot reaches into the object [m]; 0 when none does.
  double ContactDepth(const Pose2& object_pose) const {
    double depth = 0.0;
    for (const Robot& r : truth)
      depth = std::max(depth, -ContactDistance(object_model, object_pose, r));
    return depth;
  }

  // The object outside the closed loop through the robots, taken in their
  // counter-clockwise order about the robots' own centroid.
  bool OutsideRing(const Vec2& p) const {
    Vec2 centroid = Vec2::Zero();
    for (const Robot& r : truth) centroid += r.pose.t / static_cast<double>(truth.size());
    std::vector<Vec2> loop;
    for (int k : CounterClockwiseOrder(truth, centroid)) loop.push_back(truth[k].pose.t);
    return WindingNumber(loop, p) == 0;
  }

  bool AnyEnclosing() const {
    return std::any_of(modes.begin(), modes.end(), [](Mode m) { return m == Mode::kEnclose; });
  }

  // After a control step: the truth margins and the recorded frame.
  void AfterControl() {
    const Pose2 object_pose = BodyPose(object);
    const double t = step * dt;
    const bool closed = !AnyEnclosing();
    if (closed && !result.closure_achieved) {
      result.closure_achieved = true;
      result.time_to_closure = t;
    }
    if (closed) {
      const TeamClosure team =
          TestTeam(object_model, object_pose, truth, RotationInterval::Fixed(object_pose.theta),
                   scenario.controller.closure);
      double worst = -std::numeric_limits<double>::infinity();
      for (const TeamRobotVerdict& r : team.robots) worst = std::max(worst, r.closure.margin());
      if (std::isnan(result.min_margin) || -worst < result.min_margin) result.min_margin = -worst;
    }
    if (options.record) {
      result.frames.push_back({t, object_pose, {}, modes, last_caged});
      for (const Robot& r : truth) result.frames.back().robots.push_back(r.pose);
    }
  }

  // After a physics step: the oracle, escapes, success and the end.
  void AfterPhysics() {
    const Pose2 object_pose = BodyPose(object);
    const double t = step * dt;
    if (options.oracle) {
      result.max_contact_depth = std::max(result.max_contact_depth, ContactDepth(object_pose));
      last_caged = OracleCaged(object_pose);
      if (!last_caged && !AnyEnclosing()) ++result.closure_lost_steps;
      if (!last_caged && std::find(claims.begin(), claims.end(), true) != claims.end())
        ++result.false_claim_steps;
      ever_caged = ever_caged || last_caged;
      if (ever_caged && !last_caged && OutsideRing(object_pose.t)) {
        if (not_caged_outside_since < 0.0) not_caged_outside_since = t;
        if (t - not_caged_outside_since >= options.escape_hold) result.escaped = true;
      } else {
        not_caged_outside_since = -1.0;
      }
    }
    if ((object_pose.t - *scenario.scene.goal).norm() <= scenario.goal_tolerance) {
      result.success = true;
      result.time_to_goal = t;
      done = true;
    }
    if (result.escaped || t >= scenario.duration - 0.5 * dt) done = true;
  }

  void Step() {
    if (done) return;
    if (step % control_every == 0) {
      Control();
      AfterControl();
    }
    DriveRobots();
    if (scenario.adversary) DriveAdversary();
    world.Step(static_cast<float>(dt), 8, 3);
    ++step;
    RecordTruth();
    AfterPhysics();
  }

  SimResult Result() const {
    SimResult r = result;
    r.time = step * dt;
    r.steps = step;
    for (size_t i = 0; i < truth.size(); ++i) {
      RobotStats stats;
      stats.id = truth[i].id;
      stats.model = scenario.models[i].kind;
      for (int m = 0; m < 3; ++m) {
        stats.mode_share[m] =
            control_steps > 0 ? static_cast<double>(mode_steps[i][m]) / control_steps : 0.0;
      }
      stats.switches = switches[i];
      if (!std::isinf(scenario.noise.goal_range) && control_steps > 0) {
        stats.goal_seen = static_cast<double>(own_goal_steps[i]) / control_steps;
        stats.goal_shared = static_cast<double>(shared_goal_steps[i]) / control_steps;
      }
      r.robots.push_back(stats);
    }
    if (!r.success || r.closure_lost_steps > 0 || r.false_claim_steps > 0 || r.escaped)
      r.risks.push_back("failed");
    if (!std::isnan(r.min_margin) && r.min_margin < options.risk_margin)
      r.risks.push_back("margin");
    if (std::any_of(r.robots.begin(), r.robots.end(),
                    [](const RobotStats& s) { return s.goal_seen >= 0.0 && s.goal_seen < 0.5; })) {
      r.risks.push_back("goal");
    }
    return r;
  }
};

World::World(const Scenario& scenario, uint64_t seed, const SimOptions& options)
    : impl_(std::make_unique<Impl>(scenario, seed, options)) {}
World::~World() = default;
void World::Step() { impl_->Step(); }
bool World::ControlDue() const { return impl_->step % impl_->control_every == 0; }
void World::Command(size_t index, const Vec2& u, Mode mode, bool closure) {
  CORRAL_CHECK(index < impl_->external.size(), "a robot of the scene");
  impl_->external[index] = {u, mode, closure};
}
bool World::Done() const { return impl_->done; }
double World::time() const { return impl_->step * impl_->dt; }
SimResult World::Result() const { return impl_->Result(); }
Pose2 World::ObjectPose() const { return impl_->BodyPose(impl_->object); }
std::vector<Pose2> World::RobotPoses() const {
  std::vector<Pose2> poses;
  for (const Robot& r : impl_->truth) poses.push_back(r.pose);
  return poses;
}
const std::vector<Mode>& World::Modes() const { return impl_->modes; }

SimResult Simulate(const Scenario& scenario, uint64_t seed, const SimOptions& options,
                   const std::function<void(double)>& progress) {
  World world(scenario, seed, options);
  const auto start = std::chrono::steady_clock::now();
  int64_t steps = 0;
  while (!world.Done()) {
    world.Step();
    if (progress && ++steps % 500 == 0) progress(world.time());
  }
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  SimResult result = world.Result();
  result.steps_per_s = wall > 0.0 ? result.steps / wall : 0.0;
  return result;
}

TrialsSummary Summarize(const std::vector<SimResult>& results, uint64_t first_seed) {
  TrialsSummary s;
  s.trials = static_cast<int>(results.size());
  s.first_seed = first_seed;
  if (results.empty()) return s;
  s.name = results[0].name;
  s.min_margin = std::numeric_limits<double>::quiet_NaN();
  double time_sum = 0.0;
  s.robots = results[0].robots;
  for (RobotStats& r : s.robots) {
    r.mode_share = {0, 0, 0};
    r.switches = 0;
  }
  std::vector<int64_t> switch_sum(s.robots.size(), 0);
  for (const SimResult& r : results) {
    if (r.success) {
      ++s.successes;
      time_sum += r.time_to_goal;
      s.time_to_goal_max = std::max(s.time_to_goal_max, r.time_to_goal);
    }
    s.closure_lost_steps_worst = std::max(s.closure_lost_steps_worst, r.closure_lost_steps);
    s.closure_lost_trials += r.closure_lost_steps > 0;
    s.false_claim_steps_worst = std::max(s.false_claim_steps_worst, r.false_claim_steps);
    s.false_claim_trials += r.false_claim_steps > 0;
    s.escapes += r.escaped;
    s.max_contact_depth = std::max(s.max_contact_depth, r.max_contact_depth);
    if (!std::isnan(r.min_margin) && (std::isnan(s.min_margin) || r.min_margin < s.min_margin)) {
      s.min_margin = r.min_margin;
    }
    s.steps_per_s += r.steps_per_s / s.trials;
    for (size_t i = 0; i < s.robots.size() && i < r.robots.size(); ++i) {
      for (int m = 0; m < 3; ++m) s.robots[i].mode_share[m] += r.robots[i].mode_share[m] / s.trials;
      switch_sum[i] += r.robots[i].switches;
    }
  }
  for (size_t i = 0; i < s.robots.size(); ++i) s.robots[i].switches = switch_sum[i] / s.trials;
  s.success_rate = static_cast<double>(s.successes) / s.trials;
  if (s.successes > 0) s.time_to_goal_mean = time_sum / s.successes;
  return s;
}

}  // namespace corral
