// `corral detect` on the shipped sample against its exact annotations and
// ground truth, overlays, --learn-colour, and bad input.
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <map>
#include <opencv2/imgcodecs.hpp>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "command_test.h"

namespace corral {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

const fs::path kSample = fs::path(CORRAL_SOURCE_DIR) / "datasets" / "sample";

fs::path Sensor(int robot) {
  return kSample / ("robot" + std::to_string(robot)) / "mav0/cam0/sensor.yaml";
}
fs::path Frame(int robot, const std::string& stamp) {
  return kSample / ("robot" + std::to_string(robot)) / "mav0/cam0/data" / (stamp + ".png");
}

// annotations.csv rows of one robot and stamp: (kind, target, corner) -> pixel.
std::map<std::tuple<std::string, int, int>, std::pair<double, double>> Annotations(
    int robot, const std::string& stamp) {
  std::map<std::tuple<std::string, int, int>, std::pair<double, double>> rows;
  std::ifstream in(kSample / "annotations.csv");
  std::string line;
  while (std::getline(in, line)) {
    std::stringstream s(line);
    std::string t, r, kind, target, corner, u, v;
    if (!std::getline(s, t, ',') || t != stamp || !std::getline(s, r, ',') ||
        std::stoi(r) != robot) {
      continue;
    }
    std::getline(s, kind, ',');
    std::getline(s, target, ',');
    std::getline(s, corner, ',');
    std::getline(s, u, ',');
    std::getline(s, v, ',');
    rows[{kind, std::stoi(target), std::stoi(corner)}] = {std::stod(u), std::stod(v)};
  }
  return rows;
}

using DetectCli = testing::CommandTest;

TEST_F(DetectCli, MatchesTheRenderersAnnotationsOnTheSample) {
  const std::string stamp = "0";
  ASSERT_EQ(
      Run({"detect", "--camera", Sensor(1).string(), "--team", (kSample / "team.yaml").string(),
           "--robot", "1", "--json", Frame(1, stamp).string()}),
      kExitOk)
      << err_.str();
  const YAML::Node j = YAML::Load(out_.str());
  const auto truth = Annotations(1, stamp);
  ASSERT_GE(j["tags"].size(), 1u);
  for (const YAML::Node& tag : j["tags"]) {
    EXPECT_EQ(tag["family"].as<std::string>(), "tag36h11");
    const int id = tag["id"].as<int>();
    for (int c = 0; c < 4; ++c) {
      const auto it = truth.find({"tag", id, c});
      ASSERT_NE(it, truth.end()) << "tag " << id << " is not in the annotations";
      // Within 1 px: the tag, 41 deg below the horizon, is found in a near
      // ring view at 143 pixel / rad (0.9 of the camera's resolution),
      // without decimation (corner p95 0.134 deg at 640 x 480, 0.5 px,
      // TagDetectorRendered.BearingsAt640x480; here 0.41 px at most).
      EXPECT_NEAR(tag["corners_px"][c][0].as<double>(), it->second.first, 1.0);
      EXPECT_NEAR(tag["corners_px"][c][1].as<double>(), it->second.second, 1.0);
      const YAML::Node b = tag["bearings"][c];
      EXPECT_NEAR(std::hypot(b[0].as<double>(), b[1].as<double>(), b[2].as<double>()), 1, 1e-8);
    }
  }
  // Both neighbours, at the ground-truth distances (robot 1 at (0.62, 0.12),
  // robot 2 at (-0.42, 0.55), robot 3 at (-0.32, -0.62)).
  ASSERT_EQ(j["collars"].size(), 2u);
  const std::map<int, double> distance{{2, std::hypot(1.04, 0.43)}, {3, std::hypot(0.94, 0.74)}};
  for (const YAML::Node& c : j["collars"]) {
    const int id = c["robot"].as<int>();
    ASSERT_TRUE(distance.count(id));
    EXPECT_NEAR(c["range"].as<double>(), distance.at(id), 0.02);
    const auto it = truth.find({"collar", id, -1});
    ASSERT_NE(it, truth.end());
    EXPECT_NEAR(c["center_px"][0].as<double>(), it->second.first, 1.0);
    EXPECT_NEAR(c["center_px"][1].as<double>(), it->second.second, 1.0);
  }
}

TEST_F(DetectCli, WithoutATeamOnlyTagsAndOverlaysAreWritten) {
  const fs::path draw = root_ / "overlays";
  ASSERT_EQ(Run({"detect", "--camera", Sensor(1).string(), Frame(1, "0").string(),
                 Frame(1, "5000000000").string(), "--draw", draw.string()}),
            kExitOk)
      << err_.str();
  EXPECT_THAT(out_.str(), HasSubstr("0.png: 1 tag(s) (0), 0 collar(s)"));
  EXPECT_TRUE(fs::exists(draw / "0.png"));
  EXPECT_TRUE(fs::exists(draw / "5000000000.png"));
}

// Two images with one file stem would overwrite one overlay with the other:
// refused before any work, naming both.
TEST_F(DetectCli, OverlaysThatWouldOverwriteEachOtherAreRefused) {
  const fs::path draw = root_ / "overlays";
  EXPECT_EQ(Run({"detect", "--camera", Sensor(1).string(), Frame(1, "0").string(),
                 Frame(2, "0").string(), "--draw", draw.string()}),
            kExitRefused);
  EXPECT_THAT(err_.str(),
              HasSubstr("--draw: " + Frame(1, "0").string() + " and " + Frame(2, "0").string() +
                        " would both be drawn to " + (draw / "0.png").string()));
  EXPECT_EQ(out_.str(), "");
  EXPECT_FALSE(fs::exists(draw));
}

TEST_F(DetectCli, LearnColourFindsTheCollarsHue) {
  // Robot 2's blue collar (40, 90, 220) around its annotated centre in robot
  // 1's first frame.
  const auto truth = Annotations(1, "0");
  const auto [u, v] = truth.at({"collar", 2, -1});
  const std::string rect = std::to_string(static_cast<int>(u) - 3) + "," +
                           std::to_string(static_cast<int>(v) - 3) + ",7,7";
  ASSERT_EQ(Run({"detect", "--camera", Sensor(1).string(), "--learn-colour", rect, "--json",
                 Frame(1, "0").string()}),
            kExitOk)
      << err_.str();
  const YAML::Node h = YAML::Load(out_.str())["hsv"]["h"];
  const double lo = h[0].as<double>(), hi = h[1].as<double>();
  // Its hue: 240 - 60 (90 - 40) / (220 - 40) = 223.3 deg.
  EXPECT_LT(lo, 223.3);
  EXPECT_GT(hi, 223.3);
  EXPECT_LT(hi - lo, 40.0);
  EXPECT_EQ(Run({"detect", "--camera", Sensor(1).string(), "--learn-colour", "1,2,3",
                 Frame(1, "0").string()}),
            kExitRefused);
  EXPECT_THAT(err_.str(), HasSubstr("is not X,Y,W,H"));
}

// --tag-contrast: where the library looks, not what it finds; out of range
// refused.
TEST_F(DetectCli, TagContrastKeepsTheSamplesTags) {
  std::vector<std::string> outputs;
  for (const char* contrast : {"0", "0.15", "0.3"}) {
    ASSERT_EQ(Run({"detect", "--camera", Sensor(2).string(), "--json", "--tag-contrast", contrast,
                   Frame(2, "0").string(), Frame(2, "5000000000").string()}),
              kExitOk)
        << err_.str();
    outputs.push_back(out_.str());
  }
  EXPECT_THAT(outputs[0], HasSubstr("\"tags\":[{"));
  EXPECT_EQ(outputs[1], outputs[0]);
  EXPECT_EQ(outputs[2], outputs[0]);
  EXPECT_NE(Run({"detect", "--camera", Sensor(2).string(), "--tag-contrast", "1",
                 Frame(2, "0").string()}),
            kExitOk);
  EXPECT_THAT(err_.str(), HasSubstr("--tag-contrast"));
}

TEST_F(DetectCli, BadInputIsNamedAndTheRestIsStillAnswered) {
  const fs::path text = root_ / "not-an-image.png";
  std::ofstream(text) << "hello";
  const fs::path truncated = root_ / "truncated.png";
  {
    std::ifstream in(Frame(1, "0"), std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), {});
    std::ofstream(truncated, std::ios::binary) << bytes.substr(0, bytes.size() / 3);
  }
  const fs::path small = root_ / "small.png";  // a real image of another size
  ASSERT_TRUE(cv::imwrite(small.string(), cv::Mat(80, 100, CV_8UC3, cv::Scalar(90, 120, 150))));
  EXPECT_EQ(Run({"detect", "--camera", Sensor(1).string(), "--json", text.string(),
                 truncated.string(), small.string(), Frame(1, "0").string()}),
            kExitRefused);
  std::stringstream lines(out_.str());
  std::string line;
  int errors = 0, answered = 0;
  while (std::getline(lines, line)) {
    const YAML::Node j = YAML::Load(line);
    if (j["error"]) ++errors;
    if (j["tags"]) ++answered;
  }
  EXPECT_EQ(answered, 1);
  EXPECT_GE(errors, 2);  // a truncated PNG may still decode partly
  EXPECT_THAT(err_.str(), HasSubstr("small.png: refused:"));
  EXPECT_THAT(err_.str(), HasSubstr("not-an-image.png: cannot be read as an image"));

  EXPECT_EQ(Run({"detect", "--camera", (root_ / "missing.yaml").string(), Frame(1, "0").string()}),
            kExitRefused);
  EXPECT_THAT(err_.str(), HasSubstr("missing.yaml"));
  EXPECT_EQ(Run({"detect", "--camera", Sensor(1).string(), "--team",
                 (kSample / "team.yaml").string(), "--robot", "9", Frame(1, "0").string()}),
            kExitRefused);
  EXPECT_THAT(err_.str(), HasSubstr("--robot 9"));
}

}  // namespace
}  // namespace corral
