// ROS 2 on the wire (net/ros2.h): names and type names against
// rmw_cyclonedds's conventions, the QoS profiles, XCDR1 bytes as Cyclone
// puts them on the wire, the messages' assignment and the receivers'
// refusals, and publish/subscribe on loopback.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <numbers>
#include <thread>

#include <opencv2/imgcodecs.hpp>

#include "corral/net/loopback.h"
#include "corral/net/ros2.h"
#include "net/cyclone_cdr.h"

namespace corral::net {
namespace {

using namespace ros2;

TEST(Ros2Names, TopicsAreRtPlusTheRosName) {
  std::string error;
  EXPECT_EQ(DdsTopicName("/robot3/cmd_vel", &error), "rt/robot3/cmd_vel");
  EXPECT_EQ(DdsTopicName("/diagnostics", &error), "rt/diagnostics");
  EXPECT_EQ(DdsTopicName("/robot1/image_raw/compressed", &error), "rt/robot1/image_raw/compressed");
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"robot3/cmd_vel", "not absolute"},
      {"/robot3/", "ends with '/'"},
      {"/robot3//cmd_vel", "empty token"},
      {"/3robot/cmd_vel", "starts with a digit"},
      {"/robot-3", "character '-'"},
      {"/", "root namespace"},
      {"", "not absolute"}};
  for (const auto& [name, why] : bad) {
    EXPECT_FALSE(DdsTopicName(name, &error)) << name;
    EXPECT_NE(error.find("'" + name + "'"), std::string::npos) << error;
    EXPECT_NE(error.find(why), std::string::npos) << error;
  }
  EXPECT_TRUE(IsValidName("/", &error, true));
  EXPECT_EQ(Join("/robot3", "cmd_vel"), "/robot3/cmd_vel");
  EXPECT_EQ(Join("/", "cmd_vel"), "/cmd_vel");
  EXPECT_EQ(FrameId("/robot3", "base_link"), "robot3/base_link");
  EXPECT_EQ(FrameId("/team/robot3", "base_link"), "team/robot3/base_link");
  EXPECT_EQ(FrameId("/", "base_link"), "base_link");
}

template <class T>
void ExpectTypeName(const char* dds_name) {
  EXPECT_STREQ(Traits<T>::Descriptor()->m_typename, dds_name);
  EXPECT_EQ(DdsTypeName(Traits<T>::kRosType), dds_name);
  EXPECT_EQ(Traits<T>::Descriptor()->m_nkeys, 0u) << dds_name << " is unkeyed";
}

TEST(Ros2Names, TypeNamesAreRmwCycloneddss) {
  ExpectTypeName<geometry_msgs_msg_dds__Twist_>("geometry_msgs::msg::dds_::Twist_");
  ExpectTypeName<geometry_msgs_msg_dds__TwistStamped_>("geometry_msgs::msg::dds_::TwistStamped_");
  ExpectTypeName<geometry_msgs_msg_dds__PoseWithCovarianceStamped_>(
      "geometry_msgs::msg::dds_::PoseWithCovarianceStamped_");
  ExpectTypeName<geometry_msgs_msg_dds__PoseArray_>("geometry_msgs::msg::dds_::PoseArray_");
  ExpectTypeName<sensor_msgs_msg_dds__Image_>("sensor_msgs::msg::dds_::Image_");
  ExpectTypeName<sensor_msgs_msg_dds__CompressedImage_>("sensor_msgs::msg::dds_::CompressedImage_");
  ExpectTypeName<sensor_msgs_msg_dds__CameraInfo_>("sensor_msgs::msg::dds_::CameraInfo_");
  ExpectTypeName<nav_msgs_msg_dds__Odometry_>("nav_msgs::msg::dds_::Odometry_");
  ExpectTypeName<diagnostic_msgs_msg_dds__DiagnosticArray_>(
      "diagnostic_msgs::msg::dds_::DiagnosticArray_");
  EXPECT_STREQ(builtin_interfaces_msg_dds__Time__desc.m_typename,
               "builtin_interfaces::msg::dds_::Time_");
  EXPECT_STREQ(std_msgs_msg_dds__Header__desc.m_typename, "std_msgs::msg::dds_::Header_");
  EXPECT_EQ(DdsTypeName("std_msgs/msg/Header"), "std_msgs::msg::dds_::Header_");
  EXPECT_EQ(DdsTypeName("std_msgs/Header"), "std_msgs/Header");
  EXPECT_EQ(DdsTypeName("a//b"), "a//b");
}

