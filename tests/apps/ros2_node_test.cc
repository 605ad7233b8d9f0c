// `corral node --ros2` end to end, as a ROS 2 system would drive it, with no
// ROS installed: this test acts as robot 1's ROS 2 camera driver, publishing
// the shipped sample's frames as sensor_msgs/Image (bgr8) on
// rt/robot1/image_raw, stamped on the wall clock at the recording's pace; a
// `corral node --ros2 --camera ros2:/robot1/image_raw` runs on them, and the
// test listens on rt/robot1/cmd_vel (Twist), the pose topics and
// /diagnostics. The estimates are checked against the sample's ground truth
// at their stamps. Bounded: 40 frames, every wait with a deadline. Also a
// node on a CompressedImage topic, a camera in an encoding it does not
// read, and the refusals of the ROS 2 options.
#include <yaml-cpp/yaml.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>
#include <thread>

#include <gtest/gtest.h>

#include "child_process.h"
#include "command_test.h"
#include "corral/datasets/dataset.h"
#include "corral/datasets/frame_reader.h"
#include "corral/net/loopback.h"
#include "corral/net/ros2.h"

namespace corral::testing {
namespace {

using namespace corral::net;
using namespace corral::net::ros2;
const fs::path kSample = fs::path(CORRAL_SOURCE_DIR) / "datasets" / "sample";

Nanoseconds Now() {
  return std::chrono::duration_cast<Nanoseconds>(
      std::chrono::system_clock::now().time_since_epoch());
}

struct Received {
  Nanoseconds stamp;
  Pose2 pose;
  Eigen::Matrix3d covariance;
  std::string frame_id;
};

TEST(Ros2Node, DrivenByARos2CameraItPublishesCommandsAndEstimates) {
  std::vector<DatasetProblem> problems;
  const std::optional<Dataset> dataset = Dataset::Open(kSample, &problems);
  ASSERT_TRUE(dataset);
  const int salt = ::testing::UnitTest::GetInstance()->random_seed() + 139;
  const uint32_t domain_id = TestDomainId(salt);
  const std::string tag = TestTag(salt);
  std::optional<Domain> domain;
  std::string error;
  auto participant = JoinDomain(domain_id, tag, &domain, &error);
  ASSERT_TRUE(participant) << error;
  auto camera = Writer<sensor_msgs_msg_dds__Image_>::Create(*participant, "/robot1/image_raw",
                                                            Profile::kSensorData, &error);
  ASSERT_TRUE(camera) << error;
  auto odom = Writer<nav_msgs_msg_dds__Odometry_>::Create(*participant, "/robot1/odom",
                                                          Profile::kSensorData, &error);
  ASSERT_TRUE(odom) << error;
  using PoseT = geometry_msgs_msg_dds__PoseWithCovarianceStamped_;
  auto cmd_vel = Reader<geometry_msgs_msg_dds__Twist_>::Create(*participant, "/robot1/cmd_vel",
                                                               Profile::kDefault, &error);
  auto object =
      Reader<PoseT>::Create(*participant, "/robot1/object/pose", Profile::kDefault, &error);
  auto robot2 =
      Reader<PoseT>::Create(*participant, "/robot1/robot2/pose", Profile::kDefault, &error);
  auto robot3 =
      Reader<PoseT>::Create(*participant, "/robot1/robot3/pose", Profile::kDefault, &error);
  auto diagnostics = Reader<diagnostic_msgs_msg_dds__DiagnosticArray_>::Create(
      *participant, "/diagnostics", Profile::kDefault, &error);
  ASSERT_TRUE(cmd_vel && object && robot2 && robot3 && diagnostics) << error;

  const fs::path out =
      fs::temp_directory_path() / ("corral-ros2-node-" + std::to_string(::getpid()) + ".json");
  const fs::path err = fs::path(out).replace_extension(".err");
  ChildProcess node(
      {"--id", "1", "--camera", "ros2:/robot1/image_raw", "--team",
       (kSample / "team.yaml").string(), "--sensor",
       (CameraFolder(kSample, 1) / "sensor.yaml").string(), "--ros2", "--odom", "/robot1/odom",
       "--domain", std::to_string(domain_id), "--loopback", tag, "--world-timeout", "3", "--json"},
      out, "node", err);
  ASSERT_TRUE(node.started());
  const auto discovery = Clock::now() + std::chrono::seconds(30);
  while (Clock::now() < discovery &&
         (camera->MatchedReaders() < 1 || cmd_vel->MatchedWriters() < 1 ||
          object->MatchedWriters() < 1 || diagnostics->MatchedWriters() < 1)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_GE(camera->MatchedReaders(), 1) << "the node never subscribed to rt/robot1/image_raw";
  ASSERT_GE(cmd_vel->MatchedWriters(), 1) << "the node never published rt/robot1/cmd_vel";

  std::vector<geometry_msgs_msg_dds__Twist_> twists;
  std::map<std::string, std::vector<Received>> poses;
  std::vector<std::string> statuses;
  const auto take = [&] {
    cmd_vel->Take([&](const geometry_msgs_msg_dds__Twist_& t) { twists.push_back(t); });
    const std::vector<std::pair<std::string, const Reader<PoseT>*>> pose_readers = {
        {"object", &*object}, {"robot2", &*robot2}, {"robot3", &*robot3}};
    for (const auto& [name, reader] : pose_readers) {
      reader->Take([&, name = name](const PoseT& p) {
        std::string why;
        const auto planar = ReadPose(p.pose, &why);
        ASSERT_TRUE(planar) << name << ": " << why;
        poses[name].push_back(
            {*FromTime(p.header.stamp), planar->first, planar->second, p.header.frame_id});
      });
    }
    diagnostics->Take([&](const diagnostic_msgs_msg_dds__DiagnosticArray_& d) {
      ASSERT_EQ(d.status._length, 1u);
      const auto& s = d.status._buffer[0];
      std::string text = std::string(s.name) + "|" + s.hardware_id + "|";
      for (uint32_t i = 0; i < s.values._length; ++i) {
        text += std::string(s.values._buffer[i].key) + "=" + s.values._buffer[i].value + ";";
      }
      statuses.push_back(text);
    });
  };

  // The driver: the sample's first 40 frames of robot 1 at their own pace.
  constexpr int kFrames = 40;
  std::vector<CameraFrame> frames = dataset->Frames(1);
  frames.resize(kFrames);
  FrameReader::Options options;
  options.prefetch = 2;
  FrameReader reader(frames, options);
  const Nanoseconds t0 = frames.front().stamp;
  const Nanoseconds base = Now() + std::chrono::milliseconds(200);
  ImageMessage message;
  OdometryMessage odometry;
  // The robot's body velocity from its ground truth, as its wheels would
  // measure it (covariance left zero: the node's default).
  const auto velocity = [&](Nanoseconds t) {
    const Nanoseconds dt = std::chrono::milliseconds(50);
    const auto a = dataset->GroundTruthAt("robot1", t - dt),
               b = dataset->GroundTruthAt("robot1", t + dt);
    BodyVelocity v;
    if (a && b) {
      const Pose2 d = a->Inverse() * *b;
      v.twist << d.t.x() / 0.1, d.t.y() / 0.1, WrapAngle(d.theta) / 0.1;
    }
    return v;
  };
  std::vector<uint8_t> bytes;
  while (std::optional<DecodedFrame> f = reader.Next()) {
    ASSERT_TRUE(f->error.empty()) << f->error;
    const Nanoseconds stamp = base + (f->frame.stamp - t0);
    while (Now() < stamp) {
      take();
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    const cv::Mat& bgr = f->image;
    bytes.assign(bgr.datastart, bgr.dataend);
    message.AssignRaw(stamp, "robot1/camera", "bgr8", static_cast<uint32_t>(bgr.cols),
                      static_cast<uint32_t>(bgr.rows), static_cast<uint32_t>(bgr.step[0]), bytes);
    odometry.Assign(stamp, "robot1/odom", "robot1/base_link", velocity(f->frame.stamp));
    ASSERT_TRUE(odom->Write(odometry.sample(), &error)) << error;
    ASSERT_TRUE(camera->Write(message.raw(), &error)) << error;
  }
  // Every sample taken as it comes: the readers keep the last 10.
  int status = -1;
  for (const auto until = Clock::now() + std::chrono::seconds(60);
       status < 0 && Clock::now() < until;) {
    take();
    status = node.WaitUntil(Clock::now() + std::chrono::milliseconds(20));
  }
  take();
  std::ifstream in(out), in_err(err);
  const std::string json{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  const std::string stderr_text{std::istreambuf_iterator<char>(in_err),
                                std::istreambuf_iterator<char>()};
  fs::remove(out);
  fs::remove(err);
  ASSERT_EQ(status, 0) << stderr_text << json;
  const YAML::Node summary = YAML::Load(json);
  const int frames_done = summary["frames"].as<int>();
  EXPECT_GE(frames_done, kFrames / 2) << json;
  EXPECT_LE(frames_done, kFrames) << json;
  EXPECT_GE(summary["odometry_used"].as<int>(), frames_done / 2) << json;
  EXPECT_EQ(summary["odometry_refused"].as<int>(), 0) << json;

  // One command per frame, sane for a holonomic robot.
  EXPECT_EQ(static_cast<int>(twists.size()), frames_done);
  std::cout << frames_done << " frames, " << twists.size() << " commands, " << statuses.size()
            << " diagnostics, odometry used in " << summary["odometry_used"].as<int>() << "\n";
  int moving = 0;
  for (const auto& t : twists) {
    ASSERT_TRUE(std::isfinite(t.linear.x) && std::isfinite(t.linear.y));
    EXPECT_LT(std::hypot(t.linear.x, t.linear.y), 1.0);
    EXPECT_EQ(t.linear.z, 0.0);
    EXPECT_EQ(t.angular.z, 0.0);
    moving += std::hypot(t.linear.x, t.linear.y) > 1e-4;
  }
  EXPECT_GT(moving, 0) << "every command was zero";

  // Estimates in robot 1's frame, against the truth at their stamps.
  ASSERT_GE(poses["object"].size(), static_cast<size_t>(frames_done / 2)) << json;
  const auto truth_in_robot1 = [&](const std::string& entity, Nanoseconds stamp) {
    const Nanoseconds t = stamp - base + t0;
    const auto self = dataset->GroundTruthAt("robot1", t);
    const auto other = dataset->GroundTruthAt(entity, t);
    EXPECT_TRUE(self && other) << entity;
    return self->Inverse() * *other;
  };
  for (const auto& [name, bound_m] :
       {std::pair{"object", 0.05}, std::pair{"robot2", 0.15}, std::pair{"robot3", 0.15}}) {
    SCOPED_TRACE(name);
    double worst = 0;
    for (const Received& r : poses[name]) {
      EXPECT_EQ(r.frame_id, "robot1/base_link");
      EXPECT_GT(r.covariance(0, 0), 0.0);
      EXPECT_GT(r.covariance(1, 1), 0.0);
      const Pose2 truth = truth_in_robot1(name, r.stamp);
      worst = std::max(worst, (r.pose.t - truth.t).norm());
      EXPECT_LT((r.pose.t - truth.t).norm(), bound_m) << r.stamp.count();
    }
    std::cout << name << ": " << poses[name].size() << " poses, worst position error "
              << 100 * worst << " cm\n";
  }
  EXPECT_FALSE(poses["robot2"].empty() && poses["robot3"].empty()) << "no neighbour estimate";

  ASSERT_EQ(static_cast<int>(statuses.size()), frames_done);
  for (const std::string& s : statuses) {
    EXPECT_EQ(s.rfind("corral: robot1|robot1|mode=", 0), 0u) << s;
  }
}

// A node on a CompressedImage topic (image_transport's /compressed, PNG as
// the sample stores it), and a camera in an encoding it does not read.
class Ros2NodeCamera : public CommandTest {
 protected:
  void SetUp() override {
    CommandTest::SetUp();
    salt_ = ::testing::UnitTest::GetInstance()->random_seed() + 140;
    std::string error;
    participant_ = JoinDomain(TestDomainId(salt_), TestTag(salt_), &domain_, &error);
    ASSERT_TRUE(participant_) << error;
  }
  // `corral node` on robot 1's camera `topic`, stdout and stderr in files.
  std::unique_ptr<ChildProcess> Start(const std::string& topic) {
    return std::make_unique<ChildProcess>(
        std::vector<std::string>{"--id", "1", "--camera", "ros2:" + topic, "--team",
                                 (kSample / "team.yaml").string(), "--sensor",
                                 (CameraFolder(kSample, 1) / "sensor.yaml").string(), "--ros2",
                                 "--domain", std::to_string(TestDomainId(salt_)), "--loopback",
                                 TestTag(salt_), "--world-timeout", "2", "--json"},
        root_ / "out.json", "node", root_ / "err.txt");
  }
  template <class W>
  bool Matched(const W& writer) {
    const auto until = Clock::now() + std::chrono::seconds(30);
    while (Clock::now() < until && writer.MatchedReaders() < 1) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    // The node's reader learns of the writer on its own: a little later.
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    return writer.MatchedReaders() >= 1;
  }
  std::string Text(const std::string& name) {
    std::ifstream in(root_ / name);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  }
  int salt_ = 0;
  std::optional<Domain> domain_;
  std::optional<Participant> participant_;
};

TEST_F(Ros2NodeCamera, CompressedPngFrames) {
  std::string error;
  auto camera = Writer<sensor_msgs_msg_dds__CompressedImage_>::Create(
      *participant_, "/robot1/image_raw/compressed", Profile::kDefault, &error);
  auto cmd_vel = Reader<geometry_msgs_msg_dds__Twist_>::Create(*participant_, "/robot1/cmd_vel",
                                                               Profile::kDefault, &error);
  ASSERT_TRUE(camera && cmd_vel) << error;
  auto node = Start("/robot1/image_raw/compressed");
  ASSERT_TRUE(Matched(*camera)) << Text("err.txt");
  std::vector<DatasetProblem> problems;
  const std::optional<Dataset> dataset = Dataset::Open(kSample, &problems);
  ASSERT_TRUE(dataset);
  constexpr int kFrames = 10;
  ImageMessage message;
  int commands = 0;
  const Nanoseconds base = Now();
  for (int k = 0; k < kFrames; ++k) {
    const CameraFrame& f = dataset->Frames(1)[static_cast<size_t>(k)];
    std::ifstream in(f.image, std::ios::binary);
    const std::vector<uint8_t> png{std::istreambuf_iterator<char>(in),
                                   std::istreambuf_iterator<char>()};
    message.AssignCompressed(base + (f.stamp - dataset->Frames(1)[0].stamp), "robot1/camera",
                             "bgr8; png compressed bgr8", png);
    ASSERT_TRUE(camera->Write(message.compressed(), &error)) << error;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    commands += cmd_vel->Take([](const geometry_msgs_msg_dds__Twist_&) {});
  }
  int status = -1;
  for (const auto until = Clock::now() + std::chrono::seconds(30);
       status < 0 && Clock::now() < until;) {
    commands += cmd_vel->Take([](const geometry_msgs_msg_dds__Twist_&) {});
    status = node->WaitUntil(Clock::now() + std::chrono::milliseconds(20));
  }
  commands += cmd_vel->Take([](const geometry_msgs_msg_dds__Twist_&) {});
  ASSERT_EQ(status, 0) << Text("err.txt");
  const YAML::Node summary = YAML::Load(Text("out.json"));
  const int frames = summary["frames"].as<int>();
  EXPECT_GE(frames, kFrames - 2) << Text("out.json");
  EXPECT_LE(frames, kFrames) << Text("out.json");
  EXPECT_EQ(commands, frames);
}

TEST_F(Ros2NodeCamera, AnEncodingItDoesNotReadIsNamed) {
  std::string error;
  auto camera = Writer<sensor_msgs_msg_dds__Image_>::Create(*participant_, "/robot1/image_raw",
                                                            Profile::kDefault, &error);
  ASSERT_TRUE(camera) << error;
  auto node = Start("/robot1/image_raw");
  ASSERT_TRUE(Matched(*camera)) << Text("err.txt");
  ImageMessage message;
  const std::vector<uint8_t> yuv(640 * 480 * 2, 128);
  message.AssignRaw(Now(), "robot1/camera", "yuv422", 640, 480, 1280, yuv);
  int status = -1;
  for (const auto until = Clock::now() + std::chrono::seconds(30);
       status < 0 && Clock::now() < until;) {
    ASSERT_TRUE(camera->Write(message.raw(), &error)) << error;
    status = node->WaitUntil(Clock::now() + std::chrono::milliseconds(100));
  }
  EXPECT_EQ(status, kExitFailure);
  EXPECT_NE(Text("err.txt").find("/robot1/image_raw: encoding: 'yuv422' is not read"),
            std::string::npos)
      << Text("err.txt");
}

TEST_F(CommandTest, Ros2OptionsAreRefusedWithTheReason) {
  const std::string team = (kSample / "team.yaml").string();
  const std::string sensor = (CameraFolder(kSample, 1) / "sensor.yaml").string();
  const std::vector<std::pair<std::vector<std::string>, std::string>> bad = {
      {{"--camera", "ros2:/robot1/image-raw", "--team", team, "--sensor", sensor},
       "--camera: ROS name '/robot1/image-raw': character '-'"},
      {{"--camera", "ros2:/robot1/image_raw", "--team", team}, "needs --sensor"},
      {{"--camera", "ros2:/robot1/image_raw", "--sensor", sensor}, "needs --team"},
      {{"--camera", "dataset:" + kSample.string(), "--ros2", "--ros-namespace", "robot1"},
       "--ros-namespace: ROS name 'robot1': not absolute"},
      {{"--camera", "dataset:" + kSample.string(), "--odom", "/robot1/odom/"},
       "--odom: ROS name '/robot1/odom/': ends with '/'"},
  };
  for (const auto& [args, why] : bad) {
    std::vector<std::string> all = {"node", "--id", "1"};
    all.insert(all.end(), args.begin(), args.end());
    EXPECT_EQ(Run(all), kExitRefused) << why;
    EXPECT_NE(err_.str().find(why), std::string::npos) << err_.str();
  }
}

}  // namespace
}  // namespace corral::testing
