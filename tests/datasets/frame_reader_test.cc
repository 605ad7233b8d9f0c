// Tests of the frame reader: with any read-ahead the frames come in order
// and decode to the same pixels as cv::imread, a broken or truncated PNG
// mid-dataset gives the error naming its file and ends the frames there, and
// a reader left before its end stops its thread.
#include "corral/datasets/frame_reader.h"

#include <unistd.h>

#include <algorithm>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <opencv2/imgcodecs.hpp>

namespace corral {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

constexpr int kFrames = 12;

class FrameReaderTest : public ::testing::TestWithParam<int> {
 protected:
  void SetUp() override {
    // A parameterized test's name ends in "/<index>": one folder, not two
    // (TearDown would remove only the inner one).
    std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    std::replace(name.begin(), name.end(), '/', '-');
    root_ = fs::temp_directory_path() / ("corral-frame-reader-" + std::to_string(::getpid()) + "-" +
                                         std::to_string(GetParam()) + "-" + name);
    fs::remove_all(root_);
    fs::create_directories(root_);
    // Two robots interleaved, every image different (random pixels, seeded
    // by the frame's index).
    for (int k = 0; k < kFrames; ++k) {
      cv::Mat m(48, 64, CV_8UC3);
      cv::RNG(k).fill(m, cv::RNG::UNIFORM, 0, 256);
      CameraFrame f{1 + k % 2, Nanoseconds(100'000'000LL * (k / 2)),
                    root_ / (std::to_string(k) + ".png")};
      ASSERT_TRUE(cv::imwrite(f.image.string(), m));
      frames_.push_back(f);
    }
  }
  void TearDown() override { fs::remove_all(root_); }

  FrameReader::Options Options() const {
    FrameReader::Options o;
    o.prefetch = GetParam();
    return o;
  }

  fs::path root_;
  std::vector<CameraFrame> frames_;
};

TEST_P(FrameReaderTest, FramesComeInOrderWithImreadsPixels) {
  FrameReader reader(frames_, Options());
  EXPECT_EQ(reader.size(), frames_.size());
  for (const CameraFrame& expected : frames_) {
    std::optional<DecodedFrame> d = reader.Next();
    ASSERT_TRUE(d);
    EXPECT_EQ(d->frame.image, expected.image);
    EXPECT_EQ(d->frame.robot, expected.robot);
    EXPECT_EQ(d->frame.stamp, expected.stamp);
    EXPECT_TRUE(d->error.empty()) << d->error;
    const cv::Mat truth = cv::imread(expected.image.string(), cv::IMREAD_COLOR);
    ASSERT_EQ(d->image.type(), CV_8UC3);
    ASSERT_EQ(d->image.size(), truth.size());
    EXPECT_EQ(cv::norm(d->image, truth, cv::NORM_INF), 0.0) << expected.image;
  }
  EXPECT_FALSE(reader.Next());
  EXPECT_FALSE(reader.Next());
}

TEST_P(FrameReaderTest, ABrokenFrameEndsTheFramesNamingItsFile) {
  // Frame 5 is not a PNG at all; frame 8, later, is a PNG cut in half.
  std::ofstream(frames_[5].image, std::ios::binary | std::ios::trunc) << "broken";
  const uintmax_t size = fs::file_size(frames_[8].image);
  fs::resize_file(frames_[8].image, size / 2);
  for (int broken : {5, 8}) {
    SCOPED_TRACE("frame " + std::to_string(broken));
    std::vector<CameraFrame> frames = frames_;
    if (broken == 8) frames.erase(frames.begin() + 5);  // only the truncated one
    const int at = broken == 8 ? 7 : 5;
    FrameReader reader(frames, Options());
    for (int k = 0; k < at; ++k) {
      std::optional<DecodedFrame> d = reader.Next();
      ASSERT_TRUE(d);
      EXPECT_TRUE(d->error.empty()) << d->error;
      EXPECT_FALSE(d->image.empty());
    }
    std::optional<DecodedFrame> bad = reader.Next();
    ASSERT_TRUE(bad);
    EXPECT_TRUE(bad->image.empty());
    EXPECT_EQ(bad->error, frames_[broken].image.string() + ": cannot be read as an image");
    EXPECT_EQ(bad->error, DecodeFrame(frames_[broken]).error);
    EXPECT_FALSE(reader.Next());
  }
}

// A frame that is a directory, a FIFO or a symbolic link loop is an error
// naming the file and why, never opened (a FIFO would block, a directory
// reads as a file of absurd size).
TEST_P(FrameReaderTest, AFrameThatIsNotARegularFileIsAnError) {
  fs::remove(frames_[3].image);
  fs::create_directory(frames_[3].image);
  fs::remove(frames_[4].image);
  ASSERT_EQ(::mkfifo(frames_[4].image.c_str(), 0600), 0);
  fs::remove(frames_[6].image);
  fs::create_symlink(frames_[6].image.filename(), frames_[6].image);
  EXPECT_EQ(DecodeFrame(frames_[3]).error, frames_[3].image.string() + ": is a directory");
  EXPECT_EQ(DecodeFrame(frames_[4]).error, frames_[4].image.string() + ": is not a regular file");
  EXPECT_THAT(DecodeFrame(frames_[6]).error,
              HasSubstr(frames_[6].image.string() + ": cannot be resolved: "));
  FrameReader reader(frames_, Options());
  for (int k = 0; k < 3; ++k) ASSERT_TRUE(reader.Next());
  std::optional<DecodedFrame> bad = reader.Next();
  ASSERT_TRUE(bad);
  EXPECT_TRUE(bad->image.empty());
  EXPECT_EQ(bad->error, frames_[3].image.string() + ": is a directory");
  EXPECT_FALSE(reader.Next());
}

TEST_P(FrameReaderTest, AReaderLeftEarlyStops) {
  for (int taken = 0; taken < 3; ++taken) {
    FrameReader reader(frames_, Options());
    for (int k = 0; k < taken; ++k) ASSERT_TRUE(reader.Next());
  }  // each destructor returns: its thread was waiting for room, or decoding
  SUCCEED();
}

TEST(FrameReader, NoFramesAndBadOptions) {
  FrameReader::Options o;
  FrameReader empty({}, o);
  EXPECT_FALSE(empty.Next());
  std::string error;
  o.prefetch = -1;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("prefetch"));
  EXPECT_DEATH(FrameReader({}, o), "prefetch");
}

// 0: decoded inline; 1: the tightest queue; 4: the default; 100: more room
// than frames.
INSTANTIATE_TEST_SUITE_P(Prefetch, FrameReaderTest, ::testing::Values(0, 1, 4, 100));

}  // namespace
}  // namespace corral