TEST(Ros2Qos, TheProfilesOfRos2) {
  for (const Profile p : {Profile::kSensorData, Profile::kDefault}) {
    const Qos qos = MakeQos(p);
    dds_reliability_kind_t reliability;
    dds_duration_t blocking;
    ASSERT_TRUE(dds_qget_reliability(qos.get(), &reliability, &blocking));
    EXPECT_EQ(reliability,
              p == Profile::kSensorData ? DDS_RELIABILITY_BEST_EFFORT : DDS_RELIABILITY_RELIABLE);
    dds_history_kind_t history;
    int32_t depth = 0;
    ASSERT_TRUE(dds_qget_history(qos.get(), &history, &depth));
    EXPECT_EQ(history, DDS_HISTORY_KEEP_LAST);
    EXPECT_EQ(depth, p == Profile::kSensorData ? 5 : 10);
    dds_durability_kind_t durability;
    ASSERT_TRUE(dds_qget_durability(qos.get(), &durability));
    EXPECT_EQ(durability, DDS_DURABILITY_VOLATILE);
    dds_liveliness_kind_t liveliness;
    dds_duration_t lease = 0;
    ASSERT_TRUE(dds_qget_liveliness(qos.get(), &liveliness, &lease));
    EXPECT_EQ(liveliness, DDS_LIVELINESS_AUTOMATIC);
    EXPECT_EQ(lease, DDS_INFINITY);
    uint32_t n = 0;
    dds_data_representation_id_t* ids = nullptr;
    ASSERT_TRUE(dds_qget_data_representation(qos.get(), &n, &ids));
    ASSERT_EQ(n, 1u);
    EXPECT_EQ(ids[0], DDS_DATA_REPRESENTATION_XCDR1);
    dds_free(ids);
  }
}

