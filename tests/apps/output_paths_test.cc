// Output options checked before the work: `replay --video`, `simulate
// --video` and `demo --out` refuse a path they cannot write with the option,
// the path and the reason, and write nothing.
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "command_test.h"

namespace corral {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::IsEmpty;

const fs::path kSource = CORRAL_SOURCE_DIR;

using OutputPaths = testing::CommandTest;

TEST_F(OutputPaths, ReplayVideoIsCheckedBeforeTheReplay) {
  const fs::path sample = kSource / "datasets" / "sample";
  EXPECT_EQ(Run({"replay", sample.string(), "--video", (root_ / "run.avi").string()}),
            kExitRefused);
  EXPECT_THAT(err_.str(), HasSubstr("error: --video: " + (root_ / "run.avi").string() +
                                    ": writes .mp4 only, not '.avi'"));
  EXPECT_THAT(out_.str(), IsEmpty());  // no replay ran
  const fs::path missing = root_ / "no" / "such" / "run.mp4";
  EXPECT_EQ(Run({"replay", sample.string(), "--video", missing.string()}), kExitRefused);
  EXPECT_THAT(err_.str(), HasSubstr(missing.string() + ": cannot write: no folder " +
                                    (root_ / "no" / "such").string()));
  fs::create_directories(root_ / "taken.mp4");
  EXPECT_EQ(Run({"replay", sample.string(), "--video", (root_ / "taken.mp4").string()}),
            kExitRefused);
  EXPECT_THAT(err_.str(), HasSubstr("taken.mp4: is a folder"));
  EXPECT_THAT(out_.str(), IsEmpty());
  EXPECT_FALSE(fs::exists(missing.parent_path()));
}

TEST_F(OutputPaths, SimulateVideoIsCheckedBeforeTheSimulation) {
  const std::string scenario =
      (kSource / "examples" / "scenarios" / "triangle-3-rect.yaml").string();
  EXPECT_EQ(Run({"simulate", scenario, "--video", (root_ / "run.gif").string()}), kExitRefused);
  EXPECT_THAT(err_.str(),
              HasSubstr("error: --video: " + (root_ / "run.gif").string() + ": writes .mp4 only"));
  EXPECT_THAT(out_.str(), IsEmpty());
}

// Without ffmpeg the video cannot be made: said before the work, not after.
TEST_F(OutputPaths, AVideoWithoutFfmpegIsRefusedUpFront) {
  const char* path = std::getenv("PATH");
  const std::string saved = path ? path : "";
  fs::create_directories(root_ / "empty-bin");
  ::setenv("PATH", (root_ / "empty-bin").c_str(), 1);
  const fs::path video = root_ / "run.mp4";
  const int status =
      Run({"replay", (kSource / "datasets" / "sample").string(), "--video", video.string()});
  ::setenv("PATH", saved.c_str(), 1);
  EXPECT_EQ(status, kExitRefused);
  EXPECT_THAT(err_.str(), HasSubstr("error: --video: " + video.string() +
                                    ": the ffmpeg executable is not on PATH"));
  EXPECT_THAT(out_.str(), IsEmpty());
  EXPECT_FALSE(fs::exists(video));
}

class DemoOut : public OutputPaths {
 protected:
  void SetUp() override {
    OutputPaths::SetUp();
    examples_ = root_ / "examples";
    fs::create_directories(examples_);
    fs::copy_file(kSource / "examples" / "figure3.yaml", examples_ / "figure3.yaml");
  }
  int Demo(const fs::path& out) {
    return Run({"demo", "--examples", examples_.string(), "--out", out.string()});
  }
  fs::path examples_;
};

TEST_F(DemoOut, AFileIsNotAFolder) {
  const fs::path file = root_ / "figures";
  std::ofstream(file) << "keep me\n";
  EXPECT_EQ(Demo(file), kExitRefused);
  EXPECT_THAT(err_.str(),
              HasSubstr("error: --out: " + file.string() + ": is a file, not a folder"));
  EXPECT_THAT(out_.str(), IsEmpty());  // no scene was run
  std::ifstream in(file);
  std::string text((std::istreambuf_iterator<char>(in)), {});
  EXPECT_EQ(text, "keep me\n");
}

TEST_F(DemoOut, AFolderThatCannotBeMade) {
  // Under a file: no folder can be made there, whoever runs the test.
  std::ofstream(root_ / "plain") << "x\n";
  const fs::path out = root_ / "plain" / "figures";
  EXPECT_EQ(Demo(out), kExitRefused);
  EXPECT_THAT(err_.str(), HasSubstr("error: --out: " + out.string() + ": cannot create: "));
  EXPECT_THAT(out_.str(), IsEmpty());
}

TEST_F(DemoOut, AFolderThatIsNotWritable) {
  if (::geteuid() == 0) GTEST_SKIP() << "root writes into any folder";
  const fs::path out = root_ / "locked";
  fs::create_directories(out);
  ::chmod(out.c_str(), 0555);
  EXPECT_EQ(Demo(out), kExitRefused);
  ::chmod(out.c_str(), 0755);
  EXPECT_THAT(err_.str(), HasSubstr("error: --out: " + out.string() +
                                    ": the folder is not "
                                    "writable"));
  EXPECT_TRUE(fs::is_empty(out));
}

// As render --out and detect --draw: a missing folder is made with its
// parents; figures already there of the same name are replaced.
TEST_F(DemoOut, MissingParentsAreMadeAndFiguresReplaced) {
  const fs::path out = root_ / "a" / "b" / "figures";
  ASSERT_EQ(Demo(out), kExitOk) << err_.str();
  ASSERT_TRUE(fs::is_regular_file(out / "figure3.png"));
  std::ofstream(out / "figure3.png", std::ios::trunc) << "old";
  ASSERT_EQ(Demo(out), kExitOk) << err_.str();
  EXPECT_GT(fs::file_size(out / "figure3.png"), 3u);
  std::vector<fs::path> left;
  for (const auto& e : fs::directory_iterator(out)) left.push_back(e.path().filename());
  EXPECT_EQ(left, std::vector<fs::path>{"figure3.png"});  // no temporary file left
}

}  // namespace
}  // namespace corral
