// Tests of the down-looking mount: known answers for where the camera sits
// and which way its axes point, a proper rotation, and the yaw turning the
// camera about the vertical.
#include "corral/perception/mount.h"

#include <numbers>

#include <gtest/gtest.h>

namespace corral {
namespace {

TEST(DownLookingMount, LooksDownFromItsHeight) {
  const Eigen::Isometry3d m = DownLookingMount(0.45, 0.0);
  // A point 1 m along the optical axis lies on the floor's side, 0.55 m below it.
  EXPECT_TRUE((m * Eigen::Vector3d(0, 0, 1)).isApprox(Eigen::Vector3d(0, 0, -0.55)));
  EXPECT_TRUE(m.translation().isApprox(Eigen::Vector3d(0, 0, 0.45)));
  EXPECT_TRUE(m.linear().col(0).isApprox(Eigen::Vector3d::UnitX()));
  EXPECT_TRUE(m.linear().col(1).isApprox(-Eigen::Vector3d::UnitY()));
  EXPECT_NEAR(m.linear().determinant(), 1.0, 1e-12);
  const Eigen::Isometry3d turned = DownLookingMount(0.45, std::numbers::pi / 2);
  EXPECT_TRUE(turned.linear().col(0).isApprox(Eigen::Vector3d::UnitY()));
  EXPECT_TRUE(turned.linear().col(2).isApprox(-Eigen::Vector3d::UnitZ()));
  EXPECT_TRUE(turned.translation().isApprox(m.translation()));
}

}  // namespace
}  // namespace corral
