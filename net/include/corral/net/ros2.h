// ROS 2 on the wire without ROS: the messages of ros2_msgs.idl on the topics,
// type names and QoS that rmw_cyclonedds uses, so ROS 2 nodes on the same
// DDS domain exchange them with Corral as with one another. A ROS name
// `/robot3/cmd_vel` is the DDS topic `rt/robot3/cmd_vel`; a ROS type
// `geometry_msgs/msg/Twist` the DDS type `geometry_msgs::msg::dds_::Twist_`;
// samples are XCDR1 (plain CDR), unkeyed. Frames follow REP 103 (x forward,
// y left, z up; metres, radians) and REP 105 (`<ns>/base_link` a robot's
// body frame), frame ids without the leading '/' as tf2 wants them.
#pragma once

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <dds/dds.h>
#include <opencv2/core/mat.hpp>

#include "corral/control/controller.h"
#include "corral/estimation/estimator.h"
#include "corral/net/entity.h"
#include "corral/net/qos.h"
#include "ros2_msgs.h"

namespace corral::net::ros2 {

// ---- Names ----

// True for a fully qualified ROS 2 name: '/' then tokens of [A-Za-z0-9_]
// parted by single '/', none starting with a digit, no trailing '/'
// (`/` alone is the root namespace, valid only when `allow_root`). False
// with the name quoted and the reason in *error.
bool IsValidName(std::string_view name, std::string* error, bool allow_root = false);

// "rt" + name: the DDS topic rmw_cyclonedds gives ROS topic `name`.
// Nothing, with the reason, for a name IsValidName refuses.
std::optional<std::string> DdsTopicName(std::string_view name, std::string* error);

// "pkg/msg/Name" -> "pkg::msg::dds_::Name_"; the input unchanged when it is
// not of that form.
std::string DdsTypeName(std::string_view ros_type);

// `ns` + "/" + relative name (the root namespace "/" gives "/" + name).
std::string Join(std::string_view ns, std::string_view relative);

// The tf2 frame id of `frame` in namespace `ns`: "robot3/base_link" for
// ("/robot3", "base_link"); `frame` alone in the root namespace.
std::string FrameId(std::string_view ns, std::string_view frame);

// ---- QoS ----

// ROS 2's profiles (rmw_qos_profile_sensor_data and _default): best effort,
// keep last 5 / reliable, keep last 10; both volatile, automatic liveliness
// with an infinite lease, no deadline, no lifespan, XCDR1. A best-effort
// reader matches writers of either profile.
enum class Profile { kSensorData, kDefault };
Qos MakeQos(Profile profile);

// ---- Types ----

template <class T>
struct Traits;

#define CORRAL_ROS2_TYPE(Type, ros_type)                                       \
  template <>                                                                  \
  struct Traits<Type> {                                                        \
    static const dds_topic_descriptor_t* Descriptor() { return &Type##_desc; } \
    static constexpr const char* kRosType = ros_type;                          \
  }
CORRAL_ROS2_TYPE(geometry_msgs_msg_dds__Twist_, "geometry_msgs/msg/Twist");
CORRAL_ROS2_TYPE(geometry_msgs_msg_dds__TwistStamped_, "geometry_msgs/msg/TwistStamped");
CORRAL_ROS2_TYPE(geometry_msgs_msg_dds__PoseWithCovarianceStamped_,
                 "geometry_msgs/msg/PoseWithCovarianceStamped");
CORRAL_ROS2_TYPE(geometry_msgs_msg_dds__PoseArray_, "geometry_msgs/msg/PoseArray");
CORRAL_ROS2_TYPE(sensor_msgs_msg_dds__Image_, "sensor_msgs/msg/Image");
CORRAL_ROS2_TYPE(sensor_msgs_msg_dds__CompressedImage_, "sensor_msgs/msg/CompressedImage");
CORRAL_ROS2_TYPE(sensor_msgs_msg_dds__CameraInfo_, "sensor_msgs/msg/CameraInfo");
CORRAL_ROS2_TYPE(nav_msgs_msg_dds__Odometry_, "nav_msgs/msg/Odometry");
CORRAL_ROS2_TYPE(diagnostic_msgs_msg_dds__DiagnosticArray_, "diagnostic_msgs/msg/DiagnosticArray");
#undef CORRAL_ROS2_TYPE

// A ROS 2 topic's DDS topic and one writer or reader on it.
class Endpoint {
 public:
  // Nothing, with the reason (naming the ROS topic), for an invalid name or
  // when DDS refuses. A reader gets a read condition for WaitSet::Attach.
  static std::optional<Endpoint> Create(const Participant& participant,
                                        const dds_topic_descriptor_t* descriptor,
                                        const std::string& ros_name, Profile profile, bool writer,
                                        std::string* error);
  dds_entity_t get() const { return endpoint_.get(); }
  dds_entity_t condition() const { return condition_.get(); }
  const std::string& name() const { return name_; }
  // Matched readers (of a writer) or writers (of a reader); -1 on error.
  int Matched() const;

