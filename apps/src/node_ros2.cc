// `corral node`'s ROS 2 topics.
#include "node_ros2.h"

#include <sstream>

namespace corral {
namespace {

using namespace net::ros2;

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

std::string Number(double x) {
  std::ostringstream o;
  o.precision(6);
  o << x;
  return o.str();
}

std::string Ids(const std::vector<int>& ids) {
  std::string s;
  for (int id : ids) s += (s.empty() ? "" : " ") + std::to_string(id);
  return s;
}

// A poll of reader's newest sample, decoded as a width x height frame;
// reader must outlive it.
template <typename Image>
FramePoll PollFrames(const Reader<Image>& reader, int width, int height) {
  return [&reader, width, height](std::string* why) {
    std::optional<TopicFrame> f;
    reader.Take(
        [&](const Image& s) {
          if (auto d = DecodeImage(s, width, height, why)) f = TopicFrame{d->stamp, d->bgr};
        },
        1, why);
    return f;
  };
}

}  // namespace

std::unique_ptr<NodeRos2> NodeRos2::Create(const net::Participant& participant,
                                           const NodeRos2Options& options, std::string* error) {
  std::unique_ptr<NodeRos2> n(new NodeRos2(options));
  const std::string& ns = options.ros_namespace;
  n->base_frame_ = FrameId(ns, "base_link");
  if (options.publish) {
    n->cmd_vel_ = Writer<geometry_msgs_msg_dds__Twist_>::Create(participant, Join(ns, "cmd_vel"),
                                                                Profile::kDefault, error);
    if (!n->cmd_vel_) return nullptr;
    n->object_ = Writer<geometry_msgs_msg_dds__PoseWithCovarianceStamped_>::Create(
        participant, Join(ns, "object/pose"), Profile::kDefault, error);
    if (!n->object_) return nullptr;
    for (int id : options.team) {
      if (id == options.id) continue;
      auto w = Writer<geometry_msgs_msg_dds__PoseWithCovarianceStamped_>::Create(
          participant, Join(ns, "robot" + std::to_string(id) + "/pose"), Profile::kDefault, error);
      if (!w) return nullptr;
      n->neighbours_.emplace(id, std::move(*w));
    }
    n->diagnostics_ = Writer<diagnostic_msgs_msg_dds__DiagnosticArray_>::Create(
        participant, "/diagnostics", Profile::kDefault, error);
    if (!n->diagnostics_) return nullptr;
  }
  if (options.odom) {
    n->odom_ = Reader<nav_msgs_msg_dds__Odometry_>::Create(participant, *options.odom,
                                                           Profile::kSensorData, error);
    if (!n->odom_) return nullptr;
  }
  return n;
}

std::unique_ptr<FrameSource> NodeRos2::OpenCamera(const net::Participant& participant,
                                                  const std::string& topic, int width, int height,
                                                  std::chrono::milliseconds timeout,
                                                  std::string* error) {
  FramePoll poll;
  if (EndsWith(topic, "/compressed")) {
    compressed_ = Reader<sensor_msgs_msg_dds__CompressedImage_>::Create(
        participant, topic, Profile::kSensorData, error);
    if (!compressed_) return nullptr;
    poll = PollFrames(*compressed_, width, height);
  } else {
    image_ = Reader<sensor_msgs_msg_dds__Image_>::Create(participant, topic, Profile::kSensorData,
                                                         error);
    if (!image_) return nullptr;
    poll = PollFrames(*image_, width, height);
  }
  return MakeTopicSource(topic, std::move(poll), timeout);
}

std::optional<BodyVelocity> NodeRos2::Odometry(std::ostream& err) {
  if (!odom_) return std::nullopt;
  std::string error;
  odom_->Take([&](const nav_msgs_msg_dds__Odometry_& s) {
    std::string why;
    if (std::optional<BodyVelocity> v = ReadOdometry(s, &why)) {
      odometry_ = v;
      odometry_at_ = std::chrono::steady_clock::now();
      return;
    }
    ++odometry_refused_;
    if (why != last_odometry_error_) err << odom_->name() << ": " << why << "\n";
    last_odometry_error_ = why;
  });
  if (!odometry_ ||
      std::chrono::steady_clock::now() - odometry_at_ > std::chrono::milliseconds(500)) {
    return std::nullopt;
  }
  ++odometry_used_;
  return odometry_;
}

void NodeRos2::Publish(const RobotStep& step, std::ostream& err) {
  if (!options_.publish) return;
  std::string error;
  const ControllerOutput* u = step.control ? &*step.control : nullptr;
  std::optional<UnicycleCommand> unicycle;
  if (options_.unicycle && u) {
    tracked_ = TrackVelocity(Pose2(), u->u, tracked_, options_.control_period, *options_.unicycle);
    unicycle = tracked_;
  } else if (options_.unicycle) {
    tracked_ = {};
  }
  bool ok = cmd_vel_->Write(MakeTwist(u, unicycle), &error);
  const TeamEstimate& e = step.estimate;
  if (ok && e.object && e.object_fresh) {
    pose_message_.Assign(e.stamp, base_frame_, Pose2(e.object->position, e.object->theta),
                         e.object_covariance);
    ok = object_->Write(pose_message_.sample(), &error);
  }
  for (const NeighbourEstimate& n : e.neighbours) {
    const auto w = neighbours_.find(n.estimate.robot.id);
    if (!ok || w == neighbours_.end()) continue;
    pose_message_.Assign(e.stamp, base_frame_, n.estimate.robot.pose, n.estimate.covariance);
    ok = w->second.Write(pose_message_.sample(), &error);
  }
  DiagnosticEntry d;
  d.name = "corral: robot" + std::to_string(options_.id);
  d.hardware_id = "robot" + std::to_string(options_.id);
  const char* mode = u ? ToString(u->mode) : "Stopped";
  d.message = mode;
  if (!u) {
    d.level = diagnostic_msgs_msg_dds__DiagnosticStatus_Constants_WARN;
    d.message += step.stopped_for_lost      ? ": a lost neighbour, no closure without it"
                 : step.stopped_for_unheard ? ": closure found with neighbours never heard from"
                                            : ": no object estimate yet";
  } else if (u->closure_achieved) {
    d.message += ", closure";
  }
  d.values = {{"mode", mode},
              {"closure", u && u->closure_achieved ? "true" : "false"},
              {"goal", ToString(step.goal_source)},
              {"object", e.object ? (e.object_fresh ? "fresh" : "held") : "none"},
              {"neighbours", std::to_string(e.neighbours.size())},
              {"unheard", Ids(step.unheard)}};
  if (u) {
    d.values.emplace_back("left", std::to_string(u->left_id));
    d.values.emplace_back("left_margin_m", Number(u->closure.left.value));
    d.values.emplace_back("right", std::to_string(u->right_id));
    d.values.emplace_back("right_margin_m", Number(u->closure.right.value));
    d.values.emplace_back("blocked_by", std::to_string(u->blocked_by));
  }
  diagnostics_message_.Assign(step.stamp, "", std::move(d));
  if (ok) ok = diagnostics_->Write(diagnostics_message_.sample(), &error);
  if (!ok) err << "publishing for ROS 2: " << error << "\n";
}

}  // namespace corral
