// What one robot's eyes report of one camera frame: bearings (unit rays in the
// camera frame) toward the object's tags, the neighbours' collars and the goal
// marker, with covariance and the pixels for drawing. The estimator and the
// DDS layer consume this type.
#pragma once

#include <chrono>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace corral {

struct Detection {
  enum class Kind { kTag, kCollar, kGoal };
  Kind kind = Kind::kTag;
  // Tag id for a tag, robot id for a collar, 0 for the goal.
  int target = 0;
  std::string family;  // AprilTag family (tags only), e.g. "tag36h11"
  // A tag's 4 corners in the AprilTag library's order (apriltag_detection_t::p,
  // counter-clockwise as a person sees the tag); one centre for a collar or
  // the goal. Original-image pixels, the centre of pixel (u, v) at (u, v).
  std::vector<Eigen::Vector2d> pixels;
  // Unit bearing in the camera frame of each pixel, same order.
  std::vector<Eigen::Vector3d> bearings;
  // Covariance of each bearing [rad^2]: rank 2, in the plane orthogonal to it.
  std::vector<Eigen::Matrix3d> bearing_covariances;
  // Collars: horizontal distance from the camera centre to the seen robot's
  // vertical axis [m], from the collar's known height and the camera's mount
  // (T_BS); the goal: to the marker's centre on the floor.
  std::optional<double> range;
  std::optional<double> range_sigma;  // [m]
  // Detector confidence: a tag's decision margin, a blob's pixel count.
  double quality = 0;
};

// One camera frame's detections.
struct FrameDetections {
  std::chrono::nanoseconds stamp{0};  // the frame's
  int observer = 0;                   // robot id of the camera's robot
  std::vector<Detection> detections;
};

}  // namespace corral
