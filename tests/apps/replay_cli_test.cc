// `corral replay` on the shipped sample: the JSON lines (docs/design.md, Formats) with
// the targets where the sample can show them, pictures, and bad
// datasets. One replay (about 15 s) is shared by the checks of its output.
#include <yaml-cpp/yaml.h>

#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "command_test.h"

namespace corral {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

const fs::path kSample = fs::path(CORRAL_SOURCE_DIR) / "datasets" / "sample";

using ReplayCli = testing::CommandTest;

TEST_F(ReplayCli, TheSampleMeetsItsTargetsAndDrawsItsPictures) {
  const fs::path plot = root_ / "replay.png";
  ASSERT_EQ(Run({"replay", "--json", "--plot", plot.string()}), kExitOk) << err_.str();
  std::stringstream lines(out_.str());
  std::string line;
  std::vector<YAML::Node> robots;
  YAML::Node summary;
  while (std::getline(lines, line)) {
    const YAML::Node j = YAML::Load(line);
    if (j["summary"]) {
      summary = j["summary"];
    } else {
      robots.push_back(j);
    }
  }
  ASSERT_EQ(robots.size(), 3u);
  ASSERT_TRUE(summary);
  for (const YAML::Node& r : robots) {
    SCOPED_TRACE("robot " + r["robot"].as<std::string>());
    for (const char* key : {"robot", "frames", "position_err_cm", "orientation_err_deg",
                            "bound_coverage", "closure_agreement", "false_caged", "fps"}) {
      EXPECT_TRUE(r[key]) << key;
    }
    EXPECT_EQ(r["frames"].as<int>(), 100);
    // The safety target: never "caged" when the oracle says not.
    EXPECT_EQ(r["false_caged"].as<int>(), 0);
    EXPECT_GT(r["closure_agreement"].as<double>(), 0.7);
    EXPECT_LT(r["position_err_cm"]["median"].as<double>(), 5.0);
    EXPECT_GT(r["fps"].as<double>(), 0.0);
  }
  EXPECT_EQ(summary["frames"].as<int>(), 300);
  EXPECT_EQ(summary["robots"].as<int>(), 3);
  EXPECT_NEAR(summary["duration_s"].as<double>(), 10.0, 1e-9);
  EXPECT_GT(summary["realtime_factor"].as<double>(), 0.0);
  EXPECT_GT(summary["cpu_realtime_factor"].as<double>(), 0.0);
  EXPECT_GT(summary["decode_cpu_s"].as<double>(), 0.0);  // the prefetch thread's, by default
  // Tag tracking: each robot's first frame whole, most frames in windows.
  EXPECT_GE(summary["whole_tag_searches"].as<int>(), 3);
  EXPECT_LT(summary["whole_tag_searches"].as<int>(), 300 / 3);
  EXPECT_TRUE(fs::file_size(plot) > 10000);
}

TEST_F(ReplayCli, OneRobotAndBadDatasets) {
  EXPECT_EQ(Run({"replay", kSample.string(), "--robot", "9"}), kExitRefused);
  EXPECT_THAT(err_.str(), HasSubstr("has no recording of robot 9"));
  EXPECT_EQ(Run({"replay", (root_ / "nowhere").string()}), kExitRefused);
  EXPECT_THAT(err_.str(), HasSubstr("nowhere"));
  // A copy of the sample without ground truth (as a live recording) replays
  // with its verdicts but nothing scored.
  const fs::path copy = root_ / "copy";
  fs::copy(kSample, copy, fs::copy_options::recursive);
  fs::remove(copy / "groundtruth.csv");
  EXPECT_EQ(Run({"replay", copy.string(), "--robot", "1", "--json"}), kExitOk) << err_.str();
  EXPECT_THAT(err_.str(), HasSubstr("no groundtruth.csv; errors and closure agreement are not"));
  const YAML::Node unscored = YAML::Load(out_.str().substr(out_.str().rfind("{\"summary\"")));
  EXPECT_EQ(unscored["summary"]["frames"].as<int>(), 100);
  EXPECT_GT(unscored["summary"]["caged_frames"].as<int>(), 50);
  EXPECT_TRUE(unscored["summary"]["closure_agreement"].IsNull());
  EXPECT_TRUE(unscored["summary"]["position_err_cm"]["median"].IsNull());
  // A frame that cannot be decoded stops the replay with its name.
  fs::copy(kSample / "groundtruth.csv", copy / "groundtruth.csv");
  std::ofstream(copy / "robot2/mav0/cam0/data/3000000000.png", std::ios::trunc) << "broken";
  EXPECT_EQ(Run({"replay", copy.string(), "--robot", "1"}), kExitRefused);
  EXPECT_THAT(err_.str(), HasSubstr("3000000000.png: cannot be read as an image"));
  // The same without the prefetch thread; and a PNG cut short, the same.
  EXPECT_EQ(Run({"replay", copy.string(), "--robot", "1", "--prefetch", "0"}), kExitRefused);
  EXPECT_THAT(err_.str(), HasSubstr("3000000000.png: cannot be read as an image"));
  fs::copy_file(kSample / "robot2/mav0/cam0/data/3000000000.png",
                copy / "robot2/mav0/cam0/data/3000000000.png",
                fs::copy_options::overwrite_existing);
  fs::resize_file(copy / "robot2/mav0/cam0/data/3000000000.png",
                  fs::file_size(kSample / "robot2/mav0/cam0/data/3000000000.png") / 2);
  for (const char* prefetch : {"0", "4"}) {
    EXPECT_EQ(Run({"replay", copy.string(), "--robot", "1", "--prefetch", prefetch}), kExitRefused);
    EXPECT_THAT(err_.str(), HasSubstr("3000000000.png: cannot be read as an image"));
  }
  EXPECT_NE(Run({"replay", copy.string(), "--prefetch", "-1"}), kExitOk);
  EXPECT_NE(Run({"replay", copy.string(), "--tag-keep-lost", "11"}), kExitOk);
}

}  // namespace
}  // namespace corral
