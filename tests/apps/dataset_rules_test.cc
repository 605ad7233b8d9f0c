// `corral dataset check` refuses what the readers refuse: each rule on a copy
// of the shipped sample with one file edited, and the same problem named by
// check, by replay and (for a camera file) by detect and node.
#include <functional>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "command_test.h"
#include "corral/datasets/dataset.h"
#include "corral/net/loopback.h"
#include "corral/perception/camchain.h"
#include "file_edit.h"

namespace corral {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

const fs::path kSample = fs::path(CORRAL_SOURCE_DIR) / "datasets" / "sample";

using testing::KeepRows;
using testing::Rewrite;
using testing::ShiftStamps;

class DatasetRules : public testing::CommandTest {
 protected:
  // The sample with its first 10 frames per robot (a second of it).
  void SetUp() override {
    CommandTest::SetUp();
    dir_ = root_ / "sample";
    fs::copy(kSample, dir_, fs::copy_options::recursive);
    for (int robot : {1, 2, 3}) {
      int rows = 0;
      KeepRows(CameraFolder(dir_, robot) / "data.csv",
               [&](const std::string&) { return ++rows <= 10; });
    }
  }

  fs::path Sensor(int robot) const { return CameraFolder(dir_, robot) / "sensor.yaml"; }

  // check fails and names `file` and `reason`; replay refuses with the reason.
  void ExpectRefused(const fs::path& file, const std::string& reason) {
    EXPECT_EQ(Run({"dataset", "check", dir_.string()}), kExitFailure) << out_.str();
    EXPECT_THAT(err_.str(), HasSubstr(file.string())) << reason;
    EXPECT_THAT(err_.str(), HasSubstr(reason));
    EXPECT_EQ(Run({"replay", dir_.string()}), kExitRefused) << out_.str();
    EXPECT_THAT(err_.str(), HasSubstr(file.string())) << reason;
    EXPECT_THAT(err_.str(), HasSubstr(reason));
  }

  // detect with robot 2's camera file on its first frame refuses, naming
  // it; so do the readers node takes a live camera's sensor.yaml with (its
  // model, then its T_BS and rate).
  void ExpectDetectRefuses(const std::string& reason) {
    EXPECT_EQ(Run({"detect", "--camera", Sensor(2).string(),
                   (CameraFolder(dir_, 2) / "data" / "0.png").string()}),
              kExitRefused)
        << out_.str();
    EXPECT_THAT(err_.str(), HasSubstr(Sensor(2).string()));
    EXPECT_THAT(err_.str(), HasSubstr(reason));
    std::vector<NamedCamera> cameras;
    std::string error;
    std::vector<DatasetProblem> problems;
    EXPECT_FALSE(LoadCamchain(Sensor(2), &cameras, &error) &&
                 LoadSensor(Sensor(2), &problems).has_value())
        << reason;
  }

  // node on robot `robot`'s recording refuses before it joins a network (a
  // domain and loopback tag of this test's own, should it not).
  void ExpectNodeRefuses(int robot, const std::string& reason) {
    EXPECT_EQ(
        Run({"node", "--id", std::to_string(robot), "--camera", "dataset:" + dir_.string(),
             "--domain", std::to_string(net::TestDomainId(67)), "--loopback", net::TestTag(67)}),
        kExitRefused)
        << out_.str();
    EXPECT_THAT(err_.str(), HasSubstr(Sensor(robot).string()));
    EXPECT_THAT(err_.str(), HasSubstr(reason));
  }

  fs::path dir_;
};

TEST_F(DatasetRules, TheTrimmedSampleIsAcceptedByCheckAndReplay) {
  EXPECT_EQ(Run({"dataset", "check", dir_.string()}), kExitOk) << err_.str();
  EXPECT_EQ(Run({"replay", dir_.string()}), kExitOk) << err_.str();
  EXPECT_EQ(Run({"detect", "--camera", Sensor(2).string(),
                 (CameraFolder(dir_, 2) / "data" / "0.png").string()}),
            kExitOk)
      << err_.str();
}

// A rotation scaled by 1.1 in one column: not orthonormal.
TEST_F(DatasetRules, ANonOrthonormalMount) {
  Rewrite(Sensor(2), "data: [1, -0, -0, 0,", "data: [1.1, -0, -0, 0,");
  ExpectRefused(Sensor(2), "T_BS.data: the rotation is not orthonormal");
  ExpectDetectRefuses("the rotation is not orthonormal");
  ExpectNodeRefuses(2, "the rotation is not orthonormal");
}

// diag(1, 1, -1): orthonormal, but a reflection (det -1).
TEST_F(DatasetRules, AReflectedMount) {
  Rewrite(Sensor(2), "data: [1, -0, -0, 0, 0, -1,", "data: [1, -0, -0, 0, 0, 1,");
  ExpectRefused(Sensor(2), "T_BS.data: the rotation's determinant is -1");
  ExpectDetectRefuses("determinant is -1");
  ExpectNodeRefuses(2, "determinant is -1");
}

TEST_F(DatasetRules, AMountWithoutTheRigidLastRow) {
  Rewrite(Sensor(2), "0, 0, 0, 1]", "0, 0, 0.5, 1]");
  ExpectRefused(Sensor(2), "T_BS.data: the last row must be [0, 0, 0, 1]");
}

TEST_F(DatasetRules, APrincipalPointOffTheImage) {
  Rewrite(Sensor(2), "319.5, 239.5]", "319.5, 939.5]");
  ExpectRefused(Sensor(2), "principal point (319.5, 939.5) px is off the 640x480 image");
  ExpectDetectRefuses("is off the 640x480 image");
  ExpectNodeRefuses(2, "is off the 640x480 image");
}

TEST_F(DatasetRules, ACameraBelowTheFloor) {
  Rewrite(Sensor(3), "-1, 0.45000000000000001,", "-1, -0.05,");
  EXPECT_EQ(Run({"dataset", "check", dir_.string()}), kExitFailure);
  EXPECT_THAT(err_.str(), HasSubstr(Sensor(3).string() +
                                    ": T_BS: the camera is at z = -0.05 m, not above the floor"));
  EXPECT_EQ(Run({"replay", dir_.string()}), kExitRefused);
  EXPECT_THAT(err_.str(), HasSubstr(Sensor(3).string()));
  EXPECT_THAT(err_.str(), HasSubstr("the camera must be above the floor"));
  ExpectNodeRefuses(3, "the camera must be above the floor");
}

// A team key only the team reader reads (the collar band above the body).
TEST_F(DatasetRules, ATeamFileTheTeamReaderRefuses) {
  Rewrite(dir_ / "team.yaml", "z: [0.15, 0.22]}\n    camera: {height: 0.45, yaw: 0}\n  - id: 3",
          "z: [0.15, 0.35]}\n    camera: {height: 0.45, yaw: 0}\n  - id: 3");
  ExpectRefused(dir_ / "team.yaml", "the band's top 0.35");
}

// Robot 3's clock an hour ahead: no instant to score the robots together at.
TEST_F(DatasetRules, RecordingsThatDoNotOverlap) {
  const fs::path csv = CameraFolder(dir_, 3) / "data.csv";
  ShiftStamps(csv, 3'600'000'000'000);
  ExpectRefused(csv, "the recordings do not overlap");
}

}  // namespace
}  // namespace corral
