// Shared helpers for the control tests: random convex shapes and scenes, and
// the EXPECT_..._HOLD checks.
#pragma once

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "corral/control/closure.h"
#include "corral/control/geometry.h"

namespace corral::testing {

// A random convex polygon of exactly n vertices: angles sorted on a random
// ellipse around the origin, so the origin is inside.
inline ConvexPolygon RandomConvexPolygon(std::mt19937& rng, int n, double scale = 0.3) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  while (true) {
    const double a = scale * (0.6 + 0.8 * u(rng));
    const double b = scale * (0.6 + 0.8 * u(rng));
    const double rot = 2.0 * std::numbers::pi * u(rng);
    const Vec2 offset(0.2 * scale * (u(rng) - 0.5), 0.2 * scale * (u(rng) - 0.5));
    std::vector<double> angles(n);
    for (double& t : angles) t = 2.0 * std::numbers::pi * u(rng);
    std::sort(angles.begin(), angles.end());
    std::vector<Vec2> v;
    for (double t : angles)
      v.push_back(offset + Rotate(Vec2(a * std::cos(t), b * std::sin(t)), rot));
    if (auto hull = ConvexPolygon::Hull(v); hull && hull->size() == n &&
                                            hull->Area() > 1e-3 * scale * scale &&
                                            hull->Contains(Vec2::Zero())) {
      return *hull;
    }
  }
}

inline Footprint RandomFootprint(std::mt19937& rng) {
  std::uniform_int_distribution<int> kind(0, 2);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  switch (kind(rng)) {
    case 0:
      return Footprint::Point();
    case 1:
      return Footprint::Circle(0.02 + 0.08 * u(rng));
    default: {
      const double w = 0.04 + 0.08 * u(rng);
      const double h = 0.03 + 0.06 * u(rng);
      return Footprint::Polygon(
          *ConvexPolygon::Create({{w, -h}, {w, h}, {-w, h}, {-w, -h}}, nullptr));
    }
  }
}

struct RandomScene {
  ObjectModel object;
  Pose2 object_pose;
  std::vector<Robot> robots;
  RotationInterval interval;
};

// n robots spread around the object at a random stand-off, sometimes close
// enough to cage it, sometimes not; the object never overlaps a robot.
inline RandomScene MakeRandomScene(std::mt19937& rng, double max_half_width) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::uniform_int_distribution<int> m_dist(3, 10);
  std::uniform_int_distribution<int> n_dist(3, 10);
  const ConvexPolygon body = RandomConvexPolygon(rng, m_dist(rng));
  ObjectModel object(Footprint::Polygon(body));
  const Pose2 object_pose(u(rng) - 0.5, u(rng) - 0.5, 2.0 * std::numbers::pi * (u(rng) - 0.5));
  const double half = max_half_width * u(rng);
  RandomScene s{object, object_pose, {}, RotationInterval::Around(object_pose.theta, half)};
  const int n = n_dist(rng);
  const double reach = body.MaxRadius();
  const double standoff = reach * (0.9 + 0.9 * u(rng));
  const double phase = 2.0 * std::numbers::pi * u(rng);
  for (int i = 0; i < n; ++i) {
    const double a = phase + 2.0 * std::numbers::pi * (i + 0.35 * (u(rng) - 0.5)) / n;
    const double r = standoff * (0.9 + 0.25 * u(rng));
    Robot robot;
    robot.id = i + 1;
    robot.footprint = RandomFootprint(rng);
    robot.pose =
        Pose2(object_pose.t + r * Vec2(std::cos(a), std::sin(a)), 2.0 * std::numbers::pi * u(rng));
    // Keep the robot off the object: push it out along its ray.
    for (int k = 0; k < 20; ++k) {
      const RoundedConvex c = CObj(object, object_pose.theta, robot.footprint.At(robot.pose));
      if (c.SignedDistance(object_pose.t) >= 1e-3) break;
      robot.pose.t = object_pose.t + 1.1 * (robot.pose.t - object_pose.t);
    }
    s.robots.push_back(robot);
  }
  return s;
}

}  // namespace corral::testing

// Lemma 2 (eq. 14) and Lemma 1 (eq. 7): the pair constraint's gradient w.r.t.
// q_i is minus that w.r.t. q_k (checked by central differences), and the
// constraint robot k evaluates against i is the same number.
#define EXPECT_PAIR_LEMMAS_HOLD(object, d, radius, interval)                                       \
  do {                                                                                             \
    const corral::PairConstraint g_ik = corral::PointPairConstraint(object, d, radius, interval);  \
    const corral::PairConstraint g_ki =                                                            \
        corral::PointPairConstraint(object, -(d), radius, interval);                               \
    EXPECT_NEAR(g_ik.value, g_ki.value, 1e-9) << "Lemma 1: g seen from both robots";               \
    EXPECT_NEAR((g_ik.d_value_d_qi + g_ki.d_value_d_qi).norm(), 0.0, 1e-6) << "eq. (7)";           \
    const double h = 1e-6;                                                                         \
    for (int axis = 0; axis < 2; ++axis) {                                                         \
      corral::Vec2 step = corral::Vec2::Zero();                                                    \
      step[axis] = h;                                                                              \
      /* moving q_k by +step changes d by +step */                                                 \
      const double dk = (corral::PointPairConstraint(object, (d) + step, radius, interval).value - \
                         corral::PointPairConstraint(object, (d)-step, radius, interval).value) /  \
                        (2 * h);                                                                   \
      EXPECT_NEAR(dk, -g_ik.d_value_d_qi[axis], 1e-5) << "eq. (14), axis " << axis;                \
    }                                                                                              \
  } while (false)
