// The bytes Cyclone DDS puts on the wire for every ROS 2 type of
// ros2_msgs.idl, against an independent ROS 2 CDR implementation from the
// npm registry (@foxglove/rosmsg2-serialization, with @foxglove/rosmsg
// parsing the published .msg definitions; installed by the CTest fixture
// npm_ci into CORRAL_NPM_DIR): it decodes our bytes into exactly the
// sample's fields, and the bytes it encodes from those fields decode in
// Cyclone into the same sample (re-encoded, our bytes again).
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>

#include <gtest/gtest.h>

#include "corral/net/loopback.h"
#include "corral/net/ros2.h"
#include "net/cyclone_cdr.h"

namespace corral::net {
namespace {

namespace fs = std::filesystem;
using namespace ros2;

const fs::path kNpm = CORRAL_NPM_DIR;

// ---- The published definitions, as rosbag2 stores them ----

const std::map<std::string, std::string> kMsg = {
    {"builtin_interfaces/Time", "int32 sec\nuint32 nanosec\n"},
    {"std_msgs/Header", "builtin_interfaces/Time stamp\nstring frame_id\n"},
    {"geometry_msgs/Vector3", "float64 x\nfloat64 y\nfloat64 z\n"},
    {"geometry_msgs/Twist", "Vector3 linear\nVector3 angular\n"},
    {"geometry_msgs/TwistStamped", "std_msgs/Header header\nTwist twist\n"},
    {"geometry_msgs/TwistWithCovariance", "Twist twist\nfloat64[36] covariance\n"},
    {"geometry_msgs/Point", "float64 x\nfloat64 y\nfloat64 z\n"},
    {"geometry_msgs/Quaternion", "float64 x\nfloat64 y\nfloat64 z\nfloat64 w\n"},
    {"geometry_msgs/Pose", "Point position\nQuaternion orientation\n"},
    {"geometry_msgs/PoseWithCovariance", "Pose pose\nfloat64[36] covariance\n"},
    {"geometry_msgs/PoseWithCovarianceStamped",
     "std_msgs/Header header\nPoseWithCovariance pose\n"},
    {"geometry_msgs/PoseArray", "std_msgs/Header header\nPose[] poses\n"},
    {"sensor_msgs/Image",
     "std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\nuint8 is_bigendian\n"
     "uint32 step\nuint8[] data\n"},
    {"sensor_msgs/CompressedImage", "std_msgs/Header header\nstring format\nuint8[] data\n"},
    {"sensor_msgs/RegionOfInterest",
     "uint32 x_offset\nuint32 y_offset\nuint32 height\nuint32 width\nbool do_rectify\n"},
    {"sensor_msgs/CameraInfo",
     "std_msgs/Header header\nuint32 height\nuint32 width\nstring distortion_model\n"
     "float64[] d\nfloat64[9] k\nfloat64[9] r\nfloat64[12] p\nuint32 binning_x\n"
     "uint32 binning_y\nRegionOfInterest roi\n"},
    {"nav_msgs/Odometry",
     "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\n"
     "geometry_msgs/TwistWithCovariance twist\n"},
    {"diagnostic_msgs/KeyValue", "string key\nstring value\n"},
    {"diagnostic_msgs/DiagnosticStatus",
     "byte OK=0\nbyte WARN=1\nbyte ERROR=2\nbyte STALE=3\nbyte level\nstring name\n"
     "string message\nstring hardware_id\nKeyValue[] values\n"},
    {"diagnostic_msgs/DiagnosticArray", "std_msgs/Header header\nDiagnosticStatus[] status\n"},
};

// `main`'s definition with each dependency after a line of 80 '='.
std::string Definition(const std::string& main, const std::vector<std::string>& deps) {
  std::string text = kMsg.at(main);
  for (const std::string& d : deps)
    text += std::string(80, '=') + "\nMSG: " + d + "\n" + kMsg.at(d);
  return text;
}

// ---- JSON of the samples, field by field ----

std::string J(double x) {
  char buf[40];
  std::snprintf(buf, sizeof(buf), "%.17g", x);
  return buf;
}
std::string J(uint32_t x) { return std::to_string(x); }
std::string J(const char* s) { return std::string("\"") + (s ? s : "") + "\""; }
template <class T>
std::string Array(const T* v, size_t n) {
  std::string s = "[";
  for (size_t i = 0; i < n; ++i) {
    if (i) s += ',';
    s += J(v[i]);
  }
  return s + "]";
}
std::string Bytes(const dds_sequence_octet& v) {
  std::string s = "[";
  for (uint32_t i = 0; i < v._length; ++i) {
    if (i) s += ',';
    s += std::to_string(v._buffer[i]);
  }
  return s + "]";
}
std::string J(const std_msgs_msg_dds__Header_& h) {
  return "{\"stamp\":{\"sec\":" + std::to_string(h.stamp.sec) +
         ",\"nanosec\":" + J(h.stamp.nanosec) + "},\"frame_id\":" + J(h.frame_id) + "}";
}
std::string J(const geometry_msgs_msg_dds__Vector3_& v) {
  return "{\"x\":" + J(v.x) + ",\"y\":" + J(v.y) + ",\"z\":" + J(v.z) + "}";
}
std::string J(const geometry_msgs_msg_dds__Twist_& t) {
  return "{\"linear\":" + J(t.linear) + ",\"angular\":" + J(t.angular) + "}";
}
std::string J(const geometry_msgs_msg_dds__Pose_& p) {
  const auto& q = p.orientation;
  return "{\"position\":{\"x\":" + J(p.position.x) + ",\"y\":" + J(p.position.y) +
         ",\"z\":" + J(p.position.z) + "},\"orientation\":{\"x\":" + J(q.x) + ",\"y\":" + J(q.y) +
         ",\"z\":" + J(q.z) + ",\"w\":" + J(q.w) + "}}";
}
std::string J(const geometry_msgs_msg_dds__PoseWithCovariance_& p) {
  return "{\"pose\":" + J(p.pose) + ",\"covariance\":" + Array(p.covariance, 36) + "}";
}

class Ros2Npm : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(kNpm / "node_modules" / "@foxglove" / "rosmsg2-serialization")) {
      GTEST_FAIL() << kNpm << ": no node_modules; the fixture test npm_ci installs them";
    }
    dir_ = fs::temp_directory_path() / ("corral-ros2-npm-" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    const int salt = ::testing::UnitTest::GetInstance()->random_seed() + 138;
    std::string error;
    participant_ = JoinDomain(TestDomainId(salt), TestTag(salt), &domain_, &error);
    ASSERT_TRUE(participant_) << error;
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Writes NAME.msg, NAME.json and NAME.cdr (Cyclone's bytes of `sample`),
  // and queues the check of NAME.theirs.cdr for after the node run.
  template <class T>
  void Add(const std::string& name, const std::string& definition, const T& sample,
           const std::string& json) {
    std::string error;
    auto cdr = std::make_shared<testing::CycloneCdr<T>>(
        *testing::CycloneCdr<T>::Create(*participant_, "/test/" + name, &error));
    const std::vector<uint8_t> ours = cdr->Encode(sample);
    ASSERT_FALSE(ours.empty()) << name;
    std::ofstream(dir_ / (name + ".msg")) << definition;
    std::ofstream(dir_ / (name + ".json")) << json;
    std::ofstream(dir_ / (name + ".cdr"), std::ios::binary)
        .write(reinterpret_cast<const char*>(ours.data()),
               static_cast<std::streamsize>(ours.size()));
    names_.push_back(name);
    checks_.push_back([this, name, cdr, ours] {
      std::ifstream in(dir_ / (name + ".theirs.cdr"), std::ios::binary);
      const std::vector<uint8_t> theirs{std::istreambuf_iterator<char>(in),
                                        std::istreambuf_iterator<char>()};
      T back;
      ASSERT_TRUE(cdr->Decode(theirs, &back)) << name << ": Cyclone refuses their bytes";
      EXPECT_EQ(cdr->Encode(back), ours) << name << ": their bytes decode to another sample";
      dds_sample_free(&back, Traits<T>::Descriptor(), DDS_FREE_CONTENTS);
    });
  }

  // Runs cdr_check.mjs on every queued type, then the checks.
  void Run() {
    std::string command =
        "cd '" + kNpm.string() + "' && node cdr_check.mjs '" + dir_.string() + "'";
    for (const std::string& n : names_) command += " " + n;
    command += " 2>&1";
    FILE* pipe = ::popen(command.c_str(), "r");
    ASSERT_TRUE(pipe);
    std::string out;
    char buf[4096];
    for (size_t n; (n = std::fread(buf, 1, sizeof(buf), pipe)) > 0;) out.append(buf, n);
    const int status = ::pclose(pipe);
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << out;
    for (const std::string& n : names_)
      EXPECT_NE(out.find("\"" + n + "\""), std::string::npos) << out;
    for (const auto& check : checks_) check();
  }

  fs::path dir_;
  std::optional<Domain> domain_;
  std::optional<Participant> participant_;
  std::vector<std::string> names_;
  std::vector<std::function<void()>> checks_;
};

TEST_F(Ros2Npm, EveryTypeBothWays) {
  const std::string t = "builtin_interfaces/Time", h = "std_msgs/Header";
  const std::string v3 = "geometry_msgs/Vector3", tw = "geometry_msgs/Twist";
  const std::string pt = "geometry_msgs/Point", q = "geometry_msgs/Quaternion",
                    po = "geometry_msgs/Pose", pwc = "geometry_msgs/PoseWithCovariance";

  geometry_msgs_msg_dds__Twist_ twist{{0.25, -0.5, 0}, {0, 0, 1.75}};
  Add("Twist", Definition(tw, {v3}), twist, J(twist));

  geometry_msgs_msg_dds__TwistStamped_ stamped{};
  stamped.header.stamp = {1700000000, 123456789};
  stamped.header.frame_id = const_cast<char*>("robot1/base_link");
  stamped.twist = twist;
  Add("TwistStamped", Definition("geometry_msgs/TwistStamped", {h, t, tw, v3}), stamped,
      "{\"header\":" + J(stamped.header) + ",\"twist\":" + J(stamped.twist) + "}");

  PoseMessage pose;
  Eigen::Matrix3d c;
  c << 0.04, 0.01, 0.002, 0.01, 0.09, -0.003, 0.002, -0.003, 0.25;
  pose.Assign(Nanoseconds(12'000'000'007), "robot2/base_link", Pose2(1.25, -0.5, 0.75), c);
  Add("PoseWithCovarianceStamped",
      Definition("geometry_msgs/PoseWithCovarianceStamped", {h, t, pwc, po, pt, q}), pose.sample(),
      "{\"header\":" + J(pose.sample().header) + ",\"pose\":" + J(pose.sample().pose) + "}");

  geometry_msgs_msg_dds__Pose_ poses[2] = {pose.sample().pose.pose, {{-1, 2, 0}, {0, 0, 0, 1}}};
  geometry_msgs_msg_dds__PoseArray_ array{};
  array.header = pose.sample().header;
  array.poses = {2, 2, poses, false};
  Add("PoseArray", Definition("geometry_msgs/PoseArray", {h, t, po, pt, q}), array,
      "{\"header\":" + J(array.header) + ",\"poses\":[" + J(poses[0]) + "," + J(poses[1]) + "]}");

  ImageMessage image;
  const std::vector<uint8_t> pixels = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 250, 251, 252, 253};
  image.AssignRaw(Nanoseconds(5), "robot1/camera", "rgb8", 2, 2, 8, pixels);
  const auto& raw = image.raw();
  Add("Image", Definition("sensor_msgs/Image", {h, t}), raw,
      "{\"header\":" + J(raw.header) +
          ",\"height\":2,\"width\":2,\"encoding\":\"rgb8\","
          "\"is_bigendian\":0,\"step\":8,\"data\":" +
          Bytes(raw.data) + "}");

  image.AssignCompressed(Nanoseconds(6), "robot1/camera", "png", pixels);
  const auto& compressed = image.compressed();
  Add("CompressedImage", Definition("sensor_msgs/CompressedImage", {h, t}), compressed,
      "{\"header\":" + J(compressed.header) +
          ",\"format\":\"png\",\"data\":" + Bytes(compressed.data) + "}");

  sensor_msgs_msg_dds__CameraInfo_ info{};
  info.header = raw.header;
  info.height = 768;
  info.width = 1024;
  info.distortion_model = const_cast<char*>("plumb_bob");
  double d[5] = {-0.25, 0.125, 0.001, -0.002, 0};
  info.d = {5, 5, d, false};
  for (int i = 0; i < 9; ++i) info.k[i] = info.r[i] = i % 4 == 0 ? 1.0 : 0.0;
  info.k[0] = info.k[4] = 500.5;
  info.k[2] = 512;
  info.k[5] = 384;
  for (int i = 0; i < 12; ++i) info.p[i] = 0.5 * i;
  info.binning_x = 1;
  info.roi = {1, 2, 3, 4, true};
  Add("CameraInfo", Definition("sensor_msgs/CameraInfo", {h, t, "sensor_msgs/RegionOfInterest"}),
      info,
      "{\"header\":" + J(info.header) + ",\"height\":768,\"width\":1024,\"distortion_model\":" +
          "\"plumb_bob\",\"d\":" + Array(d, 5) + ",\"k\":" + Array(info.k, 9) +
          ",\"r\":" + Array(info.r, 9) + ",\"p\":" + Array(info.p, 12) +
          ",\"binning_x\":1,\"binning_y\":0,\"roi\":{\"x_offset\":1,\"y_offset\":2,"
          "\"height\":3,\"width\":4,\"do_rectify\":true}}");

  OdometryMessage odom;
  BodyVelocity v;
  v.twist << 0.2, -0.05, 0.3;
  v.covariance << 0.01, 0.002, 0, 0.002, 0.02, 0.001, 0, 0.001, 0.04;
  odom.Assign(Nanoseconds(9'000'000'000), "odom", "robot1/base_link", v);
  const auto& o = odom.sample();
  Add("Odometry",
      Definition("nav_msgs/Odometry",
                 {h, t, pwc, po, pt, q, "geometry_msgs/TwistWithCovariance", tw, v3}),
      o,
      "{\"header\":" + J(o.header) + ",\"child_frame_id\":\"robot1/base_link\",\"pose\":" +
          J(o.pose) + ",\"twist\":{\"twist\":" + J(o.twist.twist) +
          ",\"covariance\":" + Array(o.twist.covariance, 36) + "}}");

  DiagnosticsMessage diagnostics;
  DiagnosticEntry e;
  e.level = diagnostic_msgs_msg_dds__DiagnosticStatus_Constants_WARN;
  e.name = "corral: robot4";
  e.message = "Stopped: no object estimate yet";
  e.hardware_id = "robot4";
  e.values = {{"mode", "Stopped"}, {"closure", "false"}, {"unheard", ""}};
  diagnostics.Assign(Nanoseconds(3), "", e);
  std::string values;
  for (const auto& [key, value] : e.values) {
    if (!values.empty()) values += ',';
    values += "{\"key\":\"" + key + "\",\"value\":\"" + value + "\"}";
  }
  Add("DiagnosticArray",
      Definition("diagnostic_msgs/DiagnosticArray",
                 {h, t, "diagnostic_msgs/DiagnosticStatus", "diagnostic_msgs/KeyValue"}),
      diagnostics.sample(),
      "{\"header\":" + J(diagnostics.sample().header) + ",\"status\":[{\"level\":1,\"name\":" +
          "\"corral: robot4\",\"message\":\"Stopped: no object estimate yet\",\"hardware_id\":" +
          "\"robot4\",\"values\":[" + values + "]}]}");
  Run();
}

}  // namespace
}  // namespace corral::net
