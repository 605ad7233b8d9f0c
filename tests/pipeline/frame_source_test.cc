// The camera sources behind FrameSource and the `--camera` spec: a dataset
// played at its own stamps gives the frames and images `corral replay`
// decodes, paced on the wall clock; the simulated camera renders exactly
// the instants its callback hands it; the spec's forms and its refusals.
#include <gtest/gtest.h>

#include <chrono>
#include <deque>
#include <opencv2/core.hpp>

#include "corral/pipeline/frame_source.h"

namespace corral {
namespace {

namespace fs = std::filesystem;
const fs::path kSample = fs::path(CORRAL_SOURCE_DIR) / "datasets" / "sample";

TEST(CameraSpec, TheFormsItTakes) {
  std::string error;
  std::optional<CameraSpec> c = ParseCameraSpec("dataset:/data/run 1", &error);
  ASSERT_TRUE(c) << error;
  EXPECT_EQ(c->kind, CameraSpec::Kind::kDataset);
  EXPECT_EQ(c->path, "/data/run 1");
  c = ParseCameraSpec("v4l2:/dev/video2", &error);
  ASSERT_TRUE(c) << error;
  EXPECT_EQ(c->kind, CameraSpec::Kind::kV4l2);
  EXPECT_EQ(c->path, "/dev/video2");
  c = ParseCameraSpec("sim", &error);
  ASSERT_TRUE(c) << error;
  EXPECT_EQ(c->kind, CameraSpec::Kind::kSim);
  EXPECT_EQ(c->width, 640);
  EXPECT_EQ(c->height, 480);
  c = ParseCameraSpec("sim:1024x768", &error);
  ASSERT_TRUE(c) << error;
  EXPECT_EQ(c->width, 1024);
  EXPECT_EQ(c->height, 768);
  c = ParseCameraSpec("ros2:/robot3/image_raw", &error);
  ASSERT_TRUE(c) << error;
  EXPECT_EQ(c->kind, CameraSpec::Kind::kRos2);
  EXPECT_EQ(c->path, "/robot3/image_raw");
}

TEST(CameraSpec, RefusalsQuoteTheSpecAndSayWhy) {
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"usb0", "not dataset:DIR, sim, sim:WIDTHxHEIGHT, v4l2:DEVICE or ros2:TOPIC"},
      {"ros2:", "no absolute topic"},
      {"ros2:robot3/image_raw", "no absolute topic"},
      {"dataset:", "no dataset folder"},
      {"v4l2:", "no device"},
      {"sim:15x480", "WIDTHxHEIGHT of at least 16x16"},
      {"sim:640x", "WIDTHxHEIGHT"},
      {"sim:640x480x3", "WIDTHxHEIGHT"},
      {"simulated", "WIDTHxHEIGHT"},
      {"", "not dataset:DIR"},
  };
  for (const auto& [spec, reason] : bad) {
    std::string error;
    EXPECT_FALSE(ParseCameraSpec(spec, &error)) << spec;
    EXPECT_EQ(error.rfind("--camera " + spec + ": ", 0), 0u) << error;
    EXPECT_NE(error.find(reason), std::string::npos) << error;
  }
}

