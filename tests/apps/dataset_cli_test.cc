// Tests of `corral dataset check`, `info`, `export` and `import`.
#include <cmath>
#include <fstream>
#include <sstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "command_test.h"
#include "corral/datasets/dataset.h"
#include "corral/datasets/mcap.h"
#include "corral/datasets/ros2_messages.h"

namespace corral {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

class DatasetCli : public testing::CommandTest {
 protected:
  void SetUp() override {
    CommandTest::SetUp();
    dir_ = root_ / "dataset";
    std::string error;
    auto w = DatasetWriter::Create(
        dir_, R"(object: {polygon: [[0.3, 0], [-0.15, 0.26], [-0.15, -0.26]], pose: [0, 0, 0]}
robots:
  - {id: 4, pose: [0.5, 0], footprint: point}
  - {id: 7, pose: [-0.5, 0], footprint: point}
)",
        &error);
    ASSERT_TRUE(w) << error;
    CameraSensor s;
    s.intrinsics = {1.0, 11.5, 11.5, 15.5, 11.5};  // the sample's lens at 32x24
    s.width = 32;
    s.height = 24;
    s.rate_hz = 10;
    s.T_BS = {1, 0, 0, 0, 0, -1, 0, 0, 0, 0, -1, 0.45, 0, 0, 0, 1};  // down-looking, 0.45 m up
    for (int robot : {4, 7}) {
      ASSERT_TRUE(w->AddRobot(robot, s, &error)) << error;
      for (int k = 0; k < 4; ++k) {
        ASSERT_TRUE(w->AddFrame(robot, Nanoseconds((k + 1) * 100'000'000),
                                cv::Mat(24, 32, CV_8UC1, cv::Scalar(10 * k)), &error));
      }
    }
    ASSERT_TRUE(w->Finish(&error)) << error;
  }
  fs::path dir_;
};

TEST_F(DatasetCli, CheckPassesAGoodDataset) {
  EXPECT_EQ(Run({"dataset", "check", dir_.string()}), 0) << err_.str();
  EXPECT_THAT(out_.str(), HasSubstr(": ok"));
  EXPECT_EQ(Run({"dataset", "check", dir_.string(), "--json"}), 0);
  EXPECT_THAT(out_.str(), HasSubstr("\"ok\":true,\"problems\":[]"));
}

TEST_F(DatasetCli, CheckReportsEachProblemWithFileAndLine) {
  fs::remove(CameraFolder(dir_, 7) / "data" / "300000000.png");
  EXPECT_EQ(Run({"dataset", "check", dir_.string()}), 1);
  EXPECT_THAT(err_.str(), HasSubstr((CameraFolder(dir_, 7) / "data.csv").string() +
                                    ":4: frame 300000000.png is missing"));
  EXPECT_EQ(Run({"dataset", "check", dir_.string(), "--json"}), 1);
  EXPECT_THAT(out_.str(), HasSubstr("\"ok\":false"));
  EXPECT_THAT(out_.str(), HasSubstr("\"line\":4"));
}

TEST_F(DatasetCli, InfoSummarizes) {
  EXPECT_EQ(Run({"dataset", "info", dir_.string(), "--json"}), 0) << err_.str();
  EXPECT_THAT(out_.str(), HasSubstr("\"duration_s\":0.3"));
  EXPECT_THAT(out_.str(), HasSubstr("{\"id\":4,\"frames\":4"));
  EXPECT_THAT(out_.str(), HasSubstr("\"resolution\":[32,24]"));
  EXPECT_EQ(Run({"dataset", "info", dir_.string()}), 0);
  EXPECT_THAT(out_.str(), HasSubstr("2 robots"));
}

TEST_F(DatasetCli, InfoRefusesABrokenDataset) {
  fs::remove(dir_ / "team.yaml");
  EXPECT_EQ(Run({"dataset", "info", dir_.string()}), 1);
  EXPECT_THAT(err_.str(), HasSubstr("team.yaml: missing"));
  EXPECT_NE(Run({"dataset"}), 0);  // a subcommand is required
}

