// Corral's MCAP files and CDR bytes against independent implementations
// from the npm registry (installed by the CTest fixture npm_ci into
// CORRAL_NPM_DIR): @mcap/core reads an export of the sample dataset and its
// writer makes a file that ImportMcap turns into a dataset;
// @foxglove/rosmsg2-serialization decodes our bytes of every message type
// and encodes samples our decoder reads back.
#include <sys/wait.h>

#include <cstdio>
#include <fstream>
#include <sstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "corral/datasets/mcap.h"
#include "corral/datasets/ros2_messages.h"

namespace corral {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

const fs::path kNpm = CORRAL_NPM_DIR;
const fs::path kSample = fs::path(CORRAL_SOURCE_DIR) / "datasets" / "sample";

class McapNpm : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(kNpm / "node_modules" / "@mcap" / "core")) {
      GTEST_FAIL() << kNpm << ": no node_modules; the fixture test npm_ci installs them";
    }
    dir_ = fs::temp_directory_path() /
           ("corral-mcap-npm-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Runs `node SCRIPT ARGS...` from the npm folder; its exit status, with
  // stdout in *out and stderr appended to it.
  int Node(const std::string& script, const std::vector<std::string>& args, std::string* out) {
    std::string command = "cd '" + kNpm.string() + "' && node " + script;
    for (const std::string& a : args) command += " '" + a + "'";
    command += " 2>&1";
    FILE* pipe = ::popen(command.c_str(), "r");
    if (!pipe) return -1;
    char buf[4096];
    out->clear();
    for (size_t n; (n = std::fread(buf, 1, sizeof(buf), pipe)) > 0;) out->append(buf, n);
    const int status = ::pclose(pipe);
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }

  static std::vector<uint8_t> Load(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  }

  fs::path dir_;
};

TEST_F(McapNpm, McapCoreReadsAnExportOfTheSample) {
  const fs::path file = dir_ / "sample.mcap";
  McapExportOptions options;
  options.chunk_size = 256 * 1024;  // several chunks, for the seek
  McapTransferSummary summary;
  std::string error;
  ASSERT_TRUE(ExportMcap(kSample, file, options, &summary, &error)) << error;
  EXPECT_EQ(summary.frames, 300u);
  std::string out;
  ASSERT_EQ(Node("mcap_check.mjs", {file.string(), kSample.string()}, &out), 0) << out;
  EXPECT_THAT(out, HasSubstr("\"images\":300,\"camera_infos\":300"));
}

