// Synthetic detections from a known team and object, for the estimator's
// tests and benchmark: the true geometry projected into every camera, with
// Gaussian noise in each bearing's tangent plane.
#pragma once

#include <map>
#include <optional>
#include <random>
#include <vector>

#include "corral/control/geometry.h"
#include "corral/estimation/estimator.h"

namespace corral {

struct TeamTruth {
  std::map<int, Pose2> world_from_robot;
  std::optional<Pose2> world_from_object;
  // Constant body-frame velocities (vx, vy, omega) [m/s, m/s, rad/s]; a robot
  // absent here is at rest.
  std::map<int, Eigen::Vector3d> robot_velocity;
  Eigen::Vector3d object_velocity = Eigen::Vector3d::Zero();
  // When set, the object is this vertical prism (its footprint in the object
  // frame, from the floor up to object_height [m]) and hides the collars
  // behind it: a collar is not seen when the segment from the camera centre
  // to it passes through the prism.
  std::optional<ConvexPolygon> object_footprint;
  double object_height = 0.0;  // [m]
};

// The team dt [s] later (earlier when negative): every pose carried along
// the circle (or line) its constant body velocity drives it on.
TeamTruth Moved(const TeamTruth& truth, double dt);

struct SyntheticNoise {
  double bearing_sigma = 0.004;  // per tangent axis [rad]
  double range_sigma = 0.03;     // collar range [m]
  bool ranges = true;            // report collar ranges
  double max_range = 3.0;        // collars farther from the camera are not seen [m]
};

// What each robot of `truth` (ids in model.robots) sees at `stamp`: the
// collar of every other robot within max_range and not hidden by the
// object's prism (TeamTruth::object_footprint), and the 4 corners of every
// tag of model.object_tags whose face looks toward the camera (no other
// occlusion). Bearings b = normalize(b_true + E n), n ~ N(0, sigma^2 I_2),
// covariance sigma^2 (I - b b^T); ranges with N(0, range_sigma^2) added.
// rng == nullptr gives exact bearings (the covariance still says sigma).
std::vector<FrameDetections> SimulateDetections(const TeamModel& model, const TeamTruth& truth,
                                                Nanoseconds stamp, const SyntheticNoise& noise,
                                                std::mt19937_64* rng);

// The same with each robot's frame taken age[robot] [s] before `stamp` (0
// when absent), of the team Moved back by that age.
std::vector<FrameDetections> SimulateDetections(const TeamModel& model, const TeamTruth& truth,
                                                Nanoseconds stamp, const std::map<int, double>& age,
                                                const SyntheticNoise& noise, std::mt19937_64* rng);

}  // namespace corral
