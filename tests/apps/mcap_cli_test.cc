// MCAP in the commands: `corral replay FILE.mcap`, an export of the sample
// imported on the fly, replays exactly as the sample folder does (every
// scored field of every robot's JSON line equal; only the speeds differ); a
// file that is not there is refused naming it, and nothing is left behind.
// `corral record --mcap` refuses a bad path before it records.
#include <yaml-cpp/yaml.h>

#include <fstream>
#include <sstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "command_test.h"

namespace corral::testing {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
const fs::path kSample = fs::path(CORRAL_SOURCE_DIR) / "datasets" / "sample";

// Keys of timing, which differ from run to run.
bool Timing(const std::string& key) {
  return key == "fps" || key == "setup_s" || key.find("seconds") != std::string::npos ||
         key.find("_ms") != std::string::npos || key.find("cpu") != std::string::npos ||
         key.find("realtime") != std::string::npos;
}

// The same YAML (JSON) value, timing keys aside; the first difference in *at.
bool Same(const YAML::Node& a, const YAML::Node& b, const std::string& path, std::string* at) {
  if (a.Type() != b.Type()) {
    *at = path + ": types differ";
    return false;
  }
  if (a.IsMap()) {
    if (a.size() != b.size()) {
      *at = path + ": key counts differ";
      return false;
    }
    for (const auto& kv : a) {
      const std::string key = kv.first.as<std::string>();
      if (Timing(key)) continue;
      if (!b[key] || !Same(kv.second, b[key], path + "." + key, at)) {
        if (at->empty()) *at = path + "." + key + ": missing";
        return false;
      }
    }
    return true;
  }
  if (a.IsSequence()) {
    if (a.size() != b.size()) {
      *at = path + ": lengths differ";
      return false;
    }
    for (size_t i = 0; i < a.size(); ++i) {
      if (!Same(a[i], b[i], path + "[" + std::to_string(i) + "]", at)) return false;
    }
    return true;
  }
  if (a.IsScalar() && a.Scalar() != b.Scalar()) {
    *at = path + ": " + a.Scalar() + " != " + b.Scalar();
    return false;
  }
  return true;
}

TEST_F(CommandTest, ReplayOfAnMcapExportIsTheReplayOfTheDataset) {
  const fs::path mcap = root_ / "sample.mcap";
  ASSERT_EQ(Run({"dataset", "export", kSample.string(), "--mcap", mcap.string()}), 0) << err_.str();
  ASSERT_EQ(Run({"replay", kSample.string(), "--json", "--prefetch", "0"}), 0) << err_.str();
  const std::string folder = out_.str();
  ASSERT_EQ(Run({"replay", mcap.string(), "--json", "--prefetch", "0"}), 0) << err_.str();
  EXPECT_THAT(err_.str(), HasSubstr("sample.mcap: 300 frames imported"));
  const std::string file = out_.str();
  std::istringstream a(folder), b(file);
  std::string line_a, line_b;
  int lines = 0;
  while (std::getline(a, line_a)) {
    ASSERT_TRUE(std::getline(b, line_b)) << file;
    std::string at;
    EXPECT_TRUE(Same(YAML::Load(line_a), YAML::Load(line_b), "line " + std::to_string(lines), &at))
        << at << "\n"
        << line_a << "\n"
        << line_b;
    ++lines;
  }
  EXPECT_FALSE(std::getline(b, line_b)) << "more lines from the file";
  EXPECT_EQ(lines, 4) << "three robots and the summary";
  for (const auto& e : fs::directory_iterator(fs::temp_directory_path())) {
    EXPECT_NE(e.path().filename().string(), "corral-replay-" + std::to_string(::getpid()))
        << "the imported dataset is removed";
  }
}

TEST_F(CommandTest, ReplayOfAMissingMcapNamesIt) {
  EXPECT_EQ(Run({"replay", (root_ / "nothing.mcap").string()}), 2);
  EXPECT_THAT(err_.str(), HasSubstr("nothing.mcap"));
  EXPECT_THAT(err_.str(), HasSubstr("not replayed"));
}

TEST_F(CommandTest, RecordRefusesABadMcapPathBeforeRecording) {
  const std::string team = (kSample / "team.yaml").string();
  EXPECT_EQ(Run({"record", (root_ / "rec").string(), "--team", team, "--mcap",
                 (root_ / "rec.txt").string()}),
            2);
  EXPECT_THAT(err_.str(), HasSubstr("--mcap"));
  std::ofstream(root_ / "there.mcap") << "keep";
  EXPECT_EQ(Run({"record", (root_ / "rec").string(), "--team", team, "--mcap",
                 (root_ / "there.mcap").string()}),
            2);
  EXPECT_THAT(err_.str(), HasSubstr("there.mcap: exists"));
  EXPECT_FALSE(fs::exists(root_ / "rec"));
}

}  // namespace
}  // namespace corral::testing
