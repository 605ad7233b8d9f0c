// The down-looking camera mount.
#include "corral/perception/mount.h"

namespace corral {

Eigen::Isometry3d DownLookingMount(double height, double yaw) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
               Eigen::Vector3d(1, -1, -1).asDiagonal();
  t.translation() = Eigen::Vector3d(0, 0, height);
  return t;
}

}  // namespace corral
