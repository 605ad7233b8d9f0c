// The shipped sample (datasets/sample): it passes `corral dataset check`, and
// `corral render` of its scenario with the command line of its README
// reproduces every file bit for bit.
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <string>

#include "apps/command_test.h"
#include "corral/datasets/dataset.h"
#include "corral/scene/team.h"

namespace corral {
namespace {

namespace fs = std::filesystem;

const fs::path kSample = fs::path(CORRAL_SOURCE_DIR) / "datasets" / "sample";

std::string Bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

using SampleTest = testing::CommandTest;

TEST_F(SampleTest, PassesTheDatasetCheck) {
  EXPECT_EQ(Run({"dataset", "check", kSample.string()}), kExitOk) << err_.str();
  std::vector<DatasetProblem> problems;
  const auto dataset = Dataset::Open(kSample, &problems);
  ASSERT_TRUE(dataset);
  EXPECT_EQ(dataset->Robots(), (std::vector<int>{1, 2, 3}));
  EXPECT_EQ(dataset->Frames(2).size(), 100u);
  const auto teams = LoadTeams(kSample / "team.yaml");
  ASSERT_TRUE(teams.size() == 1 && teams[0].team) << teams[0].error->Message();
  EXPECT_EQ(teams[0].team->object.tags.ids, (std::vector<int>{0, 1, 2}));
}

TEST_F(SampleTest, RenderReproducesItBitForBit) {
  const fs::path out = root_ / "sample";
  ASSERT_EQ(
      Run({"render", (kSample / "scenario.yaml").string(), "--out", out.string(), "--noise", "0",
           "--blur", "0", "--vignetting", "0", "--floor-jitter", "0", "--floor-cell", "1"}),
      kExitOk)
      << err_.str();
  int files = 0;
  for (const auto& entry : fs::recursive_directory_iterator(out)) {
    if (!entry.is_regular_file()) continue;
    const fs::path rel = fs::relative(entry.path(), out);
    ASSERT_TRUE(fs::exists(kSample / rel)) << rel << " is not in the shipped sample";
    EXPECT_TRUE(Bytes(entry.path()) == Bytes(kSample / rel)) << rel << " differs";
    ++files;
  }
  // team.yaml, groundtruth.csv, annotations.csv; per robot sensor.yaml,
  // data.csv and 100 frames.
  EXPECT_EQ(files, 3 + 3 * (2 + 100));
}

}  // namespace
}  // namespace corral