TEST_F(McapNpm, ImportsWhatMcapCoreWrites) {
  const fs::path file = dir_ / "user.mcap";
  const std::vector<fs::path> pngs = {kSample / "robot1/mav0/cam0/data/0.png",
                                      kSample / "robot1/mav0/cam0/data/100000000.png",
                                      kSample / "robot1/mav0/cam0/data/200000000.png"};
  const int width = 20, height = 12, frames = 4;
  std::string out;
  std::vector<std::string> args = {file.string(), std::to_string(width), std::to_string(height),
                                   std::to_string(frames)};
  for (const fs::path& p : pngs) args.push_back(p.string());
  ASSERT_EQ(Node("mcap_write.mjs", args, &out), 0) << out;

  McapImportOptions options;
  options.team_yaml =
      R"(object: {polygon: [[0.3, 0], [-0.15, 0.26], [-0.15, -0.26]], pose: [0, 0, 0]}
robots:
  - {id: 1, pose: [0.5, 0], footprint: point}
  - {id: 2, pose: [0, 0.5], footprint: point}
  - {id: 3, pose: [-0.5, 0], footprint: point}
  - {id: 4, pose: [0, -0.5], footprint: point}
)";
  CameraSensor small;
  small.camera_model = "pinhole";
  small.intrinsics = {20, 20, 10, 6};
  small.width = width;
  small.height = height;
  small.rate_hz = 10;
  small.T_BS = {1, 0, 0, 0, 0, -1, 0, 0, 0, 0, -1, 0.45, 0, 0, 0, 1};  // down-looking, 0.45 m up
  options.camera = small;
  CameraSensor big = small;
  big.width = 640;
  big.height = 480;
  options.cameras[4] = big;
  const fs::path dataset = dir_ / "imported";
  McapTransferSummary summary;
  std::string error;
  ASSERT_TRUE(ImportMcap(file, dataset, options, &summary, &error)) << error;
  EXPECT_EQ(summary.frames, 3u * frames + pngs.size());
  EXPECT_TRUE(CheckDataset(dataset).empty());

  std::vector<DatasetProblem> problems;
  const auto d = Dataset::Open(dataset, &problems);
  ASSERT_TRUE(d);
  EXPECT_EQ(d->Robots(), (std::vector<int>{1, 2, 3, 4}));
  // The writer's pixel formula, channels in the encoding's order (mono8,
  // rgb8 or bgr8); the dataset's PNGs hold grey or BGR.
  auto value = [](int x, int y, int k, int c, int r) {
    return (3 * x + 5 * y + 7 * k + 11 * c + 13 * r) % 256;
  };
  for (int r : {1, 2, 3}) {
    ASSERT_EQ(d->Frames(r).size(), static_cast<size_t>(frames));
    for (int k = 0; k < frames; ++k) {
      const CameraFrame& f = d->Frames(r)[k];
      EXPECT_EQ(f.stamp, Nanoseconds(k * 100'000'000LL + r * 1'000'000LL));
      const cv::Mat image = cv::imread(f.image.string(), cv::IMREAD_UNCHANGED);
      ASSERT_EQ(image.cols, width);
      ASSERT_EQ(image.rows, height);
      ASSERT_EQ(image.channels(), r == 2 ? 1 : 3);
      int wrong = 0;
      for (int y = 0; y < height; ++y) {
        for (int x = 0; x < width; ++x) {
          if (r == 2) {
            wrong += image.at<uint8_t>(y, x) != value(x, y, k, 0, r);
            continue;
          }
          const cv::Vec3b bgr = image.at<cv::Vec3b>(y, x);
          for (int c = 0; c < 3; ++c) {
            // rgb8: the message's channel c is red for 0; the PNG's index 2 - c.
            const int stored = r == 1 ? bgr[2 - c] : bgr[c];
            wrong += stored != value(x, y, k, c, r);
          }
        }
      }
      EXPECT_EQ(wrong, 0) << "robot " << r << " frame " << k;
    }
  }
  ASSERT_EQ(d->Frames(4).size(), pngs.size());
  for (size_t k = 0; k < pngs.size(); ++k) {
    EXPECT_EQ(Load(d->Frames(4)[k].image), Load(pngs[k])) << "frame " << k;
  }
  ASSERT_EQ(d->GroundTruth().size(), static_cast<size_t>(frames));
  for (int k = 0; k < frames; ++k) {
    const GroundTruthSample& g = d->GroundTruth()[k];
    EXPECT_EQ(g.entity, "object");
    EXPECT_NEAR(g.pose.t.x(), 0.01 * k, 1e-12);
    EXPECT_NEAR(g.pose.t.y(), -0.02 * k, 1e-12);
    EXPECT_NEAR(g.pose.theta, 0.1 * k, 1e-12);
  }
}

// Writes DIR/NAME.msg, .json and .cdr for cdr_check.mjs.
void WriteCase(const fs::path& dir, const std::string& name, const std::string& definition,
               const std::string& json, const std::vector<uint8_t>& cdr) {
  std::ofstream(dir / (name + ".msg")) << definition;
  std::ofstream(dir / (name + ".json")) << json;
  std::ofstream(dir / (name + ".cdr"), std::ios::binary)
      .write(reinterpret_cast<const char*>(cdr.data()), static_cast<std::streamsize>(cdr.size()));
}

std::string Json(const ros2::Header& h) {
  return "{\"stamp\":{\"sec\":" + std::to_string(h.stamp.sec) +
         ",\"nanosec\":" + std::to_string(h.stamp.nanosec) + "},\"frame_id\":\"" + h.frame_id +
         "\"}";
}
template <typename T>
std::string Json(const T& values) {
  std::string s = "[";
  for (const auto& v : values) {
    char buf[32];
    std::snprintf(buf, sizeof(buf), "%.17g", static_cast<double>(v));
    if (s.size() > 1) s += ',';
    s += buf;
  }
  return s + "]";
}

