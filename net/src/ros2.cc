// ROS 2 names, QoS, endpoints and messages.
#include "corral/net/ros2.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>

#include <Eigen/Cholesky>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace corral::net::ros2 {
namespace {

char* Text(const std::string& s) { return const_cast<char*>(s.c_str()); }  // read while written

template <class Seq, class T>
void Point(Seq* seq, const T* data, size_t n) {
  seq->_buffer = const_cast<T*>(data);  // the sample is only read while written
  seq->_length = seq->_maximum = static_cast<uint32_t>(n);
  seq->_release = false;
}

std_msgs_msg_dds__Header_ Header(Nanoseconds stamp, const std::string& frame_id) {
  std_msgs_msg_dds__Header_ h{};
  h.stamp = ToTime(stamp);
  h.frame_id = Text(frame_id);
  return h;
}

// Row-major 6x6 over (x, y, z, rot x, rot y, rot z): the planar indices.
constexpr int kPlanar[3] = {0, 1, 5};

bool Finite(const double* v, size_t n) {
  return std::all_of(v, v + n, [](double x) { return std::isfinite(x); });
}

}  // namespace

bool IsValidName(std::string_view name, std::string* error, bool allow_root) {
  auto fail = [&](const std::string& why) {
    if (error) *error = "ROS name '" + std::string(name) + "': " + why;
    return false;
  };
  if (name.empty() || name[0] != '/') return fail("not absolute (must start with '/')");
  if (name == "/") return allow_root ? true : fail("the root namespace, not a topic");
  if (name.back() == '/') return fail("ends with '/'");
  bool token_start = true;
  for (size_t i = 1; i < name.size(); ++i) {
    const char c = name[i];
    if (c == '/') {
      if (token_start) return fail("empty token ('//')");
      token_start = true;
      continue;
    }
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_')) {
      return fail(std::string("character '") + c + "' (only A-Z, a-z, 0-9, _ and /)");
    }
    if (token_start && std::isdigit(static_cast<unsigned char>(c))) {
      return fail("a token starts with a digit");
    }
    token_start = false;
  }
  return true;
}

std::optional<std::string> DdsTopicName(std::string_view name, std::string* error) {
  if (!IsValidName(name, error)) return std::nullopt;
  return "rt" + std::string(name);
}

std::string DdsTypeName(std::string_view ros_type) {
  const size_t a = ros_type.find('/');
  const size_t b = a == std::string_view::npos ? a : ros_type.find('/', a + 1);
  if (b == std::string_view::npos || ros_type.find('/', b + 1) != std::string_view::npos ||
      a == 0 || b == a + 1 || b + 1 == ros_type.size()) {
    return std::string(ros_type);
  }
  return std::string(ros_type.substr(0, a)) +
         "::" + std::string(ros_type.substr(a + 1, b - a - 1)) +
         "::dds_::" + std::string(ros_type.substr(b + 1)) + "_";
}

std::string Join(std::string_view ns, std::string_view relative) {
  std::string out(ns);
  if (out.empty() || out.back() != '/') out += '/';
  return out + std::string(relative);
}

std::string FrameId(std::string_view ns, std::string_view frame) {
  while (!ns.empty() && ns.front() == '/') ns.remove_prefix(1);
  return ns.empty() ? std::string(frame) : std::string(ns) + "/" + std::string(frame);
}

Qos MakeQos(Profile profile) {
  Qos qos;
  const bool sensor = profile == Profile::kSensorData;
  dds_qset_reliability(qos.get(), sensor ? DDS_RELIABILITY_BEST_EFFORT : DDS_RELIABILITY_RELIABLE,
                       DDS_MSECS(100));
  dds_qset_durability(qos.get(), DDS_DURABILITY_VOLATILE);
  dds_qset_history(qos.get(), DDS_HISTORY_KEEP_LAST, sensor ? 5 : 10);
  dds_qset_deadline(qos.get(), DDS_INFINITY);
  dds_qset_lifespan(qos.get(), DDS_INFINITY);
  dds_qset_liveliness(qos.get(), DDS_LIVELINESS_AUTOMATIC, DDS_INFINITY);
  const dds_data_representation_id_t xcdr1 = DDS_DATA_REPRESENTATION_XCDR1;
  dds_qset_data_representation(qos.get(), 1, &xcdr1);
  return qos;
}

