// The camera mount of our robots: an omnidirectional camera on the robot's
// vertical axis, looking down at the floor around it.
#pragma once

#include <Eigen/Geometry>

namespace corral {

// robot_from_camera for a camera on the robot's vertical axis, `height` [m]
// above the robot's origin, optical axis down (camera x along the robot's x
// at yaw 0, camera y along -y), turned by `yaw` [rad] about the vertical:
// translation (0, 0, height), rotation Rz(yaw) diag(1, -1, -1). This is the
// mount `corral render` uses at yaw 0, and the one a team file's
// camera_height and camera_yaw describe.
Eigen::Isometry3d DownLookingMount(double height, double yaw);

}  // namespace corral
