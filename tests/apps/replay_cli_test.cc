// `corral replay` on the shipped sample: the JSON lines (docs/design.md, Formats) with
// the targets where the sample can show them, pictures, and bad
// datasets. One replay (about 15 s) is shared by the checks of its output.
#include <yaml-cpp/yaml.h>

#include <fstream>
#include <functional>
#include <sstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "command_test.h"
#include "file_edit.h"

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
  EXPECT_GT(summary["setup_s"].as<double>(), 0.0);
  EXPECT_GT(summary["decode_cpu_s"].as<double>(), 0.0);  // the prefetch thread's, by default
  // Tag tracking: each robot's first frame whole, most frames in windows.
  EXPECT_GE(summary["whole_tag_searches"].as<int>(), 3);
  EXPECT_LT(summary["whole_tag_searches"].as<int>(), 300 / 3);
  EXPECT_TRUE(fs::file_size(plot) > 10000);
  // The sample is consistent: nothing to warn of.
  ASSERT_TRUE(summary["warnings"] && summary["warnings"].IsSequence());
  EXPECT_EQ(summary["warnings"].size(), 0u);
  EXPECT_THAT(err_.str(), ::testing::Not(HasSubstr("warning:")));
}

using testing::KeepRows;
using testing::Rewrite;
using testing::ShiftStamps;

TEST_F(ReplayCli, InconsistentDataIsWarnedOfOrRefused) {
  // The warnings of `replay --json` on a copy of the sample that `edit`
  // broke, and its stderr.
  auto warnings = [&](const std::string& name, const std::function<void(const fs::path&)>& edit) {
    const fs::path copy = root_ / name;
    fs::copy(kSample, copy, fs::copy_options::recursive);
    edit(copy);
    std::vector<std::string> found;
    EXPECT_EQ(Run({"replay", copy.string(), "--robot", "1", "--json"}), kExitOk) << err_.str();
    const YAML::Node s = YAML::Load(out_.str().substr(out_.str().rfind("{\"summary\"")));
    for (const YAML::Node& w : s["summary"]["warnings"]) found.push_back(w.as<std::string>());
    for (const std::string& w : found) EXPECT_THAT(err_.str(), HasSubstr("warning: " + w));
    return found;
  };
  using ::testing::Contains;
  using ::testing::SizeIs;
  // Ground truth missing an entity.
  EXPECT_THAT(warnings("no-robot3",
                       [](const fs::path& d) {
                         KeepRows(d / "groundtruth.csv", [](const std::string& l) {
                           return l.find(",robot3,") == std::string::npos;
                         });
                       }),
              Contains(HasSubstr("groundtruth.csv: no rows for robot3")));
  // Ground truth every second, frames every 0.1 s.
  EXPECT_THAT(warnings("sparse",
                       [](const fs::path& d) {
                         KeepRows(d / "groundtruth.csv", [](const std::string& l) {
                           return l.rfind("0,", 0) == 0 || l.find("000000000,") == 1 ||
                                  l.find("000000000,") == 2;
                         });
                       }),
              Contains(HasSubstr("object sampled every 1.000 s, the frames every 0.100 s: its "
                                 "truth at most frames is interpolated")));
  // Robot 3's camera turned to look up.
  EXPECT_THAT(warnings("up",
                       [](const fs::path& d) {
                         Rewrite(d / "robot3/mav0/cam0/sensor.yaml",
                                 "data: [1, -0, -0, 0, 0, -1, -0, 0, 0, -0, -1,",
                                 "data: [1, -0, -0, 0, 0, 1, -0, 0, 0, -0, 1,");
                       }),
              Contains(HasSubstr("robot3/mav0/cam0/sensor.yaml: T_BS: the camera looks up")));
  // The object's tag 2 not in the team file.
  EXPECT_THAT(warnings("tags",
                       [](const fs::path& d) {
                         Rewrite(d / "team.yaml", "ids: [0, 1, 2]", "ids: [0, 1, 7]");
                       }),
              Contains(HasSubstr("team.yaml: object.tags.ids: tags seen with ids it does not "
                                 "have (2)")));
  // Robot 3's clock 5 s ahead: overlapping, warned of.
  const auto shifted = [](const fs::path& d, int64_t by_ns) {
    ShiftStamps(d / "robot3/mav0/cam0/data.csv", by_ns);
  };
  EXPECT_THAT(warnings("skew", [&](const fs::path& d) { shifted(d, 5'000'000'000); }),
              Contains(HasSubstr("robot3/mav0/cam0/data.csv: stamps 5.000 to 14.900 s, robot 1's "
                                 "0.000 to 9.900 s: they start or end more than 1.000 s apart")));
  // An hour ahead: nothing to score together; refused.
  const fs::path hour = root_ / "hour";
  fs::copy(kSample, hour, fs::copy_options::recursive);
  shifted(hour, 3'600'000'000'000);
  EXPECT_EQ(Run({"replay", hour.string(), "--json"}), kExitRefused);
  EXPECT_THAT(err_.str(), HasSubstr("robot3/mav0/cam0/data.csv: stamps 3600.000 to 3609.900 s, "
                                    "robot 1's 0.000 to 9.900 s: the recordings do not overlap"));
  EXPECT_EQ(out_.str(), "");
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
  // Cameras mounted below the collars' bands, robots 2 and 3: refused with
  // the lower id's sensor.yaml and the detector's reason, however the
  // pipelines' building was shared out among the cores.
  const fs::path low = root_ / "low";
  fs::copy(kSample, low, fs::copy_options::recursive);
  for (const char* robot : {"robot2", "robot3"}) {
    Rewrite(low / robot / "mav0/cam0/sensor.yaml", "-1, 0.45000000000000001,", "-1, 0.1,");
  }
  EXPECT_EQ(Run({"replay", low.string()}), kExitRefused);
  EXPECT_THAT(err_.str(), HasSubstr("robot2/mav0/cam0/sensor.yaml: "));
  EXPECT_THAT(err_.str(), HasSubstr("must lie below the camera"));
  EXPECT_THAT(err_.str(), ::testing::Not(HasSubstr("robot3")));
  EXPECT_NE(Run({"replay", copy.string(), "--prefetch", "-1"}), kExitOk);
  EXPECT_NE(Run({"replay", copy.string(), "--tag-keep-lost", "11"}), kExitOk);
}

}  // namespace
}  // namespace corral