std::vector<uint8_t> Bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Every file of the folder by its path inside it, with the files' bytes.
std::map<std::string, std::vector<uint8_t>> Tree(const fs::path& dir) {
  std::map<std::string, std::vector<uint8_t>> files;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (e.is_regular_file()) files[fs::relative(e.path(), dir).string()] = Bytes(e.path());
  }
  return files;
}

const fs::path kSample = fs::path(CORRAL_SOURCE_DIR) / "datasets" / "sample";

TEST_F(DatasetCli, SampleRoundTripsThroughMcapByteForByte) {
  const fs::path mcap = root_ / "sample.mcap", back = root_ / "back";
  ASSERT_EQ(Run({"dataset", "export", kSample.string(), "--mcap", mcap.string(), "--progress"}), 0)
      << err_.str();
  EXPECT_THAT(out_.str(), HasSubstr("300 frames, 400 ground-truth poses"));
  EXPECT_THAT(err_.str(), HasSubstr("] 150/300 frames"));
  EXPECT_THAT(err_.str(), HasSubstr("] 300/300 frames\n"));
  ASSERT_EQ(Run({"dataset", "import", mcap.string(), "--out", back.string()}), 0) << err_.str();
  EXPECT_THAT(out_.str(), HasSubstr("300 frames"));
  EXPECT_EQ(Run({"dataset", "check", back.string()}), 0) << err_.str();

  auto original = Tree(kSample), copy = Tree(back);
  // groundtruth.csv is rebuilt from the poses: the same rows by value, yaw
  // in (-pi, pi], the sample's order by stamp.
  const std::vector<uint8_t> truth = copy["groundtruth.csv"];
  original.erase("groundtruth.csv");
  copy.erase("groundtruth.csv");
  ASSERT_EQ(copy.size(), original.size());
  for (const auto& [name, bytes] : original) {
    ASSERT_TRUE(copy.count(name)) << name;
    EXPECT_TRUE(copy.at(name) == bytes) << name << " differs";
  }
  std::vector<DatasetProblem> problems;
  const auto a = Dataset::Open(kSample, &problems), b = Dataset::Open(back, &problems);
  ASSERT_TRUE(a && b);
  ASSERT_EQ(a->GroundTruth().size(), b->GroundTruth().size());
  for (size_t k = 0; k < a->GroundTruth().size(); ++k) {
    const GroundTruthSample &x = a->GroundTruth()[k], &y = b->GroundTruth()[k];
    EXPECT_EQ(x.stamp, y.stamp);
    EXPECT_EQ(x.entity, y.entity);
    EXPECT_NEAR(x.pose.t.x(), y.pose.t.x(), 1e-15);
    EXPECT_NEAR(x.pose.t.y(), y.pose.t.y(), 1e-15);
    EXPECT_NEAR(std::remainder(x.pose.theta - y.pose.theta, 2 * M_PI), 0.0, 1e-12);
  }
  EXPECT_FALSE(truth.empty());
}

TEST_F(DatasetCli, ExportNeverOverwritesAndNamesABadDataset) {
  const fs::path mcap = root_ / "x.mcap";
  std::ofstream(mcap) << "keep";
  EXPECT_EQ(Run({"dataset", "export", dir_.string(), "--mcap", mcap.string()}), 2);
  EXPECT_THAT(err_.str(), HasSubstr("x.mcap: exists"));
  EXPECT_EQ(Bytes(mcap), (std::vector<uint8_t>{'k', 'e', 'e', 'p'}));
  fs::remove(dir_ / "team.yaml");
  EXPECT_EQ(Run({"dataset", "export", dir_.string(), "--mcap", (root_ / "y.mcap").string()}), 2);
  EXPECT_THAT(err_.str(), HasSubstr("team.yaml: missing"));
  EXPECT_FALSE(fs::exists(root_ / "y.mcap"));
}

