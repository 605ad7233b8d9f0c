// `corral simulate`: one JSON line, deterministic for a seed (but for
// steps_per_s), trials, exit statuses, figures.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "corral/apps/commands.h"

namespace corral {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

std::string Scenario(const std::string& name) {
  return std::string(CORRAL_SOURCE_DIR) + "/examples/scenarios/" + name;
}

int Main(std::vector<std::string> args, std::string* out, std::string* err) {
  std::ostringstream o, e;
  args.insert(args.begin(), "corral");
  std::vector<const char*> argv;
  for (const auto& a : args) argv.push_back(a.c_str());
  const int status = RunMain(static_cast<int>(argv.size()), argv.data(), o, e);
  *out = o.str();
  *err = e.str();
  return status;
}

std::string LastLine(const std::string& s) {
  std::string t = s;
  while (!t.empty() && t.back() == '\n') t.pop_back();
  return t.substr(t.rfind('\n') == std::string::npos ? 0 : t.rfind('\n') + 1);
}

std::string WithoutRate(const std::string& json) {
  return std::regex_replace(json, std::regex("\"steps_per_s\":[^,}]*"), "");
}

TEST(SimulateCli, JsonIsOneDeterministicLine) {
  std::string out1, err1, out2, err2;
  const auto file = Scenario("triangle-3-rect.yaml");
  ASSERT_EQ(Main({"simulate", file, "--json", "--seed", "3"}, &out1, &err1), kExitOk) << err1;
  ASSERT_EQ(Main({"simulate", file, "--json", "--seed", "3"}, &out2, &err2), kExitOk);
  EXPECT_EQ(std::count(out1.begin(), out1.end(), '\n'), 1);
  const std::string line = LastLine(out1);
  EXPECT_EQ(WithoutRate(line), WithoutRate(LastLine(out2)));
  for (const char* key :
       {"\"name\":\"triangle-3-rect\"", "\"seed\":3", "\"success\":true",
        "\"time_to_goal\":", "\"closure_lost_steps\":0", "\"escaped\":false", "\"min_margin\":",
        "\"max_contact_depth\":", "\"modes\":{\"Enclose\":", "\"switches\":", "\"steps_per_s\":"}) {
    EXPECT_THAT(line, HasSubstr(key));
  }
}

TEST(SimulateCli, TrialsAggregate) {
  std::string out, err;
  ASSERT_EQ(
      Main({"simulate", Scenario("pentagon-5-points.yaml"), "--json", "--trials", "3"}, &out, &err),
      kExitOk)
      << err;
  const std::string line = LastLine(out);
  EXPECT_THAT(line, HasSubstr("\"trials\":3"));
  EXPECT_THAT(line, HasSubstr("\"success_rate\":1"));
  EXPECT_THAT(line, HasSubstr("\"closure_lost_steps\":{\"worst\":0"));
  EXPECT_THAT(line, HasSubstr("\"escapes\":0"));
  // The deepest contact is the deepest of the trials, each run alone (the
  // adversary pushes into its robots).
  ASSERT_EQ(
      Main({"simulate", Scenario("adversary-4-nomad.yaml"), "--json", "--trials", "3"}, &out, &err),
      kExitOk)
      << err;
  const std::string pushed = LastLine(out);
  const auto depth = [](const std::string& json) {
    std::smatch m;
    EXPECT_TRUE(std::regex_search(json, m, std::regex("\"max_contact_depth\":([0-9.e+-]+)")));
    return m.size() > 1 ? std::stod(m[1]) : -1.0;
  };
  double deepest = 0.0;
  for (const char* seed : {"1", "2", "3"}) {
    std::string one;
    ASSERT_EQ(Main({"simulate", Scenario("adversary-4-nomad.yaml"), "--json", "--seed", seed}, &one,
                   &err),
              kExitOk);
    deepest = std::max(deepest, depth(LastLine(one)));
  }
  EXPECT_GT(deepest, 0.0);
  EXPECT_NEAR(depth(pushed), deepest, 1e-6 * deepest);
}

// The sensing model knows every robot's identity; a team whose collars the
// live detector cannot tell apart is a risky run even when it succeeds.
TEST(SimulateCli, RobotsWhoseCollarsLookAlikeMakeTheRunRisky) {
  std::ifstream in(Scenario("triangle-3-rect.yaml"));
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string second = "{id: 2, pose: [-0.45, 0.6, 0.5], ";
  ASSERT_NE(text.find(second), std::string::npos);
  text.replace(text.find(second), second.size(), second + "collar: {rgb: [220, 40, 40]}, ");
  const fs::path twins =
      fs::temp_directory_path() / ("corral-twins-" + std::to_string(::getpid()) + ".yaml");
  std::ofstream(twins) << text;
  std::string out, err;
  ASSERT_EQ(Main({"simulate", twins.string(), "--json"}, &out, &err), kExitOk) << err;
  EXPECT_THAT(LastLine(out), HasSubstr("\"success\":true"));
  EXPECT_THAT(LastLine(out), HasSubstr("\"risky\":true,\"risks\":[\"collars\"]"));
  ASSERT_EQ(Main({"simulate", Scenario("triangle-3-rect.yaml"), "--json"}, &out, &err), kExitOk);
  EXPECT_THAT(LastLine(out), HasSubstr("\"risky\":false"));
  fs::remove(twins);
}

TEST(SimulateCli, ABadScenarioIsRefusedWithStatusTwo) {
  const fs::path bad =
      fs::temp_directory_path() / ("corral-bad-" + std::to_string(::getpid()) + ".yaml");
  std::ofstream(bad) << "object: {circle: 0.2, pose: [0, 0, 0]}\n"
                        "robots: [{id: 1, pose: [0.5, 0], footprint: point}, {id: 2, pose: [-0.5, "
                        "0], footprint: point}]\n"
                        "goal: [1, 0]\nnoise: {latency: -1}\n";
  std::string out, err;
  EXPECT_EQ(Main({"simulate", bad.string(), "--json"}, &out, &err), kExitRefused);
  EXPECT_THAT(err, HasSubstr(bad.string() + ":4:"));
  EXPECT_THAT(err, HasSubstr("document 1: noise.latency: must not be negative"));
  EXPECT_TRUE(out.empty());
  fs::remove(bad);
}

TEST(SimulateCli, PlotAndVideoAreWritten) {
  const fs::path dir = fs::temp_directory_path() / ("corral-sim-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::string out, err;
  ASSERT_EQ(Main({"simulate", Scenario("pentagon-5-points.yaml"), "--json", "--plot",
                  (dir / "run.png").string(), "--video", (dir / "run.mp4").string()},
                 &out, &err),
            kExitOk)
      << err;
  EXPECT_GT(fs::file_size(dir / "run.png"), 10000u);
  EXPECT_GT(fs::file_size(dir / "run.mp4"), 10000u);
  int files = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++files;
  EXPECT_EQ(files, 2) << "no temporary files left";
  EXPECT_EQ(
      Main({"simulate", Scenario("pentagon-5-points.yaml"), "--plot", (dir / "run.jpg").string()},
           &out, &err),
      kExitRefused);
  EXPECT_THAT(err, HasSubstr(".png or .svg"));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace corral