 private:
  Endpoint(Entity topic, Entity endpoint, Entity condition, std::string name)
      : topic_(std::move(topic)),
        endpoint_(std::move(endpoint)),
        condition_(std::move(condition)),
        name_(std::move(name)) {}
  Entity topic_;
  Entity endpoint_;
  Entity condition_;  // a reader's, a child of endpoint_: deleted first
  std::string name_;
};

template <class T>
class Writer {
 public:
  static std::optional<Writer> Create(const Participant& participant, const std::string& ros_name,
                                      Profile profile, std::string* error) {
    auto e = Endpoint::Create(participant, Traits<T>::Descriptor(), ros_name, profile, true, error);
    if (!e) return std::nullopt;
    return Writer(std::move(*e));
  }
  bool Write(const T& sample, std::string* error = nullptr) const {
    const dds_return_t ret = dds_write(endpoint_.get(), &sample);
    if (ret < 0) {
      if (error) *error = DdsError("writing " + endpoint_.name(), ret);
      return false;
    }
    return true;
  }
  int MatchedReaders() const { return endpoint_.Matched(); }
  const std::string& name() const { return endpoint_.name(); }

 private:
  explicit Writer(Endpoint e) : endpoint_(std::move(e)) {}
  Endpoint endpoint_;
};

template <class T>
class Reader {
 public:
  static std::optional<Reader> Create(const Participant& participant, const std::string& ros_name,
                                      Profile profile, std::string* error) {
    auto e =
        Endpoint::Create(participant, Traits<T>::Descriptor(), ros_name, profile, false, error);
    if (!e) return std::nullopt;
    return Reader(std::move(*e));
  }
  // Takes up to `max` samples and calls on_sample(const T&) for each valid
  // one, oldest first (state changes, e.g. a writer gone, are taken too and
  // skipped). The number of valid samples, or -1 with *error.
  template <class F>
  int Take(F&& on_sample, int max = 16, std::string* error = nullptr) const {
    int total = 0, valid = 0;
    while (total < max) {
      void* samples[1] = {};
      dds_sample_info_t info;
      const dds_return_t n = dds_take(endpoint_.get(), samples, &info, 1, 1);
      if (n < 0) {
        if (error) *error = DdsError("taking " + endpoint_.name(), n);
        return -1;
      }
      if (n == 0) break;
      if (info.valid_data) {
        on_sample(*static_cast<const T*>(samples[0]));
        ++valid;
      }
      dds_return_loan(endpoint_.get(), samples, n);
      ++total;
    }
    return valid;
  }
  int MatchedWriters() const { return endpoint_.Matched(); }
  dds_entity_t get() const { return endpoint_.get(); }
  dds_entity_t condition() const { return endpoint_.condition(); }
  const std::string& name() const { return endpoint_.name(); }

 private:
  explicit Reader(Endpoint e) : endpoint_(std::move(e)) {}
  Endpoint endpoint_;
};

// ---- Messages ----

// builtin_interfaces/Time of a stamp [ns since the epoch]: whole seconds
// rounded down and the nanoseconds after them.
builtin_interfaces_msg_dds__Time_ ToTime(Nanoseconds t);
// Nothing for nanosec >= 1e9.
std::optional<Nanoseconds> FromTime(const builtin_interfaces_msg_dds__Time_& t);

// The command as geometry_msgs/Twist in the robot's body frame: a holonomic
// robot's u as (linear.x, linear.y) [m/s]; a unicycle's (v, omega) as
// (linear.x, angular.z) [m/s, rad/s]. Zero without an output.
geometry_msgs_msg_dds__Twist_ MakeTwist(const ControllerOutput* output,
                                        const std::optional<UnicycleCommand>& unicycle);

// A planar pose (x, y, theta) with its 3x3 covariance of (x, y, theta) as
// PoseWithCovarianceStamped: z = 0, the rotation about z by theta, and the
// 6x6 covariance over (x, y, z, rot x, rot y, rot z) with the planar
// entries at (0, 1, 5) and zero elsewhere (z, roll and pitch are fixed by
// the floor). The sample points into this object.
class PoseMessage {
 public:
  PoseMessage() = default;
  PoseMessage(const PoseMessage&) = delete;
  PoseMessage& operator=(const PoseMessage&) = delete;
  void Assign(Nanoseconds stamp, const std::string& frame_id, const Pose2& pose,
              const Eigen::Matrix3d& covariance);
  const geometry_msgs_msg_dds__PoseWithCovarianceStamped_& sample() const { return sample_; }