class DatasetImportCli : public DatasetCli {
 protected:
  void SetUp() override {
    DatasetCli::SetUp();
    mcap_ = root_ / "in.mcap";
    ASSERT_EQ(Run({"dataset", "export", dir_.string(), "--mcap", mcap_.string()}), 0) << err_.str();
  }
  // `corral dataset import` that must fail with `why`, leaving nothing
  // beside `out` (no dataset, no temporary folder).
  void ExpectRefused(const std::vector<std::string>& args, const std::string& why) {
    const fs::path out = root_ / "refused";
    std::vector<std::string> all = {"dataset", "import"};
    all.insert(all.end(), args.begin(), args.end());
    all.insert(all.end(), {"--out", out.string()});
    const auto before = Tree(root_);
    EXPECT_EQ(Run(all), 2) << out_.str();
    EXPECT_THAT(err_.str(), HasSubstr(why));
    EXPECT_FALSE(fs::exists(out));
    EXPECT_EQ(Tree(root_).size(), before.size()) << "a file was left behind";
  }
  // A file with one /robot1 image topic of the given type and one message.
  fs::path OneImage(const std::string& topic, const std::string& type,
                    const std::string& definition, const std::vector<uint8_t>& cdr) {
    const fs::path p = root_ / "one.mcap";
    std::string error;
    auto w = McapWriter::Create(p, {}, &error);
    EXPECT_TRUE(w) << error;
    const uint16_t s = w->AddSchema(type, "ros2msg", definition);
    const uint16_t c = w->AddChannel(s, topic, "cdr");
    w->AddMessage(c, 5, 5, cdr);
    EXPECT_TRUE(w->Finish(&error)) << error;
    return p;
  }
  fs::path mcap_;
};

TEST_F(DatasetImportCli, OwnExportNeedsNoOptionsAndCanTakeThem) {
  const fs::path out = root_ / "back";
  ASSERT_EQ(Run({"dataset", "import", mcap_.string(), "--out", out.string()}), 0) << err_.str();
  EXPECT_EQ(Run({"dataset", "check", out.string()}), 0) << err_.str();
  for (int robot : {4, 7}) {
    EXPECT_EQ(Bytes(CameraFolder(out, robot) / "sensor.yaml"),
              Bytes(CameraFolder(dir_, robot) / "sensor.yaml"));
  }
  // --camera ID=sensor.yaml wins over the attachment.
  CameraSensor s;
  s.camera_model = "pinhole";
  s.intrinsics = {50, 50, 16, 12};
  s.width = 32;
  s.height = 24;
  s.rate_hz = 5;
  std::string error;
  auto w = DatasetWriter::Create(root_ / "other", "robots: []\n", &error);
  ASSERT_TRUE(w);
  ASSERT_TRUE(w->AddRobot(1, s, &error));
  ASSERT_TRUE(w->Finish(&error));
  const fs::path sensor = CameraFolder(root_ / "other", 1) / "sensor.yaml";
  const fs::path out2 = root_ / "back2";
  ASSERT_EQ(Run({"dataset", "import", mcap_.string(), "--out", out2.string(), "--camera",
                 "7=" + sensor.string()}),
            0)
      << err_.str();
  std::vector<DatasetProblem> problems;
  const auto taken = LoadSensor(CameraFolder(out2, 7) / "sensor.yaml", &problems);
  ASSERT_TRUE(taken);
  EXPECT_EQ(taken->camera_model, "pinhole");
  EXPECT_EQ(taken->intrinsics, s.intrinsics);
  EXPECT_EQ(taken->rate_hz, 5);
  EXPECT_EQ(Bytes(CameraFolder(out2, 4) / "sensor.yaml"),
            Bytes(CameraFolder(dir_, 4) / "sensor.yaml"));
}

TEST_F(DatasetImportCli, RefusesTruncatedAndCorruptFiles) {
  auto bytes = Bytes(mcap_);
  bytes.resize(bytes.size() * 2 / 3);
  const fs::path cut = root_ / "cut.mcap";
  std::ofstream(cut, std::ios::binary)
      .write(reinterpret_cast<const char*>(bytes.data()),
             static_cast<std::streamsize>(bytes.size()));
  ExpectRefused({cut.string()}, "cut.mcap: ");
  EXPECT_THAT(err_.str(), HasSubstr("truncated"));
  bytes = Bytes(mcap_);
  bytes[bytes.size() / 2] ^= 0x40;
  const fs::path bad = root_ / "bad.mcap";
  std::ofstream(bad, std::ios::binary)
      .write(reinterpret_cast<const char*>(bytes.data()),
             static_cast<std::streamsize>(bytes.size()));
  ExpectRefused({bad.string()}, "bad.mcap: ");
  EXPECT_THAT(err_.str(), HasSubstr("CRC mismatch"));
}

