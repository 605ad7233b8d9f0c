// Tests of the dataset format: writer/reader round trip, random access and
// streaming, atomic writes, and a failing case for every check.
#include "corral/datasets/dataset.h"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>
#include <random>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <opencv2/imgcodecs.hpp>

namespace corral {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

constexpr char kTeam[] = R"(name: two
object:
  polygon: [[0.3, 0], [-0.15, 0.26], [-0.15, -0.26]]
  pose: [0, 0, 0]
robots:
  - {id: 1, pose: [0.5, 0, 0], footprint: point}
  - {id: 2, pose: [-0.5, 0, 0], footprint: point}
)";

CameraSensor Sensor(int width = 64, int height = 48) {
  CameraSensor s;
  s.camera_model = "omni";
  s.intrinsics = {1.05, 300.0, 301.0, 32.0, 24.0};
  s.distortion_model = "radtan";
  s.distortion_coefficients = {-0.1, 0.02, 1e-4, -2e-4};
  s.width = width;
  s.height = height;
  s.rate_hz = 10.0;
  s.T_BS = {1, 0, 0, 0.01, 0, 1, 0, 0, 0, 0, 1, 0.3, 0, 0, 0, 1};
  return s;
}

cv::Mat Image(int seed, int width = 64, int height = 48) {
  cv::Mat m(height, width, CV_8UC3);
  cv::RNG rng(seed);
  rng.fill(m, cv::RNG::UNIFORM, 0, 256);
  return m;
}

class DatasetTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() /
            ("corral-dataset-" + std::to_string(::getpid()) + "-" +
             ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(root_);
    fs::create_directories(root_);
  }
  void TearDown() override { fs::remove_all(root_); }

  // Robot 1 at 10 Hz with one dropped frame, robot 2 offset by 30 ms.
  fs::path WriteGood(const std::string& name = "good") {
    std::string error;
    auto w = DatasetWriter::Create(root_ / name, kTeam, &error);
    EXPECT_TRUE(w) << error;
    EXPECT_TRUE(w->AddRobot(1, Sensor(), &error)) << error;
    EXPECT_TRUE(w->AddRobot(2, Sensor(), &error)) << error;
    for (int k : {0, 1, 2, 4, 5}) {
      EXPECT_TRUE(w->AddFrame(1, Nanoseconds(1'000'000'000 + k * 100'000'000), Image(k), &error));
    }
    for (int k = 0; k < 5; ++k) {
      EXPECT_TRUE(
          w->AddFrame(2, Nanoseconds(1'030'000'000 + k * 100'000'000), Image(50 + k), &error));
    }
    w->AddGroundTruth({Nanoseconds(1'000'000'000), "object", Pose2(0, 0, 3.0)});
    w->AddGroundTruth({Nanoseconds(1'400'000'000), "object", Pose2(0.4, -0.2, -3.0)});
    w->AddGroundTruth({Nanoseconds(1'000'000'000), "robot1", Pose2(0.5, 0, 0)});
    EXPECT_TRUE(w->Finish(&error)) << error;
    return root_ / name;
  }

  static std::string CameraFile(const fs::path& dir, int robot, const std::string& name) {
    return (CameraFolder(dir, robot) / name).string();
  }

  static void Rewrite(const fs::path& path, const std::string& text) {
    std::ofstream(path, std::ios::binary | std::ios::trunc) << text;
  }

  static std::string Read(const fs::path& path) {
    std::ifstream in(path);
    return std::string(std::istreambuf_iterator<char>(in), {});
  }

  // The one problem expected, with its file and line.
  static void ExpectProblem(const fs::path& dir, const fs::path& file, int line,
                            const std::string& text) {
    const auto problems = CheckDataset(dir);
    bool found = false;
    for (const auto& p : problems) {
      found =
          found || (p.file == file && p.line == line && p.message.find(text) != std::string::npos);
    }
    EXPECT_TRUE(found) << "expected " << file << ":" << line << ": ..." << text << "; got "
                       << problems.size() << " problems"
                       << (problems.empty() ? "" : ", first: " + problems[0].Message());
  }

  fs::path root_;
};

TEST_F(DatasetTest, RoundTrip) {
  const fs::path dir = WriteGood();
  EXPECT_TRUE(CheckDataset(dir).empty());
  std::vector<DatasetProblem> problems;
  const auto d = Dataset::Open(dir, &problems);
  ASSERT_TRUE(d) << problems[0].Message();
  EXPECT_EQ(d->Robots(), (std::vector<int>{1, 2}));
  const CameraSensor& s = d->Sensor(1);
  const CameraSensor e = Sensor();
  EXPECT_EQ(s.camera_model, e.camera_model);
  EXPECT_EQ(s.intrinsics, e.intrinsics);
  EXPECT_EQ(s.distortion_model, e.distortion_model);
  EXPECT_EQ(s.distortion_coefficients, e.distortion_coefficients);
  EXPECT_EQ(s.width, e.width);
  EXPECT_EQ(s.height, e.height);
  EXPECT_EQ(s.rate_hz, e.rate_hz);
  EXPECT_EQ(s.T_BS, e.T_BS);
  ASSERT_EQ(d->Frames(1).size(), 5u);
  const cv::Mat back = cv::imread(d->Frames(1)[3].image.string(), cv::IMREAD_UNCHANGED);
  EXPECT_EQ(cv::norm(back, Image(4), cv::NORM_INF), 0.0);  // PNG is lossless
  // Each robot's folder is a valid EuRoC sequence.
  EXPECT_TRUE(fs::exists(dir / "robot2" / "mav0" / "cam0" / "data.csv"));
}

TEST_F(DatasetTest, StreamsInTimestampOrderAndFindsFramesByTime) {
  const auto d = Dataset::Open(WriteGood(), nullptr);
  ASSERT_TRUE(d);
  auto stream = d->MergedFrames();
  std::vector<std::pair<int, int64_t>> seen;
  while (auto f = stream.Next()) seen.emplace_back(f->robot, f->stamp.count() / 10'000'000);
  ASSERT_EQ(seen.size(), 10u);
  for (size_t i = 1; i < seen.size(); ++i) EXPECT_LE(seen[i - 1].second, seen[i].second);
  EXPECT_EQ(seen[0], std::make_pair(1, int64_t{100}));
  EXPECT_EQ(seen[1], std::make_pair(2, int64_t{103}));
  EXPECT_FALSE(d->FrameAt(1, Nanoseconds(999'999'999)));
  EXPECT_EQ(d->FrameAt(1, Nanoseconds(1'350'000'000))->stamp, Nanoseconds(1'200'000'000));
  EXPECT_EQ(d->FrameAt(1, Nanoseconds(1'400'000'000))->stamp, Nanoseconds(1'400'000'000));
  // Ground truth interpolates, angles the short way across +-pi.
  const auto mid = d->GroundTruthAt("object", Nanoseconds(1'200'000'000));
  ASSERT_TRUE(mid);
  EXPECT_NEAR(mid->t.x(), 0.2, 1e-12);
  EXPECT_NEAR(std::abs(WrapAngle(mid->theta)), std::numbers::pi, 1e-9);
  EXPECT_FALSE(d->GroundTruthAt("object", Nanoseconds(2'000'000'000)));
  EXPECT_FALSE(d->GroundTruthAt("robot2", Nanoseconds(1'000'000'000)));
}

TEST_F(DatasetTest, SummaryReportsRatesAndGaps) {
  const auto d = Dataset::Open(WriteGood(), nullptr);
  ASSERT_TRUE(d);
  const DatasetSummary s = Summarize(*d);
  ASSERT_EQ(s.robots.size(), 2u);
  EXPECT_NEAR(s.robots[0].duration_s, 0.5, 1e-12);
  EXPECT_NEAR(s.robots[0].rate_hz, 8.0, 1e-9);
  EXPECT_EQ(s.robots[0].gaps, 1);
  EXPECT_NEAR(s.robots[0].largest_gap_s, 0.2, 1e-12);
  EXPECT_EQ(s.robots[1].gaps, 0);
  EXPECT_NEAR(s.duration_s, 0.5, 1e-12);  // 1.0 s to robot 1's 1.5 s
  EXPECT_NEAR(s.start_s, 1.0, 1e-12);
  EXPECT_EQ(s.ground_truth_samples, 3u);
}

TEST_F(DatasetTest, WriterNeverOverwritesAndCleansUpWhenAbandoned) {
  const fs::path dir = WriteGood();
  std::string error;
  EXPECT_FALSE(DatasetWriter::Create(dir, kTeam, &error));
  EXPECT_THAT(error, HasSubstr("never overwritten"));
  fs::path tmp;
  {
    auto w = DatasetWriter::Create(root_ / "abandoned", kTeam, &error);
    ASSERT_TRUE(w);
    ASSERT_TRUE(w->AddRobot(1, Sensor(), &error));
    EXPECT_FALSE(w->AddFrame(1, Nanoseconds(5), Image(1, 32, 32), &error));
    EXPECT_THAT(error, HasSubstr("32x32"));
    ASSERT_TRUE(w->AddFrame(1, Nanoseconds(5), Image(1), &error));
    EXPECT_FALSE(w->AddFrame(1, Nanoseconds(5), Image(1), &error));
    EXPECT_THAT(error, HasSubstr("increase"));
    tmp = w->temporary_dir();
    EXPECT_TRUE(fs::exists(tmp));
  }
  EXPECT_FALSE(fs::exists(tmp));
  EXPECT_FALSE(fs::exists(root_ / "abandoned"));
}

TEST_F(DatasetTest, AWriteKilledHalfWayLeavesNoDataset) {
  const fs::path dir = root_ / "killed";
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    std::string error;
    auto w = DatasetWriter::Create(dir, kTeam, &error);
    if (!w || !w->AddRobot(1, Sensor(), &error)) ::_exit(3);
    for (int k = 0; k < 3; ++k) w->AddFrame(1, Nanoseconds(k + 1), Image(k), &error);
    ::raise(SIGKILL);  // no destructor, no Finish
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFSIGNALED(status));
  EXPECT_FALSE(fs::exists(dir));
  const auto problems = CheckDataset(dir);
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_THAT(problems[0].message, HasSubstr("not a dataset folder"));
}

TEST_F(DatasetTest, MissingFrame) {
  const fs::path dir = WriteGood();
  fs::remove(CameraFolder(dir, 1) / "data" / "1200000000.png");
  ExpectProblem(dir, CameraFolder(dir, 1) / "data.csv", 4, "1200000000.png is missing");
}

TEST_F(DatasetTest, CorruptAndTruncatedFrames) {
  const fs::path dir = WriteGood();
  const fs::path png = CameraFolder(dir, 2) / "data" / "1130000000.png";
  const std::string bytes = Read(png);
  Rewrite(png, bytes.substr(0, bytes.size() / 3));
  Rewrite(CameraFolder(dir, 2) / "data" / "1230000000.png", "not a png at all");
  ExpectProblem(dir, CameraFolder(dir, 2) / "data.csv", 3, "cannot be decoded");
  ExpectProblem(dir, CameraFolder(dir, 2) / "data.csv", 4, "cannot be decoded");
}

TEST_F(DatasetTest, ResolutionDiffersFromSensor) {
  const fs::path dir = WriteGood();
  cv::imwrite((CameraFolder(dir, 1) / "data" / "1000000000.png").string(), Image(0, 60, 48));
  ExpectProblem(dir, CameraFolder(dir, 1) / "data.csv", 2, "60x48, sensor.yaml says 64x48");
}

TEST_F(DatasetTest, UnsortedAndDuplicateTimestamps) {
  const fs::path dir = WriteGood();
  const fs::path csv = CameraFolder(dir, 1) / "data.csv";
  Rewrite(csv,
          "#timestamp [ns],filename\n1100000000,1100000000.png\n1000000000,1000000000.png\n"
          "1100000000,1200000000.png\n");
  ExpectProblem(dir, csv, 3, "earlier than line 2");
  ExpectProblem(dir, csv, 4, "duplicate timestamp 1100000000 (first on line 2)");
}

// Only regular files inside the dataset are frames: a symbolic link loop, a
// directory and a FIFO are reported (the FIFO never opened, so the check
// cannot block), and so is a frame whose name or link leads out.
TEST_F(DatasetTest, FramesThatAreNotRegularFilesInsideTheDataset) {
  const fs::path dir = WriteGood();
  const fs::path data = CameraFolder(dir, 1) / "data";
  fs::remove(data / "1000000000.png");
  fs::create_symlink("1000000000.png", data / "1000000000.png");
  fs::remove(data / "1100000000.png");
  fs::create_directory(data / "1100000000.png");
  fs::remove(data / "1200000000.png");
  ASSERT_EQ(::mkfifo((data / "1200000000.png").c_str(), 0600), 0);
  fs::remove(data / "1400000000.png");
  fs::create_symlink("/etc/passwd", data / "1400000000.png");
  const fs::path csv = CameraFolder(dir, 1) / "data.csv";
  ExpectProblem(dir, csv, 2, "frame 1000000000.png cannot be resolved: ");
  ExpectProblem(dir, csv, 3, "frame 1100000000.png is a directory");
  ExpectProblem(dir, csv, 4, "frame 1200000000.png is not a regular file");
  ExpectProblem(dir, csv, 5, "frame 1400000000.png leads out of the dataset (to /etc/passwd)");
  // A name that climbs out is refused when the dataset is opened.
  const fs::path csv2 = CameraFolder(dir, 2) / "data.csv";
  Rewrite(csv2,
          "#timestamp [ns],filename\n1030000000,../../../../../etc/passwd\n"
          "1130000000,/etc/passwd\n1230000000,1230000000.png\n");
  std::vector<DatasetProblem> problems;
  EXPECT_FALSE(Dataset::Open(dir, &problems));
  ExpectProblem(dir, csv2, 2, "frame '../../../../../etc/passwd' leads out of the dataset");
  ExpectProblem(dir, csv2, 3, "frame '/etc/passwd' leads out of the dataset");
}

// A robot whose data.csv lists no frame is a problem, not a robot that
// scores nothing.
TEST_F(DatasetTest, ARobotWithoutFrames) {
  const fs::path dir = WriteGood();
  const fs::path csv = CameraFolder(dir, 2) / "data.csv";
  Rewrite(csv, "#timestamp [ns],filename\n");
  ExpectProblem(dir, csv, 0, "lists no frames");
  EXPECT_FALSE(Dataset::Open(dir, nullptr));
}

// `check` applies the camera rules replay and detect read sensor.yaml with:
// a negative focal length, an omni xi below 0.
TEST_F(DatasetTest, CameraParametersTheReadersRefuse) {
  for (const std::string& intrinsics :
       {std::string("[1.05, -300.0, 301.0, 32.0, 24.0]"), std::string("[-5, 300, 301, 32, 24]")}) {
    const fs::path dir = WriteGood("cam" + std::to_string(intrinsics.size()));
    const fs::path sensor = CameraFolder(dir, 1) / "sensor.yaml";
    std::string text = Read(sensor);
    const size_t at = text.find("intrinsics: ");
    ASSERT_NE(at, std::string::npos);
    text.replace(at, text.find('\n', at) - at, "intrinsics: " + intrinsics);
    Rewrite(sensor, text);
    ExpectProblem(dir, sensor, 0, "intrinsics");
  }
}

TEST_F(DatasetTest, MalformedCsv) {
  const fs::path dir = WriteGood();
  const fs::path csv = CameraFolder(dir, 2) / "data.csv";
  Rewrite(csv, "#timestamp [ns],filename\n1030000000,a.png,extra\nabc,b.png\n");
  ExpectProblem(dir, csv, 2, "got 3 fields");
  ExpectProblem(dir, csv, 3, "'abc' is not a non-negative integer");
}

TEST_F(DatasetTest, UnknownRobotAndRobotWithoutRecording) {
  const fs::path dir = WriteGood();
  fs::create_directories(dir / "robot9" / "mav0" / "cam0");
  ExpectProblem(dir, dir / "robot9", 0, "robot 9 is not in team.yaml");
  fs::remove_all(dir / "robot2");
  ExpectProblem(dir, dir, 0, "robot 2 of team.yaml has no recording");
}

TEST_F(DatasetTest, MalformedSensorYaml) {
  const fs::path dir = WriteGood();
  const fs::path yaml = CameraFolder(dir, 1) / "sensor.yaml";
  Rewrite(yaml, "sensor_type: camera\nrate_hz: [1, 2\n");
  ExpectProblem(dir, yaml, 3, "malformed YAML");
  std::string text = Read(CameraFolder(dir, 2) / "sensor.yaml");
  text.replace(text.find("intrinsics: ["), 13, "intrinsics: [7, ");
  Rewrite(CameraFolder(dir, 2) / "sensor.yaml", text);
  ExpectProblem(dir, CameraFolder(dir, 2) / "sensor.yaml", 11, "omni takes 5 values, got 6");
}

TEST_F(DatasetTest, SensorFieldsAreChecked) {
  const fs::path dir = WriteGood();
  const fs::path yaml = CameraFolder(dir, 1) / "sensor.yaml";
  Rewrite(yaml,
          "sensor_type: camera\nT_BS: {cols: 4, rows: 3, data: [1]}\nrate_hz: -1\n"
          "resolution: [64.5, 48]\ncamera_model: fisheye\ndistortion_model: equi\n");
  ExpectProblem(dir, yaml, 2, "T_BS: must be 4 x 4");
  ExpectProblem(dir, yaml, 3, "rate_hz: must be a positive number");
  ExpectProblem(dir, yaml, 4, "whole pixels");
  ExpectProblem(dir, yaml, 5, "'fisheye' is not omni, ds, eucm or pinhole");
  ExpectProblem(dir, yaml, 6, "'equi' is not radtan, equidistant or none");
}

// The fisheye models of Kalibr camchains: eucm (6 intrinsics, no
// distortion) and pinhole + equidistant (Kannala-Brandt, 4 coefficients).
TEST_F(DatasetTest, EucmAndEquidistantSensorsAreAccepted) {
  const fs::path dir = WriteGood();
  const fs::path yaml = CameraFolder(dir, 1) / "sensor.yaml";
  std::string text = Read(yaml);
  text = text.substr(0, text.find("camera_model:"));  // the model keys come last
  Rewrite(yaml, text + "camera_model: eucm\nintrinsics: [0.6, 1.1, 300, 300, 32, 24]\n");
  EXPECT_TRUE(CheckDataset(dir).empty());
  Rewrite(yaml, text +
                    "camera_model: pinhole\nintrinsics: [300, 300, 32, 24]\n"
                    "distortion_model: equidistant\ndistortion_coefficients: [0.1, 0, 0, 0]\n");
  EXPECT_TRUE(CheckDataset(dir).empty());
  Rewrite(yaml, text +
                    "camera_model: pinhole\nintrinsics: [300, 300, 32, 24]\n"
                    "distortion_model: equidistant\ndistortion_coefficients: [0.1, 0]\n");
  EXPECT_FALSE(CheckDataset(dir).empty());
  Rewrite(yaml, text + "camera_model: eucm\nintrinsics: [0.6, 1.1, 300, 300, 320]\n");
  EXPECT_FALSE(CheckDataset(dir).empty());
}

TEST_F(DatasetTest, KalibrsDistortionKeyIsReadToo) {
  const fs::path dir = WriteGood();
  const fs::path yaml = CameraFolder(dir, 1) / "sensor.yaml";
  std::string text = Read(yaml);
  text.replace(text.find("distortion_coefficients:"), 24, "distortion_coeffs:");
  Rewrite(yaml, text);
  const auto d = Dataset::Open(dir, nullptr);
  ASSERT_TRUE(d);
  EXPECT_EQ(d->Sensor(1).distortion_coefficients, Sensor().distortion_coefficients);
  text.replace(text.find("distortion_coeffs: ["), 20, "distortion_coeffs: [9, ");
  Rewrite(yaml, text);
  ExpectProblem(dir, yaml, 13, "distortion_coeffs: radtan takes 4 values");
}

TEST_F(DatasetTest, TeamFileIsRequiredAndValidated) {
  const fs::path dir = WriteGood();
  Rewrite(dir / "team.yaml", "object: {polygon: [[0, 0], [0, 1], [1, 0]]}\nrobots: []\n");
  const auto problems = CheckDataset(dir);
  ASSERT_FALSE(problems.empty());
  EXPECT_EQ(problems[0].file, dir / "team.yaml");
  fs::remove(dir / "team.yaml");
  ExpectProblem(dir, dir / "team.yaml", 0, "missing");
}

TEST_F(DatasetTest, GroundTruthRowsAreChecked) {
  const fs::path dir = WriteGood();
  Rewrite(dir / "groundtruth.csv",
          "#timestamp [ns],entity,x,y,theta\n1,object,0,0,nan\n2,robot7,0,0,0\n3,object,0,0\n"
          "5,robot1,0,0,0\n4,robot1,0,0,0\n");
  ExpectProblem(dir, dir / "groundtruth.csv", 2, "finite numbers");
  ExpectProblem(dir, dir / "groundtruth.csv", 3, "unknown entity 'robot7'");
  ExpectProblem(dir, dir / "groundtruth.csv", 4, "got 4 fields");
  ExpectProblem(dir, dir / "groundtruth.csv", 6, "not after line 5");
}

}  // namespace
}  // namespace corral
