// Tests of the mount estimate: exact recovery without noise, consistency of
// the standard deviations with noise, and bad input.
#include "corral/calib/extrinsics.h"

#include <numbers>
#include <random>

#include <gtest/gtest.h>

#include "corral/perception/mount.h"

namespace corral {
namespace {

Camera Omni() {
  UnifiedCamera<double>::Params p;
  p << 1.0, 240, 241, 319.5, 239.5, -0.02, 0.003, 1e-4, -2e-4;
  return {UnifiedCamera<double>(p), 640, 480};
}

// A 6 x 9 checkerboard (4 cm) lying on the floor, centred at `at` [m] in the
// robot frame and turned by `turn`, seen through the true mount.
MountView FloorBoard(const Camera& camera, const Eigen::Isometry3d& robot_from_camera,
                     const Eigen::Vector2d& at, double turn, double noise_px, std::mt19937& rng) {
  std::normal_distribution<double> noise(0.0, noise_px);
  MountView v;
  for (int r = 0; r < 9; ++r) {
    for (int c = 0; c < 6; ++c) {
      const Eigen::Vector2d local((c - 2.5) * 0.04, (r - 4) * 0.04);
      const Eigen::Vector2d xy = at + Eigen::Rotation2Dd(turn) * local;
      const Eigen::Vector3d p(xy.x(), xy.y(), 0.0);
      Eigen::Vector2d px;
      if (!camera.Project(robot_from_camera.inverse() * p, &px)) continue;
      v.points_in_robot.push_back(p);
      v.corners_px.push_back(px + Eigen::Vector2d(noise(rng), noise(rng)));
    }
  }
  return v;
}

std::vector<MountView> Views(const Camera& camera, double height, double yaw, double noise,
                             unsigned seed) {
  std::mt19937 rng(seed);
  const Eigen::Isometry3d mount = DownLookingMount(height, yaw);
  std::vector<MountView> views;
  for (int k = 0; k < 3; ++k) {
    const double a = 2.0 * std::numbers::pi * k / 3 + 0.2;
    views.push_back(
        FloorBoard(camera, mount, 0.7 * Eigen::Vector2d(std::cos(a), std::sin(a)), a, noise, rng));
  }
  return views;
}

TEST(EstimateMount, RecoversTheMountWithoutNoise) {
  const Camera camera = Omni();
  for (double yaw : {0.0, 0.3, -2.0, 3.1}) {
    std::string error;
    const auto m = EstimateMount(camera, Views(camera, 0.45, yaw, 0.0, 1), 0.3, &error);
    ASSERT_TRUE(m) << error;
    EXPECT_NEAR(m->height, 0.45, 1e-6) << "yaw " << yaw;
    EXPECT_NEAR(std::remainder(m->yaw - yaw, 2 * std::numbers::pi), 0.0, 1e-6);
    EXPECT_LT(m->rms_px, 1e-4);
  }
}

TEST(EstimateMount, StandardDeviationsAreConsistentWithTheNoise) {
  const Camera camera = Omni();
  int within = 0;
  const int trials = 20;
  for (int t = 0; t < trials; ++t) {
    std::string error;
    const auto m = EstimateMount(camera, Views(camera, 0.4, 0.7, 0.3, 10 + t), 0.3, &error);
    ASSERT_TRUE(m) << error;
    EXPECT_GT(m->height_stddev, 0.0);
    EXPECT_LT(m->height_stddev, 0.005);
    EXPECT_LT(m->yaw_stddev, 0.005);
    EXPECT_NEAR(m->rms_px, 0.3 * std::sqrt(2.0), 0.06);  // per corner, both axes
    within += std::abs(m->height - 0.4) < 3 * m->height_stddev &&
              std::abs(m->yaw - 0.7) < 3 * m->yaw_stddev;
  }
  EXPECT_GE(within, trials - 2);  // 3 sigma holds in (nearly) every trial
}

TEST(EstimateMount, RefusesTooFewCorners) {
  std::string error;
  MountView v;
  v.corners_px = {{1, 2}, {3, 4}};
  v.points_in_robot = {{1, 0, 0}, {0, 1, 0}};
  EXPECT_FALSE(EstimateMount(Omni(), {v}, 0.4, &error));
  EXPECT_NE(error.find("at least 4"), std::string::npos) << error;
  v.points_in_robot.pop_back();
  EXPECT_FALSE(EstimateMount(Omni(), {v}, 0.4, &error));
}

}  // namespace
}  // namespace corral
