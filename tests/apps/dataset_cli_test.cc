// Tests of `corral dataset check` and `corral dataset info`.
#include <sstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "command_test.h"
#include "corral/datasets/dataset.h"

namespace corral {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

class DatasetCli : public testing::CommandTest {
 protected:
  void SetUp() override {
    CommandTest::SetUp();
    dir_ = root_ / "dataset";
    std::string error;
    auto w = DatasetWriter::Create(
        dir_, R"(object: {polygon: [[0.3, 0], [-0.15, 0.26], [-0.15, -0.26]], pose: [0, 0, 0]}
robots:
  - {id: 4, pose: [0.5, 0], footprint: point}
  - {id: 7, pose: [-0.5, 0], footprint: point}
)",
        &error);
    ASSERT_TRUE(w) << error;
    CameraSensor s;
    s.intrinsics = {1.0, 100, 100, 16, 12};
    s.width = 32;
    s.height = 24;
    s.rate_hz = 10;
    for (int robot : {4, 7}) {
      ASSERT_TRUE(w->AddRobot(robot, s, &error)) << error;
      for (int k = 0; k < 4; ++k) {
        ASSERT_TRUE(w->AddFrame(robot, Nanoseconds((k + 1) * 100'000'000),
                                cv::Mat(24, 32, CV_8UC1, cv::Scalar(10 * k)), &error));
      }
    }
    ASSERT_TRUE(w->Finish(&error)) << error;
  }
  fs::path dir_;
};

TEST_F(DatasetCli, CheckPassesAGoodDataset) {
  EXPECT_EQ(Run({"dataset", "check", dir_.string()}), 0) << err_.str();
  EXPECT_THAT(out_.str(), HasSubstr(": ok"));
  EXPECT_EQ(Run({"dataset", "check", dir_.string(), "--json"}), 0);
  EXPECT_THAT(out_.str(), HasSubstr("\"ok\":true,\"problems\":[]"));
}

TEST_F(DatasetCli, CheckReportsEachProblemWithFileAndLine) {
  fs::remove(CameraFolder(dir_, 7) / "data" / "300000000.png");
  EXPECT_EQ(Run({"dataset", "check", dir_.string()}), 1);
  EXPECT_THAT(err_.str(), HasSubstr((CameraFolder(dir_, 7) / "data.csv").string() +
                                    ":4: frame 300000000.png is missing"));
  EXPECT_EQ(Run({"dataset", "check", dir_.string(), "--json"}), 1);
  EXPECT_THAT(out_.str(), HasSubstr("\"ok\":false"));
  EXPECT_THAT(out_.str(), HasSubstr("\"line\":4"));
}

TEST_F(DatasetCli, InfoSummarizes) {
  EXPECT_EQ(Run({"dataset", "info", dir_.string(), "--json"}), 0) << err_.str();
  EXPECT_THAT(out_.str(), HasSubstr("\"duration_s\":0.3"));
  EXPECT_THAT(out_.str(), HasSubstr("{\"id\":4,\"frames\":4"));
  EXPECT_THAT(out_.str(), HasSubstr("\"resolution\":[32,24]"));
  EXPECT_EQ(Run({"dataset", "info", dir_.string()}), 0);
  EXPECT_THAT(out_.str(), HasSubstr("2 robots"));
}

TEST_F(DatasetCli, InfoRefusesABrokenDataset) {
  fs::remove(dir_ / "team.yaml");
  EXPECT_EQ(Run({"dataset", "info", dir_.string()}), 1);
  EXPECT_THAT(err_.str(), HasSubstr("team.yaml: missing"));
  EXPECT_NE(Run({"dataset"}), 0);  // a subcommand is required
}

}  // namespace
}  // namespace corral
