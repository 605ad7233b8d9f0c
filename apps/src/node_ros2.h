// `corral node`'s ROS 2 side (net/ros2.h's conventions): in namespace NS
// (default /robot<ID>) the command as geometry_msgs/Twist on NS/cmd_vel,
// the object as PoseWithCovarianceStamped on NS/object/pose and each
// neighbour j on NS/robot<j>/pose (all in frame `NS/base_link`: the robot
// at the estimate's stamp, REP 103 axes), the status as one
// DiagnosticStatus on /diagnostics (ROS 2's default QoS for all); a camera
// from a ROS 2 image topic and the robot's own velocity from a
// nav_msgs/Odometry topic (sensor-data QoS, which takes best-effort and
// reliable writers alike).
#pragma once

#include <chrono>
#include <map>
#include <memory>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "corral/net/entity.h"
#include "corral/net/ros2.h"
#include "corral/pipeline/frame_source.h"
#include "corral/pipeline/robot_pipeline.h"

namespace corral {

struct NodeRos2Options {
  int id = 0;
  std::vector<int> team;                   // every robot id, this one's too
  std::string ros_namespace;               // valid (net::ros2::IsValidName, root allowed)
  bool publish = false;                    // --ros2: the command, estimates and status
  std::optional<UnicycleLimits> unicycle;  // Twist as (v, omega) when set
  double control_period = 0.1;             // [s], a unicycle's tracking step
  std::optional<std::string> odom;         // the Odometry topic
};

class NodeRos2 {
 public:
  // Nothing, with the reason (the topic named), when a name is not a valid
  // ROS 2 name or DDS refuses an endpoint.
  static std::unique_ptr<NodeRos2> Create(const net::Participant& participant,
                                          const NodeRos2Options& options, std::string* error);
  NodeRos2(const NodeRos2&) = delete;
  NodeRos2& operator=(const NodeRos2&) = delete;

  // The frames of ROS 2 image topic `topic` (CompressedImage when it ends in
  // /compressed, else Image), each width x height (the camera's size), as a
  // FrameSource (MakeTopicSource). This object must outlive it.
  std::unique_ptr<FrameSource> OpenCamera(const net::Participant& participant,
                                          const std::string& topic, int width, int height,
                                          std::chrono::milliseconds timeout, std::string* error);

  // The newest odometry received within the last 0.5 s, if any; refused
  // samples are reported on `err` (the first of each reason) and counted.
  std::optional<BodyVelocity> Odometry(std::ostream& err);

  // Publishes the step's command, estimates and status (with --ros2).
  void Publish(const RobotStep& step, std::ostream& err);

  int odometry_used() const { return odometry_used_; }
  int odometry_refused() const { return odometry_refused_; }

 private:
  explicit NodeRos2(NodeRos2Options options) : options_(std::move(options)) {}

  NodeRos2Options options_;
  std::string base_frame_;
  std::optional<net::ros2::Writer<geometry_msgs_msg_dds__Twist_>> cmd_vel_;
  std::optional<net::ros2::Writer<geometry_msgs_msg_dds__PoseWithCovarianceStamped_>> object_;
  std::map<int, net::ros2::Writer<geometry_msgs_msg_dds__PoseWithCovarianceStamped_>> neighbours_;
  std::optional<net::ros2::Writer<diagnostic_msgs_msg_dds__DiagnosticArray_>> diagnostics_;
  std::optional<net::ros2::Reader<nav_msgs_msg_dds__Odometry_>> odom_;
  std::optional<net::ros2::Reader<sensor_msgs_msg_dds__Image_>> image_;
  std::optional<net::ros2::Reader<sensor_msgs_msg_dds__CompressedImage_>> compressed_;
  net::ros2::PoseMessage pose_message_;
  net::ros2::DiagnosticsMessage diagnostics_message_;
  UnicycleCommand tracked_;
  std::optional<BodyVelocity> odometry_;
  std::chrono::steady_clock::time_point odometry_at_;
  std::string last_odometry_error_;
  int odometry_used_ = 0, odometry_refused_ = 0;
};

}  // namespace corral
