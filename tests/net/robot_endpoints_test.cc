// The endpoint bundles on a loopback domain of their own, one participant
// per side: what robot 1's node writes reaches robot 2's node and a listener
// topic by topic, the world's truth reaches a simulated robot, and a bad QoS
// is refused with the topic named. Every wait is bounded.
#include "corral/net/robot_endpoints.h"

#include <optional>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "corral/net/camera_image.h"
#include "corral/net/estimate.h"
#include "corral/net/observations.h"
#include "corral/net/status.h"
#include "corral/net/world_truth.h"
#include "net/frames.h"
#include "net/loopback_domain.h"

namespace corral::net {
namespace {

using testing::TestDomain;
using testing::WaitFor;

const std::vector<int> kTeam = {1, 2};

class RobotEndpointsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string error;
    const int salt = ::testing::UnitTest::GetInstance()->random_seed() + 141;
    domain_ = TestDomain(salt, &error);
    ASSERT_TRUE(domain_) << error;
    for (std::optional<Participant>* p : {&robot1_, &robot2_, &listener_}) {
      *p = Participant::Create(domain_->id(), &error);
      ASSERT_TRUE(*p) << error;
    }
  }
  // Entities go before their participants, participants before the domain.
  void TearDown() override {
    reader_.reset();
    truth_.reset();
    two_.reset();
    one_.reset();
    listener_.reset();
    robot2_.reset();
    robot1_.reset();
    domain_.reset();
  }

  std::optional<Domain> domain_;
  std::optional<Participant> robot1_, robot2_, listener_;
  std::optional<RobotEndpoints> one_, two_;
  std::optional<Endpoint<corral_WorldTruth>> truth_;
  std::optional<TeamReaders> reader_;
};

TEST_F(RobotEndpointsTest, WhatOneRobotWritesReachesItsNeighbourAndAListener) {
  std::string error;
  one_ = RobotEndpoints::Open(*robot1_, true, &error);
  ASSERT_TRUE(one_) << error;
  two_ = RobotEndpoints::Open(*robot2_, false, &error);
  ASSERT_TRUE(two_) << error;
  TeamReadersOptions options;
  options.history_depth = 8;
  options.commands = options.world_truth = options.images = true;
  reader_ = TeamReaders::Open(*listener_, options, &error);
  ASSERT_TRUE(reader_) << error;
  truth_ = Endpoint<corral_WorldTruth>::Open(*listener_, Role::kWrite, &error);
  ASSERT_TRUE(truth_) << error;
  // Observations: each robot's reader hears both writers (its own too),
  // the listener's both; the others one writer each.
  ASSERT_TRUE(WaitFor([&] {
    return one_->observations().writer().MatchedReaders() == 3 &&
           two_->observations().reader().MatchedWriters() == 2 &&
           reader_->observations().MatchedWriters() == 2 &&
           reader_->status().MatchedWriters() == 2 && reader_->commands().MatchedWriters() == 2 &&
           reader_->estimates().MatchedWriters() == 2 && reader_->images().MatchedWriters() == 2 &&
           truth_->writer().MatchedReaders() == 2 && reader_->truth().MatchedWriters() == 1;
  })) << "the bundles did not match";

  const FrameDetections frame = testing::RandomFrame(7, 1, kTeam);
  ObservationsMessage observations;
  ASSERT_TRUE(observations.Assign(frame, 3, &error)) << error;
  ASSERT_TRUE(one_->observations().writer().Write(observations.sample(), &error)) << error;
  ControllerOutput u;
  u.u = Vec2(0.1, -0.2);
  u.mode = Mode::kGoToGoal;
  ASSERT_TRUE(one_->PublishControl(1, Nanoseconds(5000), 4, &u, true, &error)) << error;
  TeamEstimate estimate;
  estimate.stamp = Nanoseconds(5000);
  EstimateMessage estimate_message;
  estimate_message.Assign(1, 4, estimate);
  ASSERT_TRUE(one_->estimates().writer().Write(estimate_message.sample(), &error)) << error;
  CameraSensor sensor;
  sensor.intrinsics = {1.0, 100.0, 100.0, 8.0, 8.0};
  sensor.width = sensor.height = 16;
  std::vector<uint8_t> png;
  ASSERT_TRUE(cv::imencode(".png", cv::Mat(16, 16, CV_8UC3, cv::Scalar(9, 8, 7)), png));
  ImageMessage image;
  ASSERT_TRUE(image.Assign(1, Nanoseconds(5000), 0, sensor, png, &error)) << error;
  ASSERT_TRUE(one_->images().writer().Write(image.sample(), &error)) << error;
  TruthMessage truth;
  truth.Assign(Nanoseconds(6000), 0, Pose2(1, 2, 0.5), {{1, Pose2(0, 1, 0)}, {2, Pose2(2, 0, 1)}},
               false);
  ASSERT_TRUE(truth_->writer().Write(truth.sample(), &error)) << error;

  // Robot 2 hears robot 1's frame bit-exact.
  std::optional<FrameDetections> heard;
  ObservationFilter filter({kTeam});
  EXPECT_TRUE(WaitFor([&] {
    two_->observations().reader().Take([&](const corral_Observations& s, const auto& info) {
      if (info.valid_data) heard = filter.Accept(s, frame.stamp);
    });
    return heard.has_value();
  })) << "robot 2 heard nothing";
  if (heard) testing::ExpectSameFrame(frame, *heard);
  // Robot 1, simulated, has the world's truth.
  std::optional<TruthView> world;
  EXPECT_TRUE(WaitFor([&] {
    one_->truth().reader().Take([&](const corral_WorldTruth& s, const auto& info) {
      if (info.valid_data) world = ReadTruth(s, kTeam, &error);
    });
    return world.has_value();
  })) << "robot 1 had no truth";
  if (world) {
    EXPECT_EQ(world->stamp, Nanoseconds(6000));
    EXPECT_EQ(world->robots.at(2).theta, 1.0);
  }
  // The listener has every topic.
  std::optional<StatusView> status;
  std::optional<CommandView> command;
  std::optional<EstimateView> estimate_view;
  std::optional<ImageView> image_view;
  int observed = 0;
  EXPECT_TRUE(WaitFor([&] {
    reader_->observations().Take(
        [&](const auto&, const auto& info) { observed += info.valid_data; });
    reader_->status().Take([&](const corral_RobotStatus& s, const auto& info) {
      if (info.valid_data) status = ReadStatus(s, kTeam, &error);
    });
    reader_->commands().Take([&](const corral_VelocityCommand& s, const auto& info) {
      if (info.valid_data) command = ReadCommand(s, kTeam, &error);
    });
    reader_->estimates().Take([&](const corral_TeamEstimate& s, const auto& info) {
      if (info.valid_data) estimate_view = ReadEstimate(s, kTeam, &error);
    });
    reader_->images().Take([&](const corral_CameraImage& s, const auto& info) {
      if (info.valid_data) image_view = ReadImage(s, kTeam, &error);
    });
    return observed && status && command && estimate_view && image_view;
  })) << "the listener missed a topic: "
      << error;
  if (status) {
    EXPECT_STREQ(status->mode, "GoToGoal");
    EXPECT_TRUE(status->goal_known);
  }
  if (command) {
    EXPECT_EQ(command->stamp, Nanoseconds(5000));
    EXPECT_EQ(command->u, Vec2(0.1, -0.2));
  }
  if (estimate_view) {
    EXPECT_EQ(estimate_view->seq, 4u);
  }
  if (image_view) {
    EXPECT_EQ(image_view->png, png);
  }
}