// The topic source hands out what its poll gives, in stamp order, ends after
// a silence once frames came, fails on a silence before any or on a bad
// frame, and gives up waiting when idle() says so.
TEST(TopicSource, FramesInStampOrderAndTheEndsOfTheStream) {
  std::deque<TopicFrame> queue;
  std::string poll_error;
  auto poll = [&](std::string* error) -> std::optional<TopicFrame> {
    if (!poll_error.empty()) {
      *error = poll_error;
      return std::nullopt;
    }
    if (queue.empty()) return std::nullopt;
    TopicFrame f = queue.front();
    queue.pop_front();
    return f;
  };
  const auto frame = [](int64_t stamp) {
    return TopicFrame{Nanoseconds(stamp), cv::Mat(4, 6, CV_8UC3, cv::Scalar(1, 2, 3))};
  };
  for (int64_t stamp : {10, 20, 20, 15, 30}) queue.push_back(frame(stamp));
  std::unique_ptr<FrameSource> source =
      MakeTopicSource("/robot1/image_raw", poll, std::chrono::milliseconds(50));
  const auto idle = [] { return true; };
  SourceFrame f;
  std::string error;
  std::vector<int64_t> stamps;
  while (source->Next(idle, &f, &error)) {
    stamps.push_back(f.stamp.count());
    EXPECT_EQ(f.image.cols, 6);
    EXPECT_FALSE(f.self);
  }
  EXPECT_EQ(error, "") << "a silence after frames ends the stream";
  EXPECT_EQ(stamps, (std::vector<int64_t>{10, 20, 30}));
  const Nanoseconds now = WallClockNow();
  EXPECT_LT(std::chrono::abs(source->Now() - now), std::chrono::seconds(1));

  source = MakeTopicSource("/robot1/image_raw", poll, std::chrono::milliseconds(20));
  EXPECT_FALSE(source->Next(idle, &f, &error));
  EXPECT_NE(error.find("/robot1/image_raw: no image for"), std::string::npos) << error;

  queue.push_back(frame(5));
  poll_error = "encoding: 'yuv422' is not read";
  source = MakeTopicSource("/robot1/image_raw", poll, std::chrono::milliseconds(20));
  EXPECT_FALSE(source->Next(idle, &f, &error));
  EXPECT_EQ(error, "/robot1/image_raw: encoding: 'yuv422' is not read");

  poll_error.clear();
  queue.clear();
  source = MakeTopicSource("/robot1/image_raw", poll, std::chrono::seconds(10));
  const auto start = std::chrono::steady_clock::now();
  EXPECT_FALSE(source->Next([] { return false; }, &f, &error));
  EXPECT_EQ(error, "");
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(1));
}

class DatasetSourceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::vector<DatasetProblem> problems;
    dataset_ = Dataset::Open(kSample, &problems);
    ASSERT_TRUE(dataset_);
  }
  std::optional<Dataset> dataset_;
};

TEST_F(DatasetSourceTest, TheRecordingsFramesAsReplayDecodesThemWithTheirTruth) {
  const int id = 2;
  FrameReader::Options reader;
  reader.prefetch = 2;
  // The source's clock starts at its creation, so the pacing is measured from
  // there (the first frame is due at once).
  const auto start = std::chrono::steady_clock::now();
  std::unique_ptr<FrameSource> source =
      MakeDatasetSource(*dataset_, id, WallClockNow(), 20.0, reader);
  const std::vector<CameraFrame>& frames = dataset_->Frames(id);
  const auto idle = [] { return true; };
  SourceFrame f;
  std::string error;
  for (size_t k = 0; k < frames.size(); ++k) {
    ASSERT_TRUE(source->Next(idle, &f, &error)) << k << ": " << error;
    EXPECT_EQ(f.stamp, frames[k].stamp);
    if (k % 17 == 0) {  // a sample of the images, against the replay's own decoding
      const DecodedFrame d = DecodeFrame(frames[k]);
      ASSERT_EQ(f.image.size(), d.image.size());
      EXPECT_EQ(cv::norm(f.image, d.image, cv::NORM_INF), 0.0) << k;
    }
    ASSERT_TRUE(f.self && f.object);
    EXPECT_EQ(f.self->t, dataset_->GroundTruthAt("robot2", f.stamp)->t);
    EXPECT_EQ(f.object->theta, dataset_->GroundTruthAt("object", f.stamp)->theta);
  }
  EXPECT_FALSE(source->Next(idle, &f, &error));
  EXPECT_TRUE(error.empty()) << error;
  // Paced: the recording's span at 20 times its speed, no faster.
  const double span = ToSeconds(frames.back().stamp - frames.front().stamp);
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_GE(wall, span / 20.0 - 0.005);
}

TEST_F(DatasetSourceTest, AnIdleThatAsksToStopEndsItWithoutAnError) {
  // Due ten seconds from now: the source waits, and the stop ends the wait.
  std::unique_ptr<FrameSource> source =
      MakeDatasetSource(*dataset_, 1, WallClockNow() + FromSeconds(10), 1.0, {});
  SourceFrame f;
  std::string error = "stale";
  int idles = 0;
  EXPECT_FALSE(source->Next([&] { return ++idles < 3; }, &f, &error));
  EXPECT_TRUE(error.empty()) << error;
  EXPECT_EQ(idles, 3);
}

