// The tag views of replay (and node: the same RobotPipeline) follow each
// sensor's mount: a team rendered with its cameras lower than the fixed
// rings assume is replayed with its tags found, where the fixed rings miss
// them.
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "command_test.h"
#include "corral/datasets/dataset.h"
#include "corral/perception/tag_detector.h"
#include "corral/pipeline/replay.h"
#include "corral/scene/team.h"
#include "file_edit.h"

namespace corral {
namespace {

namespace fs = std::filesystem;

const fs::path kSample = fs::path(CORRAL_SOURCE_DIR) / "datasets" / "sample";

class Views : public testing::CommandTest {
 protected:
  // The sample's scenario with every camera `height` m up (the collars
  // lowered to 0.04-0.11 m, below any camera), rendered for 1 s at 5 Hz into
  // root_/NAME.
  fs::path Render(const std::string& name, double height) {
    std::string s = testing::ReadText(kSample / "scenario.yaml");
    const std::string circle = "footprint: {circle: 0.1}";
    for (size_t at = s.find(circle); at != std::string::npos; at = s.find(circle, at + 1)) {
      s.insert(at + circle.size(),
               ", camera: {height: " + std::to_string(height) + "}, collar: {z: [0.04, 0.11]}");
    }
    const fs::path scenario = root_ / (name + ".yaml");
    std::ofstream(scenario) << s;
    const fs::path dir = root_ / name;
    EXPECT_EQ(Run({"render", scenario.string(), "--out", dir.string(), "--fps", "5", "--duration",
                   "1", "--noise", "0", "--blur", "0", "--floor-jitter", "0", "--floor-cell", "1"}),
              kExitOk)
        << err_.str();
    return dir;
  }

  // Tag sightings (one per tag per frame) of every robot in a replay of
  // `dir`, with the views from the mount or the fixed rings.
  static int TagsFound(const fs::path& dir, bool views_from_mount) {
    const std::optional<Dataset> dataset = Dataset::Open(dir, nullptr);
    EXPECT_TRUE(dataset);
    if (!dataset) return -1;
    const std::vector<TeamDocument> teams = LoadTeams(dir / "team.yaml");
    ReplayOptions options;
    options.keep_steps = true;
    options.eyes.views_from_mount = views_from_mount;
    std::string error;
    const std::optional<ReplayReport> report =
        Replay(*dataset, *teams.at(0).team, options, nullptr, &error);
    EXPECT_TRUE(report) << error;
    if (!report) return -1;
    int tags = 0;
    for (const ReplayStep& step : report->steps) {
      for (const Detection& d : step.detections.detections) tags += d.kind == Detection::Kind::kTag;
    }
    return tags;
  }

  // Tags the renderer drew whole (all four corners in annotations.csv).
  static int TagsAnnotated(const fs::path& dir) {
    std::ifstream in(dir / "annotations.csv");
    std::map<std::string, int> corners;  // "stamp,robot,tag" -> corners
    for (std::string line; std::getline(in, line);) {
      if (line.empty() || line[0] == '#') continue;
      std::vector<std::string> f;
      std::stringstream ls(line);
      for (std::string x; std::getline(ls, x, ',');) f.push_back(x);
      if (f.size() == 7 && f[2] == "tag") ++corners[f[0] + "," + f[1] + "," + f[3]];
    }
    int whole = 0;
    for (const auto& [key, n] : corners) whole += n == 4;
    return whole;
  }
};

// A camera 0.14 m up, below the tags' tops (0.17 m): tags reach above its
// horizon, where the fixed rings (down-looking, 0.45 m) end 2 deg above it.
// The mount gives the views of the camera's whole field of view.
TEST_F(Views, ACameraBelowTheTagsTopsIsSearchedOverItsFieldOfView) {
  const fs::path dir = Render("low", 0.14);
  const int annotated = TagsAnnotated(dir);
  const int from_mount = TagsFound(dir, true);
  const int fixed = TagsFound(dir, false);
  std::cout << "camera 0.14 m: " << annotated << " tags drawn whole, " << from_mount
            << " found with the mount's views, " << fixed << " with the fixed rings\n";
  EXPECT_GE(from_mount, 0.6 * annotated);
  EXPECT_LE(fixed, from_mount / 2);
}

}  // namespace
}  // namespace corral