std::optional<Endpoint> Endpoint::Create(const Participant& participant,
                                         const dds_topic_descriptor_t* descriptor,
                                         const std::string& ros_name, Profile profile, bool writer,
                                         std::string* error) {
  const std::optional<std::string> dds_name = DdsTopicName(ros_name, error);
  if (!dds_name) return std::nullopt;
  // The topic keeps the default QoS, so one participant may hold readers and
  // writers of either profile on it; the endpoints carry the profile.
  const Qos qos = MakeQos(profile);
  const dds_entity_t t =
      dds_create_topic(participant.get(), descriptor, dds_name->c_str(), nullptr, nullptr);
  if (t < 0) {
    if (error) *error = DdsError("creating topic " + *dds_name, t);
    return std::nullopt;
  }
  Entity topic(t);
  const dds_entity_t e = writer ? dds_create_writer(participant.get(), t, qos.get(), nullptr)
                                : dds_create_reader(participant.get(), t, qos.get(), nullptr);
  if (e < 0) {
    if (error) {
      *error = DdsError(
          std::string("creating ") + (writer ? "writer" : "reader") + " of " + *dds_name, e);
    }
    return std::nullopt;
  }
  Entity endpoint(e);
  Entity condition;
  if (!writer) {
    const dds_entity_t c = dds_create_readcondition(e, DDS_ANY_STATE);
    if (c < 0) {
      if (error) *error = DdsError("creating read condition of " + *dds_name, c);
      return std::nullopt;
    }
    condition = Entity(c);
  }
  return Endpoint(std::move(topic), std::move(endpoint), std::move(condition), *dds_name);
}

int Endpoint::Matched() const {
  if (condition_) {
    dds_subscription_matched_status_t s;
    if (dds_get_subscription_matched_status(endpoint_.get(), &s) < 0) return -1;
    return static_cast<int>(s.current_count);
  }
  dds_publication_matched_status_t s;
  if (dds_get_publication_matched_status(endpoint_.get(), &s) < 0) return -1;
  return static_cast<int>(s.current_count);
}

builtin_interfaces_msg_dds__Time_ ToTime(Nanoseconds t) {
  constexpr int64_t kBillion = 1000000000;
  int64_t sec = t.count() / kBillion, ns = t.count() % kBillion;
  if (ns < 0) {
    ns += kBillion;
    --sec;
  }
  return {static_cast<int32_t>(sec), static_cast<uint32_t>(ns)};
}

std::optional<Nanoseconds> FromTime(const builtin_interfaces_msg_dds__Time_& t) {
  if (t.nanosec >= 1000000000u) return std::nullopt;
  return Nanoseconds(int64_t{t.sec} * 1000000000 + t.nanosec);
}

geometry_msgs_msg_dds__Twist_ MakeTwist(const ControllerOutput* output,
                                        const std::optional<UnicycleCommand>& unicycle) {
  geometry_msgs_msg_dds__Twist_ t{};
  if (!output) return t;
  if (unicycle) {
    t.linear.x = unicycle->v;
    t.angular.z = unicycle->omega;
  } else {
    t.linear.x = output->u.x();
    t.linear.y = output->u.y();
  }
  return t;
}

void PoseMessage::Assign(Nanoseconds stamp, const std::string& frame_id, const Pose2& pose,
                         const Eigen::Matrix3d& covariance) {
  frame_id_ = frame_id;
  sample_ = {};
  sample_.header = Header(stamp, frame_id_);
  geometry_msgs_msg_dds__Pose_& p = sample_.pose.pose;
  p.position.x = pose.t.x();
  p.position.y = pose.t.y();
  p.orientation.z = std::sin(pose.theta / 2);
  p.orientation.w = std::cos(pose.theta / 2);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c)
      sample_.pose.covariance[6 * kPlanar[r] + kPlanar[c]] = covariance(r, c);
  }
}

std::optional<std::pair<Pose2, Eigen::Matrix3d>> ReadPose(
    const geometry_msgs_msg_dds__PoseWithCovariance_& pose, std::string* error) {
  const auto& q = pose.pose.orientation;
  const double v[] = {
      pose.pose.position.x, pose.pose.position.y, pose.pose.position.z, q.x, q.y, q.z, q.w};
  if (!Finite(v, 7) || !Finite(pose.covariance, 36)) {
    *error = "pose: a number is not finite";
    return std::nullopt;
  }
  const double norm = std::sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w);
  if (std::abs(norm - 1) > 1e-6) {
    *error = "pose.orientation: not a unit quaternion (norm " + std::to_string(norm) + ")";
    return std::nullopt;
  }
  // |(x, y)| = sin(half the tilt of the z axis) for a rotation about any axis.
  if (std::hypot(q.x, q.y) > std::sin(0.5e-3)) {
    *error = "pose.orientation: turns about an axis other than z (not planar)";
    return std::nullopt;
  }
  Eigen::Matrix3d c;
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) c(r, k) = pose.covariance[6 * kPlanar[r] + kPlanar[k]];
  }
  return std::make_pair(
      Pose2(pose.pose.position.x, pose.pose.position.y, WrapAngle(2 * std::atan2(q.z, q.w))), c);
}

