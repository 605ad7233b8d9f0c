// The ROS 2 messages a Corral MCAP file carries (docs/design.md, Formats), encoded as
// rosbag2 stores them: little-endian XCDR1 (plain CDR) behind the 4-byte
// encapsulation header 0x00 0x01 0x00 0x00, every primitive aligned to its
// size counted from the byte after that header, strings as a uint32 length
// that includes the terminating NUL, sequences as a uint32 count. Each type
// also gives its rosbag2 schema: its name (`pkg/msg/Name`) and its
// `ros2msg` definition text with every dependency appended after a line of
// 80 '=' and `MSG: pkg/Name`, as rosbag2 writes it.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "corral/base/time.h"

namespace corral::ros2 {

// builtin_interfaces/msg/Time.
struct Time {
  int32_t sec = 0;
  uint32_t nanosec = 0;  // [0, 1e9)
};
// t [ns] as seconds rounded down and the nanoseconds after them.
Time ToTime(Nanoseconds t);
Nanoseconds FromTime(const Time& t);

// std_msgs/msg/Header.
struct Header {
  Time stamp;
  std::string frame_id;
};

// sensor_msgs/msg/CompressedImage: format "png" or "jpeg" (image_transport
// writes "<encoding>; png compressed <encoding>"), data the file's bytes.
struct CompressedImage {
  static constexpr char kName[] = "sensor_msgs/msg/CompressedImage";
  Header header;
  std::string format;
  std::vector<uint8_t> data;
};

// sensor_msgs/msg/Image: rows of `step` bytes, `encoding` as in
// sensor_msgs/image_encodings.hpp (mono8, rgb8, bgr8, ...).
struct Image {
  static constexpr char kName[] = "sensor_msgs/msg/Image";
  Header header;
  uint32_t height = 0;
  uint32_t width = 0;
  std::string encoding;
  uint8_t is_bigendian = 0;
  uint32_t step = 0;  // [bytes per row]
  std::vector<uint8_t> data;
};

// sensor_msgs/msg/RegionOfInterest.
struct RegionOfInterest {
  uint32_t x_offset = 0;
  uint32_t y_offset = 0;
  uint32_t height = 0;
  uint32_t width = 0;
  bool do_rectify = false;
};

// sensor_msgs/msg/CameraInfo: k, r (3x3) and p (3x4) row-major.
struct CameraInfo {
  static constexpr char kName[] = "sensor_msgs/msg/CameraInfo";
  Header header;
  uint32_t height = 0;
  uint32_t width = 0;
  std::string distortion_model;
  std::vector<double> d;
  std::array<double, 9> k{};
  std::array<double, 9> r{};
  std::array<double, 12> p{};
  uint32_t binning_x = 0;
  uint32_t binning_y = 0;
  RegionOfInterest roi;
};

// geometry_msgs/msg/PoseStamped with its Pose, Point and Quaternion.
struct PoseStamped {
  static constexpr char kName[] = "geometry_msgs/msg/PoseStamped";
  Header header;
  std::array<double, 3> position{};               // x, y, z [m]
  std::array<double, 4> orientation{0, 0, 0, 1};  // x, y, z, w
};

// The ros2msg definition of each type, with its dependencies.
std::string Definition(const CompressedImage&);
std::string Definition(const Image&);
std::string Definition(const CameraInfo&);
std::string Definition(const PoseStamped&);

// The CDR bytes of a message, encapsulation header first.
std::vector<uint8_t> Encode(const CompressedImage& m);
std::vector<uint8_t> Encode(const Image& m);
std::vector<uint8_t> Encode(const CameraInfo& m);
std::vector<uint8_t> Encode(const PoseStamped& m);

// Reads a message from CDR bytes; false with the reason (the field and the
// byte offset) when the bytes are short, big-endian or not plain CDR.
bool Decode(std::span<const uint8_t> cdr, CompressedImage* m, std::string* error);
bool Decode(std::span<const uint8_t> cdr, Image* m, std::string* error);
bool Decode(std::span<const uint8_t> cdr, CameraInfo* m, std::string* error);
bool Decode(std::span<const uint8_t> cdr, PoseStamped* m, std::string* error);

}  // namespace corral::ros2