TEST_F(McapNpm, FoxgloveCdrAgreesOnEveryType) {
  const ros2::Header h{{1'766'000'000, 123'456'789}, "robot3/cam0"};
  ros2::CompressedImage c{h, "png", {0x89, 'P', 'N', 'G', 0, 255, 7}};
  ros2::Image i{h, 2, 3, "rgb8", 0, 9, std::vector<uint8_t>(18)};
  for (size_t k = 0; k < i.data.size(); ++k) i.data[k] = static_cast<uint8_t>(k * 14);
  ros2::CameraInfo ci;
  ci.header = h;
  ci.height = 480;
  ci.width = 640;
  ci.distortion_model = "plumb_bob";
  ci.d = {-0.25, 0.0625, 1e-3, -2e-4, 0};
  ci.k = {230.4, 0, 319.5, 0, 230.5, 239.5, 0, 0, 1};
  ci.r = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  ci.p = {230.4, 0, 319.5, 0, 0, 230.5, 239.5, 0, 0, 0, 1, 0};
  ci.binning_x = 1;
  ci.binning_y = 2;
  ci.roi = {3, 4, 5, 6, true};
  ros2::PoseStamped p{
      {h.stamp, "world"}, {0.62, -0.125, 0}, {0, 0, 0.479425538604203, 0.8775825618903728}};

  WriteCase(dir_, "CompressedImage", ros2::Definition(c),
            "{\"header\":" + Json(c.header) + ",\"format\":\"png\",\"data\":" + Json(c.data) + "}",
            ros2::Encode(c));
  WriteCase(dir_, "Image", ros2::Definition(i),
            "{\"header\":" + Json(i.header) +
                ",\"height\":2,\"width\":3,\"encoding\":\"rgb8\",\"is_bigendian\":0,\"step\":9,"
                "\"data\":" +
                Json(i.data) + "}",
            ros2::Encode(i));
  WriteCase(
      dir_, "CameraInfo", ros2::Definition(ci),
      "{\"header\":" + Json(ci.header) +
          ",\"height\":480,\"width\":640,\"distortion_model\":\"plumb_bob\",\"d\":" + Json(ci.d) +
          ",\"k\":" + Json(ci.k) + ",\"r\":" + Json(ci.r) + ",\"p\":" + Json(ci.p) +
          ",\"binning_x\":1,\"binning_y\":2,\"roi\":{\"x_offset\":3,\"y_offset\":4,"
          "\"height\":5,\"width\":6,\"do_rectify\":true}}",
      ros2::Encode(ci));
  WriteCase(dir_, "PoseStamped", ros2::Definition(p),
            "{\"header\":" + Json(p.header) +
                ",\"pose\":{\"position\":{\"x\":0.62,\"y\":-0.125,"
                "\"z\":0},\"orientation\":{\"x\":0,\"y\":0,\"z\":0.479425538604203,"
                "\"w\":0.8775825618903728}}}",
            ros2::Encode(p));
  std::string out;
  ASSERT_EQ(Node("cdr_check.mjs",
                 {dir_.string(), "CompressedImage", "Image", "CameraInfo", "PoseStamped"}, &out),
            0)
      << out;

  // Their encodings: the same bytes, and our decoder reads them back.
  std::string error;
  const auto theirs = [&](const std::string& name) { return Load(dir_ / (name + ".theirs.cdr")); };
  EXPECT_EQ(theirs("CompressedImage"), ros2::Encode(c));
  EXPECT_EQ(theirs("Image"), ros2::Encode(i));
  EXPECT_EQ(theirs("CameraInfo"), ros2::Encode(ci));
  EXPECT_EQ(theirs("PoseStamped"), ros2::Encode(p));
  ros2::CompressedImage c2;
  ASSERT_TRUE(ros2::Decode(theirs("CompressedImage"), &c2, &error)) << error;
  EXPECT_EQ(c2.data, c.data);
  EXPECT_EQ(c2.header.frame_id, h.frame_id);
  EXPECT_EQ(c2.header.stamp.nanosec, h.stamp.nanosec);
  ros2::Image i2;
  ASSERT_TRUE(ros2::Decode(theirs("Image"), &i2, &error)) << error;
  EXPECT_EQ(i2.data, i.data);
  EXPECT_EQ(i2.step, 9u);
  ros2::CameraInfo ci2;
  ASSERT_TRUE(ros2::Decode(theirs("CameraInfo"), &ci2, &error)) << error;
  EXPECT_EQ(ci2.d, ci.d);
  EXPECT_EQ(ci2.p, ci.p);
  EXPECT_TRUE(ci2.roi.do_rectify);
  EXPECT_EQ(ci2.roi.width, 6u);
  ros2::PoseStamped p2;
  ASSERT_TRUE(ros2::Decode(theirs("PoseStamped"), &p2, &error)) << error;
  EXPECT_EQ(p2.position, p.position);
  EXPECT_EQ(p2.orientation, p.orientation);
}

}  // namespace
}  // namespace corral