TEST_F(DatasetSourceTest, ItsClockRunsAtItsSpeedFromTheSharedStart) {
  const Nanoseconds start = WallClockNow();
  std::unique_ptr<FrameSource> source = MakeDatasetSource(*dataset_, 1, start, 4.0, {});
  const Nanoseconds t0 = dataset_->Frames(1).front().stamp;
  const Nanoseconds before = WallClockNow();
  const Nanoseconds now = source->Now();
  const Nanoseconds after = WallClockNow();
  EXPECT_GE(now, t0 + 4 * (before - start));
  EXPECT_LE(now, t0 + 4 * (after - start));
}

TEST(SimSource, RendersTheInstantsItIsHandedUntilTheRunIsDone) {
  std::vector<TeamDocument> docs = LoadTeams(kSample / "team.yaml");
  ASSERT_TRUE(!docs.empty() && docs[0].team);
  const Team& team = *docs[0].team;
  std::string error;
  std::optional<SimCamera> camera =
      SimCamera::Create(team, 3, 96, 72, SimCameraOptions(team), &error);
  ASSERT_TRUE(camera) << error;
  // The same camera again, to render what the source should hand out.
  std::optional<SimCamera> reference =
      SimCamera::Create(team, 3, 96, 72, SimCameraOptions(team), &error);
  ASSERT_TRUE(reference) << error;
  std::map<int, Pose2> robots;
  for (const Robot& r : team.scene.robots) robots[r.id] = r.pose;
  std::vector<TruthInstant> world = {
      {FromSeconds(0.1), team.scene.object_pose, robots, false},
      {FromSeconds(0.1), team.scene.object_pose, robots, false},  // not new: skipped
      {FromSeconds(0.2), Pose2(0.05, 0, 0.1), robots, false},
      {FromSeconds(0.3), Pose2(), robots, true},
  };
  size_t next = 0;
  int polls = 0;
  TruthPoll poll = [&]() -> std::optional<TruthInstant> {
    // Nothing on every other poll: the source waits for the world.
    if (++polls % 2 || next == world.size()) return std::nullopt;
    return world[next++];
  };
  std::unique_ptr<FrameSource> source =
      MakeSimSource(std::move(*camera), poll, std::chrono::milliseconds(2000));
  SourceFrame f;
  for (size_t k : {0u, 2u}) {
    ASSERT_TRUE(source->Next([] { return true; }, &f, &error)) << error;
    EXPECT_EQ(f.stamp, world[k].stamp);
    EXPECT_EQ(source->Now(), world[k].stamp);
    cv::Mat expected;
    ASSERT_TRUE(reference->Render(world[k].stamp, world[k].object, robots, &expected, &error));
    EXPECT_EQ(cv::norm(f.image, expected, cv::NORM_INF), 0.0);
    EXPECT_EQ(f.self->t, robots.at(3).t);
    EXPECT_EQ(f.object->t, world[k].object.t);
  }
  EXPECT_FALSE(source->Next([] { return true; }, &f, &error));
  EXPECT_TRUE(error.empty()) << error;
}

TEST(SimSource, ASilentWorldTimesOut) {
  std::vector<TeamDocument> docs = LoadTeams(kSample / "team.yaml");
  ASSERT_TRUE(!docs.empty() && docs[0].team);
  std::string error;
  std::optional<SimCamera> camera =
      SimCamera::Create(*docs[0].team, 1, 32, 32, SimCameraOptions(*docs[0].team), &error);
  ASSERT_TRUE(camera) << error;
  std::unique_ptr<FrameSource> source = MakeSimSource(
      std::move(*camera), [] { return std::optional<TruthInstant>(); },
      std::chrono::milliseconds(50));
  SourceFrame f;
  const auto start = std::chrono::steady_clock::now();
  EXPECT_FALSE(source->Next([] { return true; }, &f, &error));
  EXPECT_GE(std::chrono::steady_clock::now() - start, std::chrono::milliseconds(50));
  EXPECT_NE(error.find("no new world truth"), std::string::npos) << error;
}

TEST(V4l2Source, AMissingDeviceIsNamed) {
  CameraSensor sensor;
  sensor.width = 640;
  sensor.height = 480;
  std::string error;
  EXPECT_FALSE(OpenV4l2Source("/nonexistent/video7", sensor, &error));
  EXPECT_NE(error.find("/nonexistent/video7: cannot be opened as a V4L2 camera"), std::string::npos)
      << error;
}

}  // namespace
}  // namespace corral