TEST_F(DatasetImportCli, RefusesAFileWithoutAnImageTopic) {
  const fs::path p = root_ / "log.mcap";
  std::string error;
  auto w = McapWriter::Create(p, {}, &error);
  ASSERT_TRUE(w);
  w->AddChannel(w->AddSchema("rcl_interfaces/msg/Log", "ros2msg", "string msg\n"), "/rosout",
                "cdr");
  ASSERT_TRUE(w->Finish(&error));
  ExpectRefused({p.string()}, "log.mcap: no image topic /robot<ID>/image_raw");
  EXPECT_THAT(err_.str(), HasSubstr("its topics: /rosout"));
}

TEST_F(DatasetImportCli, RefusesAnImageEncodingItDoesNotRead) {
  ros2::Image image;
  image.header.stamp = {0, 5};
  image.width = 2;
  image.height = 2;
  image.encoding = "mono16";
  image.step = 4;
  image.data.assign(8, 0);
  const fs::path p = OneImage("/robot1/image_raw", ros2::Image::kName,
                              ros2::Definition(ros2::Image{}), ros2::Encode(image));
  ExpectRefused({p.string(), "--team", (dir_ / "team.yaml").string(), "--camera",
                 (CameraFolder(dir_, 4) / "sensor.yaml").string()},
                "one.mcap: Message 0 on /robot1/image_raw at byte ");
  EXPECT_THAT(err_.str(), HasSubstr("encoding 'mono16' is not read (mono8, rgb8 or bgr8)"));
}

TEST_F(DatasetImportCli, RefusesMissingTeamCameraAndBadOptions) {
  ros2::CompressedImage image;
  image.header.stamp = {0, 5};
  image.format = "png";
  image.data = Bytes(dir_ / "robot4/mav0/cam0/data/100000000.png");
  const fs::path p = OneImage("/robot1/image_raw/compressed", ros2::CompressedImage::kName,
                              ros2::Definition(ros2::CompressedImage{}), ros2::Encode(image));
  ExpectRefused({p.string()}, "one.mcap: no team: give --team team.yaml");
  const std::string team = (dir_ / "team.yaml").string();
  ExpectRefused({p.string(), "--team", team}, "robot 1: no camera: give --camera 1=sensor.yaml");
  const std::string sensor = (CameraFolder(dir_, 4) / "sensor.yaml").string();
  ExpectRefused({p.string(), "--team", team, "--camera", "9=" + sensor},
                "--camera 9=...: robot 9 has no image topic");
  ExpectRefused({p.string(), "--team", team, "--camera", "x=" + sensor}, "'x' is not a robot id");
  ExpectRefused({p.string(), "--team", team, "--camera", sensor, "--camera", sensor},
                "a second camera for every robot");
  ExpectRefused({p.string(), "--team", (root_ / "none.yaml").string(), "--camera", sensor},
                "none.yaml: --team");
  // With both it imports, the PNG unchanged.
  const fs::path out = root_ / "ok";
  ASSERT_EQ(Run({"dataset", "import", p.string(), "--out", out.string(), "--team", team, "--camera",
                 sensor}),
            0)
      << err_.str();
  EXPECT_EQ(Bytes(CameraFolder(out, 1) / "data" / "5.png"), image.data);
}