TEST(Ros2Messages, StampsAsBuiltinTime) {
  for (const int64_t ns :
       {int64_t{0}, int64_t{1'700'000'000'123'456'789}, int64_t{-1}, int64_t{-1'500'000'000}}) {
    const builtin_interfaces_msg_dds__Time_ t = ToTime(Nanoseconds(ns));
    EXPECT_LT(t.nanosec, 1'000'000'000u);
    EXPECT_EQ(FromTime(t), Nanoseconds(ns));
  }
  EXPECT_EQ(ToTime(Nanoseconds(-1)).sec, -1);
  EXPECT_EQ(ToTime(Nanoseconds(-1)).nanosec, 999'999'999u);
  EXPECT_FALSE(FromTime({3, 1'000'000'000u}));
}

TEST(Ros2Messages, TwistOfHolonomicAndUnicycleRobots) {
  ControllerOutput u;
  u.u = Vec2(0.25, -0.125);
  geometry_msgs_msg_dds__Twist_ t = MakeTwist(&u, std::nullopt);
  EXPECT_EQ(t.linear.x, 0.25);
  EXPECT_EQ(t.linear.y, -0.125);
  EXPECT_EQ(t.angular.z, 0.0);
  t = MakeTwist(&u, UnicycleCommand{0.3, -0.7});
  EXPECT_EQ(t.linear.x, 0.3);
  EXPECT_EQ(t.linear.y, 0.0);
  EXPECT_EQ(t.angular.z, -0.7);
  t = MakeTwist(nullptr, UnicycleCommand{0.3, -0.7});
  EXPECT_EQ(t.linear.x, 0.0);
  EXPECT_EQ(t.angular.z, 0.0);
}

TEST(Ros2Messages, PlanarPosesRoundTripWithTheirCovariance) {
  Eigen::Matrix3d c;
  c << 0.04, 0.01, 0.002, 0.01, 0.09, -0.003, 0.002, -0.003, 0.25;
  PoseMessage m;
  for (const double theta : {0.0, 2.5, -3.0, std::numbers::pi}) {
    m.Assign(Nanoseconds(1'500'000'000), "robot2/base_link", Pose2(1.25, -0.5, theta), c);
    const auto& s = m.sample();
    EXPECT_STREQ(s.header.frame_id, "robot2/base_link");
    EXPECT_EQ(s.header.stamp.sec, 1);
    EXPECT_EQ(s.header.stamp.nanosec, 500'000'000u);
    EXPECT_EQ(s.pose.pose.position.z, 0.0);
    EXPECT_EQ(s.pose.covariance[0], 0.04);
    EXPECT_EQ(s.pose.covariance[1], 0.01);
    EXPECT_EQ(s.pose.covariance[5], 0.002);
    EXPECT_EQ(s.pose.covariance[6 * 5 + 5], 0.25);
    EXPECT_EQ(s.pose.covariance[6 * 2 + 2], 0.0);
    std::string error;
    const auto back = ReadPose(s.pose, &error);
    ASSERT_TRUE(back) << error;
    EXPECT_NEAR(back->first.t.x(), 1.25, 1e-15);
    EXPECT_NEAR(back->first.t.y(), -0.5, 1e-15);
    EXPECT_NEAR(std::abs(WrapAngle(back->first.theta - theta)), 0.0, 1e-12) << theta;
    EXPECT_TRUE(back->second.isApprox(c, 0));
  }
  geometry_msgs_msg_dds__PoseWithCovariance_ p = m.sample().pose;
  std::string error;
  p.pose.orientation.w += 0.1;
  EXPECT_FALSE(ReadPose(p, &error));
  EXPECT_NE(error.find("not a unit quaternion"), std::string::npos) << error;
  p = m.sample().pose;
  p.pose.orientation = {std::sin(0.05), 0, 0, std::cos(0.05)};  // 0.1 rad of roll
  EXPECT_FALSE(ReadPose(p, &error));
  EXPECT_NE(error.find("axis other than z"), std::string::npos) << error;
  p = m.sample().pose;
  p.covariance[7] = std::nan("");
  EXPECT_FALSE(ReadPose(p, &error));
  EXPECT_NE(error.find("not finite"), std::string::npos) << error;
}

sensor_msgs_msg_dds__Image_ Raw(ImageMessage* m, const std::string& encoding, uint32_t w,
                                uint32_t h, uint32_t step, const std::vector<uint8_t>& data) {
  m->AssignRaw(Nanoseconds(7'000'000'001), "robot1/camera", encoding, w, h, step, data);
  return m->raw();
}

TEST(Ros2Messages, ImagesDecodeToBgrWhateverTheirEncoding) {
  ImageMessage m;
  std::string error;
  // 2x2, rows padded to 8 bytes; pixel (x, y) = (10x + y, 100 + x, 200 + y) as RGB.
  std::vector<uint8_t> rgb(2 * 8, 0xee), bgr = rgb, mono(2 * 4, 0xee);
  for (int y = 0; y < 2; ++y) {
    for (int x = 0; x < 2; ++x) {
      const uint8_t r = static_cast<uint8_t>(10 * x + y), g = static_cast<uint8_t>(100 + x),
                    b = static_cast<uint8_t>(200 + y);
      const size_t at = 8 * static_cast<size_t>(y) + 3 * static_cast<size_t>(x);
      rgb[at] = r, rgb[at + 1] = g, rgb[at + 2] = b;
      bgr[at] = b, bgr[at + 1] = g, bgr[at + 2] = r;
      mono[4 * static_cast<size_t>(y) + static_cast<size_t>(x)] = g;
    }
  }
  for (const auto& [encoding, data, step] :
       {std::tuple{"rgb8", rgb, 8u}, std::tuple{"bgr8", bgr, 8u}, std::tuple{"mono8", mono, 4u}}) {
    const auto d = DecodeImage(Raw(&m, encoding, 2, 2, step, data), 2, 2, &error);
    ASSERT_TRUE(d) << encoding << ": " << error;
    EXPECT_EQ(d->stamp, Nanoseconds(7'000'000'001));
    ASSERT_EQ(d->bgr.type(), CV_8UC3);
    for (int y = 0; y < 2; ++y) {
      for (int x = 0; x < 2; ++x) {
        const cv::Vec3b p = d->bgr.at<cv::Vec3b>(y, x);
        if (std::string(encoding) == "mono8") {
          EXPECT_EQ(p, cv::Vec3b(100 + x, 100 + x, 100 + x));
        } else {
          EXPECT_EQ(p, cv::Vec3b(200 + y, 100 + x, 10 * x + y)) << encoding << " " << x << y;
        }
      }
    }
  }
  // encoding, width, height, step, the camera's side, the reason.
  const std::vector<std::tuple<std::string, uint32_t, uint32_t, uint32_t, int, std::string>> bad = {
      {"yuv422", 2, 2, 8, 2, "encoding: 'yuv422' is not read"},
      {"rgb8", 2, 2, 5, 2, "step: 5 < width * 3 = 6"},
      {"rgb8", 2, 3, 8, 0, "data: 16 bytes, height * step = 24"},
      {"rgb8", 0, 2, 8, 0, "size 0x2 outside"},
      {"rgb8", 2, 2, 8, 3, "size 2x2, the camera's 3x3"},
  };
  for (const auto& [encoding, w, h, step, side, why] : bad) {
    EXPECT_FALSE(DecodeImage(Raw(&m, encoding, w, h, step, rgb), side, side, &error)) << why;
    EXPECT_EQ(error.rfind(why, 0), 0u) << error;
  }
  sensor_msgs_msg_dds__Image_ late = Raw(&m, "rgb8", 2, 2, 8, rgb);
  late.header.stamp.nanosec = 1'000'000'000u;
  EXPECT_FALSE(DecodeImage(late, 2, 2, &error));
  EXPECT_NE(error.find("header.stamp.nanosec"), std::string::npos) << error;
}

TEST(Ros2Messages, CompressedImagesPngAndJpeg) {
  cv::Mat image(24, 32, CV_8UC3);
  cv::randu(image, 0, 255);
  std::vector<uint8_t> png, jpeg;
  ASSERT_TRUE(cv::imencode(".png", image, png));
  ASSERT_TRUE(cv::imencode(".jpg", image, jpeg));
  ImageMessage m;
  std::string error;
  for (const std::string format : {"png", "bgr8; png compressed bgr8"}) {
    m.AssignCompressed(Nanoseconds(42), "robot1/camera", format, png);
    const auto d = DecodeImage(m.compressed(), 32, 24, &error);
    ASSERT_TRUE(d) << format << ": " << error;
    EXPECT_EQ(cv::norm(d->bgr, image, cv::NORM_INF), 0.0) << "png is lossless";
    EXPECT_EQ(d->stamp, Nanoseconds(42));
  }
  for (const std::string format : {"jpeg", "jpg", "bgr8; jpeg compressed bgr8"}) {
    m.AssignCompressed(Nanoseconds(42), "robot1/camera", format, jpeg);
    const auto d = DecodeImage(m.compressed(), 32, 24, &error);
    ASSERT_TRUE(d) << format << ": " << error;
    EXPECT_EQ(d->bgr.size(), image.size());
  }
  const std::vector<std::tuple<std::string, std::vector<uint8_t>, std::string>> bad = {
      {"tiff", png, "format: 'tiff' is not read"},
      {"png", jpeg, "data: not a png file"},
      {"jpeg", png, "data: not a jpeg file"},
      {"png", std::vector<uint8_t>(png.begin(), png.begin() + 40), "data: the png does not decode"},
  };
  for (const auto& [format, data, why] : bad) {
    m.AssignCompressed(Nanoseconds(42), "robot1/camera", format, data);
    EXPECT_FALSE(DecodeImage(m.compressed(), 0, 0, &error)) << why;
    EXPECT_EQ(error.rfind(why, 0), 0u) << error;
  }
  m.AssignCompressed(Nanoseconds(42), "robot1/camera", "png", png);
  EXPECT_FALSE(DecodeImage(m.compressed(), 64, 48, &error));
  EXPECT_EQ(error, "size 32x24, the camera's 64x48");
}

TEST(Ros2Messages, OdometryTwistAndItsCovariance) {
  OdometryMessage m;
  BodyVelocity v;
  v.twist << 0.2, -0.05, 0.3;
  m.Assign(Nanoseconds(5), "odom", "robot1/base_link", v);  // covariance all zero
  std::string error;
  std::optional<BodyVelocity> r = ReadOdometry(m.sample(), &error);
  ASSERT_TRUE(r) << error;
  EXPECT_EQ(r->twist, v.twist);
  EXPECT_EQ(r->covariance.diagonal(), kDefaultOdometrySigma.cwiseAbs2());
  v.covariance << 0.01, 0.002, 0, 0.002, 0.02, 0.001, 0, 0.001, 0.04;
  m.Assign(Nanoseconds(5), "odom", "robot1/base_link", v);
  EXPECT_STREQ(m.sample().child_frame_id, "robot1/base_link");
  EXPECT_EQ(m.sample().twist.covariance[6 * 5 + 1], 0.001);
  r = ReadOdometry(m.sample(), &error);
  ASSERT_TRUE(r) << error;
  EXPECT_EQ(r->covariance, v.covariance);
  v.covariance(2, 2) = -0.04;
  m.Assign(Nanoseconds(5), "odom", "robot1/base_link", v);
  EXPECT_FALSE(ReadOdometry(m.sample(), &error));
  EXPECT_NE(error.find("not symmetric positive definite"), std::string::npos) << error;
  v.covariance.setZero();
  v.twist(0) = std::nan("");
  m.Assign(Nanoseconds(5), "odom", "robot1/base_link", v);
  EXPECT_FALSE(ReadOdometry(m.sample(), &error));
  EXPECT_NE(error.find("not finite"), std::string::npos) << error;
}

TEST(Ros2Messages, DiagnosticsCarryEveryValue) {
  DiagnosticsMessage m;
  DiagnosticEntry e;
  e.level = diagnostic_msgs_msg_dds__DiagnosticStatus_Constants_WARN;
  e.name = "corral: robot4";
  e.message = "Stopped: no object estimate yet";
  e.hardware_id = "robot4";
  e.values = {{"mode", "Stopped"}, {"closure", "false"}};
  m.Assign(Nanoseconds(3), "", e);
  const auto& s = m.sample();
  ASSERT_EQ(s.status._length, 1u);
  EXPECT_EQ(s.status._buffer[0].level, 1);
  EXPECT_STREQ(s.status._buffer[0].name, "corral: robot4");
  EXPECT_STREQ(s.status._buffer[0].hardware_id, "robot4");
  ASSERT_EQ(s.status._buffer[0].values._length, 2u);
  EXPECT_STREQ(s.status._buffer[0].values._buffer[1].key, "closure");
  EXPECT_STREQ(s.status._buffer[0].values._buffer[1].value, "false");
}

class Ros2Wire : public ::testing::Test {
 protected:
  void SetUp() override {
    const int salt = ::testing::UnitTest::GetInstance()->random_seed() + 137;
    std::string error;
    participant_ = JoinDomain(TestDomainId(salt), TestTag(salt), &domain_, &error);
    ASSERT_TRUE(participant_) << error;
  }
  std::optional<Domain> domain_;
  std::optional<Participant> participant_;
};

double DoubleAt(const std::vector<uint8_t>& b, size_t at) {
  double x;
  std::memcpy(&x, b.data() + at, sizeof(x));
  return x;
}

// XCDR1 aligns a double to 8 bytes from the end of the encapsulation
// header; XCDR2 would align it to 4.
TEST_F(Ros2Wire, SamplesArePlainLittleEndianXcdr1) {
  std::string error;
  auto twist = testing::CycloneCdr<geometry_msgs_msg_dds__Twist_>::Create(
      *participant_, "/robot9/cmd_vel", &error);
  ASSERT_TRUE(twist) << error;
  geometry_msgs_msg_dds__Twist_ t{};
  t.linear.x = 1.5;
  t.angular.z = -0.25;
  const std::vector<uint8_t> bytes = twist->Encode(t);
  ASSERT_EQ(bytes.size(), 4u + 48u);
  EXPECT_EQ(std::vector<uint8_t>(bytes.begin(), bytes.begin() + 4),
            (std::vector<uint8_t>{0x00, 0x01, 0x00, 0x00}));
  EXPECT_EQ(DoubleAt(bytes, 4), 1.5);
  EXPECT_EQ(DoubleAt(bytes, 4 + 40), -0.25);

  auto pose = testing::CycloneCdr<geometry_msgs_msg_dds__PoseWithCovarianceStamped_>::Create(
      *participant_, "/robot9/object/pose", &error);
  ASSERT_TRUE(pose) << error;
  PoseMessage m;
  m.Assign(Nanoseconds(2'000'000'003), "abcde", Pose2(0.75, 0, 0), Eigen::Matrix3d::Identity());
  const std::vector<uint8_t> p = pose->Encode(m.sample());
  // stamp (8), frame_id's length (4) and "abcde\0" (6) end at 18: x at 24.
  ASSERT_EQ(p.size(), 4u + 24u + 7 * 8u + 36 * 8u);
  EXPECT_EQ(p[4 + 8], 6);
  EXPECT_EQ(DoubleAt(p, 4 + 24), 0.75);
  EXPECT_EQ(DoubleAt(p, 4 + 24 + 7 * 8), 1.0) << "covariance[0]";
  geometry_msgs_msg_dds__PoseWithCovarianceStamped_ back{};
  ASSERT_TRUE(pose->Decode(p, &back));
  EXPECT_STREQ(back.header.frame_id, "abcde");
  EXPECT_EQ(back.header.stamp.nanosec, 3u);
  dds_sample_free(&back, Traits<geometry_msgs_msg_dds__PoseWithCovarianceStamped_>::Descriptor(),
                  DDS_FREE_CONTENTS);
  EXPECT_FALSE(pose->Decode(std::vector<uint8_t>(p.begin(), p.begin() + 30), &back))
      << "a truncated sample is refused";
}

template <class R, class W>
bool WaitMatched(const R& reader, const W& writer, std::chrono::milliseconds timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < until) {
    if (reader.MatchedWriters() > 0 && writer.MatchedReaders() > 0) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return false;
}

TEST_F(Ros2Wire, ProfilesMatchAsRos2s) {
  std::string error;
  using T = geometry_msgs_msg_dds__Twist_;
  // A sensor-data (best-effort) reader takes a default (reliable) writer.
  auto writer = Writer<T>::Create(*participant_, "/robot9/cmd_vel", Profile::kDefault, &error);
  ASSERT_TRUE(writer) << error;
  EXPECT_EQ(writer->name(), "rt/robot9/cmd_vel");
  auto reader = Reader<T>::Create(*participant_, "/robot9/cmd_vel", Profile::kSensorData, &error);
  ASSERT_TRUE(reader) << error;
  ASSERT_TRUE(WaitMatched(*reader, *writer, std::chrono::seconds(5)));
  T t{};
  t.linear.y = 0.125;
  ASSERT_TRUE(writer->Write(t, &error)) << error;
  std::vector<double> got;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (got.empty() && std::chrono::steady_clock::now() < until) {
    reader->Take([&](const T& s) { got.push_back(s.linear.y); });
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_EQ(got, std::vector<double>{0.125});
  // A reliable reader does not take a best-effort writer.
  auto be = Writer<T>::Create(*participant_, "/robot9/other", Profile::kSensorData, &error);
  auto rel = Reader<T>::Create(*participant_, "/robot9/other", Profile::kDefault, &error);
  ASSERT_TRUE(be && rel) << error;
  EXPECT_FALSE(WaitMatched(*rel, *be, std::chrono::milliseconds(300)));
  EXPECT_FALSE(Writer<T>::Create(*participant_, "robot9/cmd_vel", Profile::kDefault, &error));
  EXPECT_NE(error.find("not absolute"), std::string::npos) << error;
}

}  // namespace
}  // namespace corral::net
