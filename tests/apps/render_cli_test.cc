// Tests of `corral render`: a valid, deterministic dataset with annotations.
#include <fstream>
#include <sstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "command_test.h"
#include "corral/datasets/dataset.h"
#include "file_edit.h"

namespace corral {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

class RenderCli : public testing::CommandTest {
 protected:
  int RenderTriangle(const fs::path& out) {
    return Run({"render",
                std::string(CORRAL_SOURCE_DIR) + "/examples/scenarios/triangle-3-rect.yaml",
                "--out", out.string(), "--fps", "5", "--duration", "1", "--size", "160x120",
                "--seed", "3"});
  }

  static std::string Read(const fs::path& p) { return testing::ReadText(p); }
};

TEST_F(RenderCli, WritesACheckedDatasetWithAnnotations) {
  const fs::path dir = root_ / "tri";
  ASSERT_EQ(RenderTriangle(dir), 0) << err_.str();
  EXPECT_TRUE(CheckDataset(dir).empty());
  const auto d = Dataset::Open(dir, nullptr);
  ASSERT_TRUE(d);
  EXPECT_EQ(d->Robots(), (std::vector<int>{1, 2, 3}));
  EXPECT_EQ(d->Frames(1).size(), 5u);  // t = 0, 0.2, ..., 0.8 s: the last state is at 1 s - dt
  EXPECT_EQ(d->Sensor(2).width, 160);
  EXPECT_TRUE(d->GroundTruthAt("object", Nanoseconds(500'000'000)));
  // annotations.csv: tag corners and collars, each inside the image.
  std::istringstream csv(Read(dir / "annotations.csv"));
  std::string line;
  int tags = 0, collars = 0;
  while (std::getline(csv, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> f;
    std::stringstream ls(line);
    for (std::string x; std::getline(ls, x, ',');) f.push_back(x);
    ASSERT_EQ(f.size(), 7u) << line;
    const double u = std::stod(f[5]), v = std::stod(f[6]);
    EXPECT_GE(u, -0.5);
    EXPECT_LE(u, 159.5);
    EXPECT_GE(v, -0.5);
    EXPECT_LE(v, 119.5);
    tags += f[2] == "tag";
    collars += f[2] == "collar";
  }
  EXPECT_GT(tags, 20);
  EXPECT_GT(collars, 10);
}

TEST_F(RenderCli, IsDeterministic) {
  ASSERT_EQ(RenderTriangle(root_ / "a"), 0) << err_.str();
  ASSERT_EQ(RenderTriangle(root_ / "b"), 0) << err_.str();
  int files = 0;
  for (const auto& e : fs::recursive_directory_iterator(root_ / "a")) {
    if (!e.is_regular_file()) continue;
    const fs::path rel = fs::relative(e.path(), root_ / "a");
    EXPECT_EQ(Read(e.path()), Read(root_ / "b" / rel)) << rel;
    ++files;
  }
  EXPECT_GT(files, 20);
}

TEST_F(RenderCli, RefusesBadInputAndNeverOverwrites) {
  ASSERT_EQ(RenderTriangle(root_ / "tri"), 0) << err_.str();
  EXPECT_EQ(RenderTriangle(root_ / "tri"), 1);
  EXPECT_THAT(err_.str(), HasSubstr("never overwritten"));
  std::ofstream(root_ / "two.yaml")
      << "object: {polygon: [[0.3, 0], [-0.15, 0.26], [-0.15, -0.26]], pose: [0, 0, 0]}\n"
         "robots: [{id: 1, pose: [0.6, 0], footprint: point}, {id: 2, pose: [-0.6, 0], "
         "footprint: point}]\ngoal: [1, 0]\n---\n"
         "object: {circle: 0.2, pose: [0, 0, 0]}\n"
         "robots: [{id: 1, pose: [0.6, 0], footprint: point}, {id: 2, pose: [-0.6, 0], "
         "footprint: point}]\ngoal: [1, 0]\n";
  EXPECT_EQ(Run({"render", (root_ / "two.yaml").string(), "--out", (root_ / "x").string()}), 2);
  EXPECT_THAT(err_.str(), HasSubstr("one scenario document"));
  EXPECT_EQ(Run({"render", (root_ / "two.yaml").string(), "--out", (root_ / "x").string(), "--size",
                 "12x9"}),
            2);
  EXPECT_FALSE(fs::exists(root_ / "x"));
}

}  // namespace
}  // namespace corral