TEST_F(DatasetImportCli, TakesJpegFramesAndAPinholeCameraInfo) {
  const fs::path p = root_ / "bag.mcap";
  std::string error;
  auto w = McapWriter::Create(p, {}, &error);
  ASSERT_TRUE(w) << error;
  const uint16_t image_schema = w->AddSchema(ros2::CompressedImage::kName, "ros2msg",
                                             ros2::Definition(ros2::CompressedImage{}));
  const uint16_t info_schema =
      w->AddSchema(ros2::CameraInfo::kName, "ros2msg", ros2::Definition(ros2::CameraInfo{}));
  std::map<int, std::pair<uint16_t, uint16_t>> channels;
  for (int robot : {4, 7}) {
    const std::string ns = "/robot" + std::to_string(robot);
    channels[robot] = {w->AddChannel(image_schema, ns + "/image_raw/compressed", "cdr"),
                       w->AddChannel(info_schema, ns + "/camera_info", "cdr")};
  }
  cv::Mat picture(24, 32, CV_8UC3);
  for (int y = 0; y < 24; ++y) {
    for (int x = 0; x < 32; ++x) picture.at<cv::Vec3b>(y, x) = cv::Vec3b(8 * x, 10 * y, 128);
  }
  std::vector<uint8_t> jpeg;
  ASSERT_TRUE(cv::imencode(".jpg", picture, jpeg, {cv::IMWRITE_JPEG_QUALITY, 95}));
  for (int k = 0; k < 5; ++k) {
    for (const auto& [robot, ids] : channels) {
      const uint64_t t = 1'000'000'000 + 200'000'000ull * k;  // 5 Hz
      ros2::CompressedImage m;
      m.header.stamp = ros2::ToTime(Nanoseconds(t));
      m.format = "rgb8; jpeg compressed bgr8";
      m.data = jpeg;
      w->AddMessage(ids.first, t, t, ros2::Encode(m));
      ros2::CameraInfo c;
      c.header = m.header;
      c.width = 32;
      c.height = 24;
      c.distortion_model = "plumb_bob";
      c.d = {-0.1, 0.01, 0.001, -0.002, 0};
      c.k = {40, 0, 15.5, 0, 41, 11.5, 0, 0, 1};
      w->AddMessage(ids.second, t, t, ros2::Encode(c));
    }
  }
  ASSERT_TRUE(w->Finish(&error)) << error;
  const fs::path out = root_ / "jpeg";
  ASSERT_EQ(Run({"dataset", "import", p.string(), "--out", out.string(), "--team",
                 (dir_ / "team.yaml").string()}),
            0)
      << err_.str();
  // Every file is valid; `dataset check` also says that no robot could be
  // replayed: a 43 deg pinhole looking straight down sees no collar.
  EXPECT_TRUE(CheckDataset(out).empty());
  EXPECT_EQ(Run({"dataset", "check", out.string()}), 1);
  EXPECT_THAT(err_.str(), HasSubstr("no pixel sees the elevations where the targets can appear"));
  std::vector<DatasetProblem> problems;
  const auto d = Dataset::Open(out, &problems);
  ASSERT_TRUE(d) << (problems.empty() ? "" : problems[0].Message());
  const CameraSensor& s = d->Sensor(4);
  // The mount: the team file's default camera, down-looking 0.45 m up.
  EXPECT_EQ(s.T_BS, (std::array<double, 16>{1, 0, 0, 0, 0, -1, 0, 0, 0, 0, -1, 0.45, 0, 0, 0, 1}));
  EXPECT_EQ(s.camera_model, "pinhole");
  EXPECT_EQ(s.intrinsics, (std::vector<double>{40, 41, 15.5, 11.5}));
  EXPECT_EQ(s.distortion_model, "radtan");
  EXPECT_EQ(s.distortion_coefficients, (std::vector<double>{-0.1, 0.01, 0.001, -0.002}));
  EXPECT_NEAR(s.rate_hz, 5.0, 1e-9);
  ASSERT_EQ(d->Frames(4).size(), 5u);
  EXPECT_EQ(d->Frames(4)[2].stamp, Nanoseconds(1'400'000'000));
  // The JPEG decoded once and kept losslessly: the frame is the decoded JPEG.
  const cv::Mat frame = cv::imread(d->Frames(4)[2].image.string(), cv::IMREAD_UNCHANGED);
  const cv::Mat decoded = cv::imdecode(jpeg, cv::IMREAD_UNCHANGED);
  ASSERT_EQ(frame.size(), decoded.size());
  EXPECT_EQ(cv::norm(frame, decoded, cv::NORM_INF), 0.0);
  EXPECT_LT(cv::norm(frame, picture, cv::NORM_INF), 40.0);  // and near the picture
}

}  // namespace
}  // namespace corral