void DiagnosticsMessage::Assign(Nanoseconds stamp, const std::string& frame_id,
                                DiagnosticEntry entry) {
  frame_id_ = frame_id;
  entry_ = std::move(entry);
  values_.resize(entry_.values.size());
  for (size_t i = 0; i < values_.size(); ++i) {
    values_[i].key = Text(entry_.values[i].first);
    values_[i].value = Text(entry_.values[i].second);
  }
  status_ = {};
  status_.level = entry_.level;
  status_.name = Text(entry_.name);
  status_.message = Text(entry_.message);
  status_.hardware_id = Text(entry_.hardware_id);
  Point(&status_.values, values_.data(), values_.size());
  sample_ = {};
  sample_.header = Header(stamp, frame_id_);
  Point(&sample_.status, &status_, 1);
}

void ImageMessage::AssignRaw(Nanoseconds stamp, const std::string& frame_id,
                             const std::string& encoding, uint32_t width, uint32_t height,
                             uint32_t step, const std::vector<uint8_t>& data) {
  frame_id_ = frame_id;
  encoding_ = encoding;
  raw_ = {};
  raw_.header = Header(stamp, frame_id_);
  raw_.width = width;
  raw_.height = height;
  raw_.encoding = Text(encoding_);
  raw_.step = step;
  Point(&raw_.data, data.data(), data.size());
}

void ImageMessage::AssignCompressed(Nanoseconds stamp, const std::string& frame_id,
                                    const std::string& format, const std::vector<uint8_t>& data) {
  frame_id_ = frame_id;
  encoding_ = format;
  compressed_ = {};
  compressed_.header = Header(stamp, frame_id_);
  compressed_.format = Text(encoding_);
  Point(&compressed_.data, data.data(), data.size());
}

namespace {

std::optional<Nanoseconds> Stamp(const std_msgs_msg_dds__Header_& h, std::string* error) {
  const std::optional<Nanoseconds> t = FromTime(h.stamp);
  if (!t) *error = "header.stamp.nanosec: " + std::to_string(h.stamp.nanosec) + " >= 1e9";
  return t;
}

bool SizeIs(const cv::Mat& m, int width, int height, std::string* error) {
  if ((width == 0 && height == 0) || (m.cols == width && m.rows == height)) return true;
  *error = "size " + std::to_string(m.cols) + "x" + std::to_string(m.rows) + ", the camera's " +
           std::to_string(width) + "x" + std::to_string(height);
  return false;
}

}  // namespace

std::optional<DecodedImage> DecodeImage(const sensor_msgs_msg_dds__Image_& image, int width,
                                        int height, std::string* error) {
  DecodedImage out;
  const std::optional<Nanoseconds> stamp = Stamp(image.header, error);
  if (!stamp) return std::nullopt;
  out.stamp = *stamp;
  const std::string encoding = image.encoding ? image.encoding : "";
  int channels = 0;
  if (encoding == "mono8") channels = 1;
  if (encoding == "rgb8" || encoding == "bgr8") channels = 3;
  if (channels == 0) {
    *error = "encoding: '" + encoding + "' is not read (mono8, rgb8 or bgr8)";
    return std::nullopt;
  }
  constexpr uint32_t kMaxSide = 16384;
  if (image.width == 0 || image.height == 0 || image.width > kMaxSide || image.height > kMaxSide) {
    *error = "size " + std::to_string(image.width) + "x" + std::to_string(image.height) +
             " outside 1.." + std::to_string(kMaxSide);
    return std::nullopt;
  }
  const uint64_t row = uint64_t{image.width} * static_cast<uint64_t>(channels);
  if (image.step < row) {
    *error = "step: " + std::to_string(image.step) + " < width * " + std::to_string(channels) +
             " = " + std::to_string(row);
    return std::nullopt;
  }
  if (uint64_t{image.data._length} < uint64_t{image.step} * image.height) {
    *error = "data: " + std::to_string(image.data._length) +
             " bytes, height * step = " + std::to_string(uint64_t{image.step} * image.height);
    return std::nullopt;
  }
  const cv::Mat view(static_cast<int>(image.height), static_cast<int>(image.width),
                     channels == 1 ? CV_8UC1 : CV_8UC3, image.data._buffer, image.step);
  if (encoding == "mono8") {
    cv::cvtColor(view, out.bgr, cv::COLOR_GRAY2BGR);
  } else if (encoding == "rgb8") {
    cv::cvtColor(view, out.bgr, cv::COLOR_RGB2BGR);
  } else {
    out.bgr = view.clone();
  }
  if (!SizeIs(out.bgr, width, height, error)) return std::nullopt;
  return out;
}