 private:
  geometry_msgs_msg_dds__PoseWithCovarianceStamped_ sample_{};
  std::string frame_id_;
};

// The planar pose and (x, y, theta) covariance of a PoseWithCovariance.
// Nothing, with the reason, for a non-finite number, a quaternion that is
// not unit within 1e-6 or that turns about an axis other than z (roll or
// pitch over 1e-3 rad).
std::optional<std::pair<Pose2, Eigen::Matrix3d>> ReadPose(
    const geometry_msgs_msg_dds__PoseWithCovariance_& pose, std::string* error);

// One diagnostic_msgs/DiagnosticStatus in a DiagnosticArray. The sample
// points into this object.
struct DiagnosticEntry {
  uint8_t level = diagnostic_msgs_msg_dds__DiagnosticStatus_Constants_OK;
  std::string name;         // e.g. "corral: robot3"
  std::string message;      // one line
  std::string hardware_id;  // e.g. "robot3"
  std::vector<std::pair<std::string, std::string>> values;
};
class DiagnosticsMessage {
 public:
  DiagnosticsMessage() = default;
  DiagnosticsMessage(const DiagnosticsMessage&) = delete;
  DiagnosticsMessage& operator=(const DiagnosticsMessage&) = delete;
  void Assign(Nanoseconds stamp, const std::string& frame_id, DiagnosticEntry entry);
  const diagnostic_msgs_msg_dds__DiagnosticArray_& sample() const { return sample_; }

 private:
  diagnostic_msgs_msg_dds__DiagnosticArray_ sample_{};
  std::string frame_id_;
  DiagnosticEntry entry_;
  diagnostic_msgs_msg_dds__DiagnosticStatus_ status_{};
  std::vector<diagnostic_msgs_msg_dds__KeyValue_> values_;
};

// sensor_msgs/Image of 8-bit pixels (`encoding` mono8, rgb8 or bgr8, rows
// of `step` bytes) or sensor_msgs/CompressedImage (`format` png or jpeg).
// The samples point into this object and into `data`.
class ImageMessage {
 public:
  ImageMessage() = default;
  ImageMessage(const ImageMessage&) = delete;
  ImageMessage& operator=(const ImageMessage&) = delete;
  void AssignRaw(Nanoseconds stamp, const std::string& frame_id, const std::string& encoding,
                 uint32_t width, uint32_t height, uint32_t step, const std::vector<uint8_t>& data);
  void AssignCompressed(Nanoseconds stamp, const std::string& frame_id, const std::string& format,
                        const std::vector<uint8_t>& data);
  const sensor_msgs_msg_dds__Image_& raw() const { return raw_; }
  const sensor_msgs_msg_dds__CompressedImage_& compressed() const { return compressed_; }

 private:
  sensor_msgs_msg_dds__Image_ raw_{};
  sensor_msgs_msg_dds__CompressedImage_ compressed_{};
  std::string frame_id_, encoding_;
};

// A received image as 8-bit BGR with its header's stamp. Image: mono8,
// rgb8, bgr8 (other encodings refused, by name), step at least the row's
// bytes, data at least height * step; CompressedImage: format "png",
// "jpeg" or "jpg", or image_transport's "<encoding>; png compressed ..." /
// "...; jpeg compressed ...", the bytes of that format. Nothing, with the
// field and reason, otherwise or when the size is not width x height
// (either 0: any size).
struct DecodedImage {
  Nanoseconds stamp{0};
  cv::Mat bgr;
};
std::optional<DecodedImage> DecodeImage(const sensor_msgs_msg_dds__Image_& image, int width,
                                        int height, std::string* error);
std::optional<DecodedImage> DecodeImage(const sensor_msgs_msg_dds__CompressedImage_& image,
                                        int width, int height, std::string* error);

// nav_msgs/Odometry's twist (body frame, child_frame_id) as the planar
// (vx, vy, omega) with its covariance from the 6x6 at (0, 1, 5). A
// covariance of all zeros (many drivers leave it so) becomes the diagonal
// of kDefaultOdometrySigma squared. Nothing, with the reason, for a non-finite
// number or a covariance that is not symmetric positive definite.
inline const Eigen::Vector3d kDefaultOdometrySigma{0.05, 0.05, 0.1};  // [m/s, m/s, rad/s]
std::optional<BodyVelocity> ReadOdometry(const nav_msgs_msg_dds__Odometry_& odometry,
                                         std::string* error);

// Odometry of a body velocity (for tests and drivers): pose identity in
// `frame_id`, twist in `child_frame_id`. The sample points into this object.
class OdometryMessage {
 public:
  OdometryMessage() = default;
  OdometryMessage(const OdometryMessage&) = delete;
  OdometryMessage& operator=(const OdometryMessage&) = delete;
  void Assign(Nanoseconds stamp, const std::string& frame_id, const std::string& child_frame_id,
              const BodyVelocity& velocity);
  const nav_msgs_msg_dds__Odometry_& sample() const { return sample_; }

 private:
  nav_msgs_msg_dds__Odometry_ sample_{};
  std::string frame_id_, child_frame_id_;
};

}  // namespace corral::net::ros2