TEST_F(RobotEndpointsTest, ARobotWithoutOutputPublishesStoppedAndStill) {
  std::string error;
  one_ = RobotEndpoints::Open(*robot1_, false, &error);
  ASSERT_TRUE(one_) << error;
  TeamReadersOptions options;
  options.commands = true;
  reader_ = TeamReaders::Open(*listener_, options, &error);
  ASSERT_TRUE(reader_) << error;
  ASSERT_TRUE(WaitFor([&] {
    return reader_->status().MatchedWriters() == 1 && reader_->commands().MatchedWriters() == 1;
  }));
  ASSERT_TRUE(one_->PublishControl(1, Nanoseconds(7), 1, nullptr, false, &error)) << error;
  std::optional<StatusView> status;
  std::optional<CommandView> command;
  EXPECT_TRUE(WaitFor([&] {
    reader_->status().Take([&](const corral_RobotStatus& s, const auto& info) {
      if (info.valid_data) status = ReadStatus(s, kTeam, &error);
    });
    reader_->commands().Take([&](const corral_VelocityCommand& s, const auto& info) {
      if (info.valid_data) command = ReadCommand(s, kTeam, &error);
    });
    return status && command;
  }));
  ASSERT_TRUE(status && command);
  EXPECT_STREQ(status->mode, "Stopped");
  EXPECT_FALSE(status->controller_mode);
  EXPECT_EQ(command->u, Vec2::Zero());
}

TEST_F(RobotEndpointsTest, ABadQosIsRefusedNamingTheTopic) {
  std::string error;
  QosOptions qos = ObservationsQosOptions();
  qos.history_depth = 0;
  EXPECT_FALSE(Endpoint<corral_Observations>::Open(*robot1_, Role::kRead, &error, qos));
  EXPECT_NE(error.find("corral/observations"), std::string::npos) << error;
  EXPECT_NE(error.find("history_depth"), std::string::npos) << error;
}

}  // namespace
}  // namespace corral::net