std::optional<DecodedImage> DecodeImage(const sensor_msgs_msg_dds__CompressedImage_& image,
                                        int width, int height, std::string* error) {
  DecodedImage out;
  const std::optional<Nanoseconds> stamp = Stamp(image.header, error);
  if (!stamp) return std::nullopt;
  out.stamp = *stamp;
  std::string format = image.format ? image.format : "";
  // image_transport: "<encoding>; <png|jpeg> compressed <encoding>".
  if (const size_t semi = format.find(';'); semi != std::string::npos) {
    format = format.substr(semi + 1);
    format.erase(0, format.find_first_not_of(' '));
    format = format.substr(0, format.find(' '));
  }
  static const uint8_t kPng[] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  static const uint8_t kJpeg[] = {0xff, 0xd8, 0xff};
  const uint8_t* magic = nullptr;
  size_t magic_size = 0;
  if (format == "png") {
    magic = kPng;
    magic_size = sizeof(kPng);
  } else if (format == "jpeg" || format == "jpg") {
    magic = kJpeg;
    magic_size = sizeof(kJpeg);
  } else {
    *error =
        "format: '" + std::string(image.format ? image.format : "") + "' is not read (png or jpeg)";
    return std::nullopt;
  }
  if (image.data._length < magic_size || std::memcmp(image.data._buffer, magic, magic_size) != 0) {
    *error = "data: not a " + format + " file";
    return std::nullopt;
  }
  const cv::Mat bytes(1, static_cast<int>(image.data._length), CV_8UC1, image.data._buffer);
  out.bgr = cv::imdecode(bytes, cv::IMREAD_COLOR);
  if (out.bgr.empty()) {
    *error = "data: the " + format + " does not decode";
    return std::nullopt;
  }
  if (!SizeIs(out.bgr, width, height, error)) return std::nullopt;
  return out;
}

std::optional<BodyVelocity> ReadOdometry(const nav_msgs_msg_dds__Odometry_& odometry,
                                         std::string* error) {
  const auto& t = odometry.twist.twist;
  BodyVelocity v;
  v.twist << t.linear.x, t.linear.y, t.angular.z;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      v.covariance(r, c) = odometry.twist.covariance[6 * kPlanar[r] + kPlanar[c]];
    }
  }
  if (!v.twist.allFinite() || !v.covariance.allFinite()) {
    *error = "twist: a number is not finite";
    return std::nullopt;
  }
  if (v.covariance.isZero(0)) {
    v.covariance = kDefaultOdometrySigma.cwiseAbs2().asDiagonal();
    return v;
  }
  if (!v.covariance.isApprox(v.covariance.transpose(), 1e-9) ||
      v.covariance.llt().info() != Eigen::Success) {
    *error = "twist.covariance: the (x, y, yaw) block is not symmetric positive definite";
    return std::nullopt;
  }
  return v;
}

void OdometryMessage::Assign(Nanoseconds stamp, const std::string& frame_id,
                             const std::string& child_frame_id, const BodyVelocity& velocity) {
  frame_id_ = frame_id;
  child_frame_id_ = child_frame_id;
  sample_ = {};
  sample_.header = Header(stamp, frame_id_);
  sample_.child_frame_id = Text(child_frame_id_);
  sample_.pose.pose.orientation.w = 1;
  sample_.twist.twist.linear.x = velocity.twist(0);
  sample_.twist.twist.linear.y = velocity.twist(1);
  sample_.twist.twist.angular.z = velocity.twist(2);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      sample_.twist.covariance[6 * kPlanar[r] + kPlanar[c]] = velocity.covariance(r, c);
    }
  }
}

}  // namespace corral::net::ros2
