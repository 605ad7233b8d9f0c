// Tests of the ROS 2 CDR messages: known-answer bytes worked out by hand
// from the CDR rules, round trips of every type, stamps, and refusals of
// short or foreign bytes. (tests/datasets/mcap_npm_test.cc checks the same
// bytes against an independent implementation.)
#include "corral/datasets/ros2_messages.h"

#include <random>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace corral::ros2 {
namespace {

using ::testing::HasSubstr;

TEST(Ros2Messages, PoseStampedKnownBytes) {
  PoseStamped p;
  p.header.stamp = {1, 2};
  p.header.frame_id = "w";
  p.position = {1.5, 0, 0};
  const std::vector<uint8_t> expected = {
      0x00, 0x01, 0x00, 0x00,                       // CDR_LE
      1,    0,    0,    0,    2,   0, 0,    0,      // sec, nanosec
      2,    0,    0,    0,    'w', 0, 0,    0,      // "w" with its NUL, 2 bytes to align 8
      0,    0,    0,    0,    0,   0, 0xF8, 0x3F,   // x = 1.5
      0,    0,    0,    0,    0,   0, 0,    0,      // y
      0,    0,    0,    0,    0,   0, 0,    0,      // z
      0,    0,    0,    0,    0,   0, 0,    0,      // qx
      0,    0,    0,    0,    0,   0, 0,    0,      // qy
      0,    0,    0,    0,    0,   0, 0,    0,      // qz
      0,    0,    0,    0,    0,   0, 0xF0, 0x3F};  // qw = 1
  EXPECT_EQ(Encode(p), expected);
}

TEST(Ros2Messages, CompressedImageKnownBytes) {
  CompressedImage m;
  m.format = "png";
  m.data = {9, 8};
  const std::vector<uint8_t> expected = {
      0x00, 0x01, 0x00, 0x00, 0,   0,   0,   0, 0, 0, 0, 0, 1, 0, 0, 0, 0,  // frame_id ""
      0,    0,    0,                                                        // align 4
      4,    0,    0,    0,    'p', 'n', 'g', 0, 2, 0, 0, 0, 9, 8};
  EXPECT_EQ(Encode(m), expected);
}

TEST(Ros2Messages, StampsSplitIntoSecondsAndNanoseconds) {
  EXPECT_EQ(ToTime(Nanoseconds(1'500'000'001)).sec, 1);
  EXPECT_EQ(ToTime(Nanoseconds(1'500'000'001)).nanosec, 500'000'001u);
  EXPECT_EQ(ToTime(Nanoseconds(-1)).sec, -1);
  EXPECT_EQ(ToTime(Nanoseconds(-1)).nanosec, 999'999'999u);
  std::mt19937_64 rng(3);
  for (int k = 0; k < 1000; ++k) {
    const Nanoseconds t(static_cast<int64_t>(rng() % 4'000'000'000'000'000'000ull) -
                        2'000'000'000'000'000'000ll);
    EXPECT_EQ(FromTime(ToTime(t)), t);
    EXPECT_LT(ToTime(t).nanosec, 1'000'000'000u);
  }
}

TEST(Ros2Messages, EveryTypeRoundTrips) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1e3, 1e3);
  auto below = [&](uint32_t n) { return static_cast<uint32_t>(rng() % n); };
  for (int trial = 0; trial < 50; ++trial) {
    Header h{{static_cast<int32_t>(rng()), static_cast<uint32_t>(below(1'000'000'000))},
             std::string(below(9), 'f')};
    std::vector<uint8_t> bytes(below(50));
    for (uint8_t& b : bytes) b = static_cast<uint8_t>(rng());
    std::string error;

    CompressedImage c{h, std::string(below(5), 'x'), bytes};
    CompressedImage c2;
    ASSERT_TRUE(Decode(Encode(c), &c2, &error)) << error;
    EXPECT_EQ(c2.header.stamp.sec, h.stamp.sec);
    EXPECT_EQ(c2.header.stamp.nanosec, h.stamp.nanosec);
    EXPECT_EQ(c2.header.frame_id, h.frame_id);
    EXPECT_EQ(c2.format, c.format);
    EXPECT_EQ(c2.data, c.data);

    Image i{h, below(100), below(100), "mono8", static_cast<uint8_t>(below(2)), below(300), bytes};
    Image i2;
    ASSERT_TRUE(Decode(Encode(i), &i2, &error)) << error;
    EXPECT_EQ(i2.height, i.height);
    EXPECT_EQ(i2.width, i.width);
    EXPECT_EQ(i2.encoding, i.encoding);
    EXPECT_EQ(i2.is_bigendian, i.is_bigendian);
    EXPECT_EQ(i2.step, i.step);
    EXPECT_EQ(i2.data, i.data);

    CameraInfo ci;
    ci.header = h;
    ci.height = below(1000);
    ci.width = below(1000);
    ci.distortion_model = "plumb_bob";
    ci.d.resize(below(6));
    for (double& x : ci.d) x = u(rng);
    for (double& x : ci.k) x = u(rng);
    for (double& x : ci.r) x = u(rng);
    for (double& x : ci.p) x = u(rng);
    ci.binning_x = below(4);
    ci.binning_y = below(4);
    ci.roi = {below(9), below(9), below(9), below(9), below(2) == 0};
    CameraInfo ci2;
    ASSERT_TRUE(Decode(Encode(ci), &ci2, &error)) << error;
    EXPECT_EQ(ci2.distortion_model, ci.distortion_model);
    EXPECT_EQ(ci2.d, ci.d);
    EXPECT_EQ(ci2.k, ci.k);
    EXPECT_EQ(ci2.r, ci.r);
    EXPECT_EQ(ci2.p, ci.p);
    EXPECT_EQ(ci2.binning_x, ci.binning_x);
    EXPECT_EQ(ci2.binning_y, ci.binning_y);
    EXPECT_EQ(ci2.roi.x_offset, ci.roi.x_offset);
    EXPECT_EQ(ci2.roi.width, ci.roi.width);
    EXPECT_EQ(ci2.roi.do_rectify, ci.roi.do_rectify);

    PoseStamped p{h, {u(rng), u(rng), u(rng)}, {u(rng), u(rng), u(rng), u(rng)}};
    PoseStamped p2;
    ASSERT_TRUE(Decode(Encode(p), &p2, &error)) << error;
    EXPECT_EQ(p2.position, p.position);
    EXPECT_EQ(p2.orientation, p.orientation);
  }
}

TEST(Ros2Messages, RefusesShortOrForeignBytes) {
  Image i;
  i.encoding = "rgb8";
  i.data = std::vector<uint8_t>(12, 7);
  std::vector<uint8_t> bytes = Encode(i);
  std::string error;
  Image out;
  for (size_t cut = 0; cut < bytes.size(); ++cut) {
    EXPECT_FALSE(Decode(std::span(bytes).first(cut), &out, &error)) << cut;
  }
  bytes.resize(bytes.size() - 1);
  EXPECT_FALSE(Decode(bytes, &out, &error));
  EXPECT_THAT(error, HasSubstr("data at byte"));
  EXPECT_THAT(error, HasSubstr("runs past the message's end"));
  std::vector<uint8_t> big_endian = Encode(i);
  big_endian[1] = 0x00;  // CDR_BE
  EXPECT_FALSE(Decode(big_endian, &out, &error));
  EXPECT_THAT(error, HasSubstr("encapsulation"));
}

TEST(Ros2Messages, DefinitionsNameEveryDependency) {
  EXPECT_THAT(Definition(PoseStamped{}), HasSubstr("\nMSG: geometry_msgs/Quaternion\n"));
  EXPECT_THAT(Definition(PoseStamped{}), HasSubstr("\nMSG: builtin_interfaces/Time\n"));
  EXPECT_THAT(Definition(CameraInfo{}), HasSubstr("\nMSG: sensor_msgs/RegionOfInterest\n"));
  EXPECT_EQ(Definition(Image{}).rfind("std_msgs/Header header\n", 0), 0u);
}

}  // namespace
}  // namespace corral::ros2
