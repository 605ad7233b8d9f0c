// `corral calibrate`: bad input gets a clear error and writes nothing; on
// the real catadioptric images it writes a loadable camchain, the report and
// the JSON line (docs/design.md, Formats).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "corral/apps/commands.h"
#include "corral/perception/camchain.h"
#include "shared_data.h"

namespace corral {
namespace {

namespace fs = std::filesystem;

const fs::path kImages = fs::path(CORRAL_DATA_DIR) / "omnidir-catadioptric-checkerboard" / "images";

class CalibrateCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("corral_calibrate_cli_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    std::ofstream(dir_ / "target.yaml") << "target_type: 'checkerboard'\ntargetCols: 6\n"
                                           "targetRows: 9\nrowSpacingMeters: 0.2\n"
                                           "colSpacingMeters: 0.2\n";
  }
  void TearDown() override { fs::remove_all(dir_); }

  int Run(std::vector<std::string> args) {
    args.insert(args.begin(), {"corral", "calibrate"});
    std::vector<const char*> argv;
    for (const auto& a : args) argv.push_back(a.c_str());
    out_.str("");
    err_.str("");
    return RunMain(static_cast<int>(argv.size()), argv.data(), out_, err_);
  }

  std::vector<std::string> Base(const std::string& model = "omni") {
    return {"--model",  model,
            "--target", (dir_ / "target.yaml").string(),
            "--out",    (dir_ / "camchain.yaml").string(),
            "--report", (dir_ / "report.png").string()};
  }

  bool NothingWritten() const {
    return !fs::exists(dir_ / "camchain.yaml") && !fs::exists(dir_ / "report.png");
  }

  bool HaveData() const { return fs::exists(kImages / "1.jpg"); }

  fs::path dir_;
  std::ostringstream out_, err_;
};

TEST_F(CalibrateCliTest, BadInputIsRefusedAndWritesNothing) {
  const fs::path blank = dir_ / "blank.png";
  cv::imwrite(blank.string(), cv::Mat(480, 640, CV_8UC1, cv::Scalar(128)));
  std::ofstream(dir_ / "not-an-image.jpg") << "hello";

  auto args = Base("kannala");
  args.push_back(blank.string());
  EXPECT_NE(Run(args), 0);
  EXPECT_NE(err_.str().find("--model: unknown model 'kannala' (omni, ds, kb or eucm)"),
            std::string::npos)
      << err_.str();
  EXPECT_TRUE(NothingWritten());

  args = Base();
  args.insert(args.end(), {"--distortion", "cubic", blank.string()});
  EXPECT_EQ(Run(args), kExitRefused);
  EXPECT_NE(err_.str().find("--distortion: unknown terms 'cubic'"), std::string::npos)
      << err_.str();
  EXPECT_TRUE(NothingWritten());

  args = Base();
  args.push_back((dir_ / "not-an-image.jpg").string());
  EXPECT_EQ(Run(args), kExitRefused);
  EXPECT_NE(err_.str().find("not-an-image.jpg: cannot read the image"), std::string::npos)
      << err_.str();
  EXPECT_TRUE(NothingWritten());

  args = Base();
  args.push_back(blank.string());
  args.push_back(blank.string());
  EXPECT_EQ(Run(args), kExitFailure);
  EXPECT_NE(err_.str().find("[2/2]"), std::string::npos) << err_.str();
  EXPECT_NE(err_.str().find("found in none of the 2 images"), std::string::npos) << err_.str();
  EXPECT_TRUE(NothingWritten());

  std::ofstream(dir_ / "target.yaml") << "target_type: circles\n";
  args = Base();
  args.push_back(blank.string());
  EXPECT_EQ(Run(args), kExitRefused);
  EXPECT_NE(err_.str().find("target_type: unsupported 'circles'"), std::string::npos) << err_.str();
  EXPECT_TRUE(NothingWritten());
}

TEST_F(CalibrateCliTest, AprilgridTargetsGoThroughTheTagDetector) {
  const fs::path blank = dir_ / "blank.png";
  cv::imwrite(blank.string(), cv::Mat(480, 640, CV_8UC1, cv::Scalar(128)));
  std::ofstream(dir_ / "target.yaml")
      << "target_type: aprilgrid\ntagCols: 6\ntagRows: 6\ntagSize: 0.088\ntagSpacing: 0.3\n";
  auto args = Base();
  args.push_back(blank.string());
  EXPECT_EQ(Run(args), kExitFailure);
  EXPECT_NE(err_.str().find("[1/1] " + blank.string() + ": target not found"), std::string::npos)
      << err_.str();
  EXPECT_TRUE(NothingWritten());
  std::ofstream(dir_ / "target.yaml") << "target_type: aprilgrid\ntagCols: 6\ntagRows: 6\n"
                                         "tagSize: 0.088\ntagSpacing: 0.3\ntagFamily: t99h1\n";
  EXPECT_EQ(Run(args), kExitRefused);
  EXPECT_NE(err_.str().find("tagFamily"), std::string::npos) << err_.str();
  EXPECT_TRUE(NothingWritten());
}

TEST_F(CalibrateCliTest, TooFewImagesWithTheTargetFail) {
  CORRAL_SKIP_WITHOUT_DATA(HaveData(), kImages);
  auto args = Base();
  for (const char* name : {"1.jpg", "2.jpg", "5.jpg"}) args.push_back((kImages / name).string());
  EXPECT_EQ(Run(args), kExitFailure);
  EXPECT_NE(err_.str().find("too few"), std::string::npos) << err_.str();
  EXPECT_TRUE(NothingWritten());
}

TEST_F(CalibrateCliTest, CalibratesTheCatadioptricImages) {
  CORRAL_SKIP_WITHOUT_DATA(HaveData(), kImages);
  // A robot's sensor.yaml that --sensor rewrites: its mount, rate and
  // comment stay, the model and calibration keys become the fit's.
  const std::string mount =
      "# robot 4's camera\nsensor_type: camera\nT_BS:\n  cols: 4\n  rows: 4\n"
      "  data: [1, 0, 0, 0, 0, -1, 0, 0, 0, 0, -1, 0.5, 0, 0, 0, 1]\nrate_hz: 10\n";
  const fs::path sensor = dir_ / "sensor.yaml";
  std::ofstream(sensor) << mount
                        << "resolution: [640, 480]\ncamera_model: omni\n"
                           "intrinsics: [1, 300, 300, 320, 240]\ncalibration_rms_px: 9\n";
  auto args = Base();
  args.push_back("--json");
  for (const char* name :
       {"1.jpg", "3.jpg", "5.jpg", "7.jpg", "11.jpg", "13.jpg", "15.jpg", "17.jpg"}) {
    args.push_back((kImages / name).string());
  }
  args.insert(args.end(), {"--sensor", sensor.string()});
  // Its size is not the images': refused, nothing written.
  ASSERT_EQ(Run(args), kExitRefused) << err_.str();
  EXPECT_NE(err_.str().find("resolution 640x480 differs from the images' 1280x960"),
            std::string::npos)
      << err_.str();
  EXPECT_TRUE(NothingWritten());
  std::ofstream(sensor) << mount
                        << "resolution: [1280, 960]\ncamera_model: omni\n"
                           "intrinsics: [1, 300, 300, 320, 240]\ncalibration_rms_px: 9\n";
  ASSERT_EQ(Run(args), kExitOk) << err_.str();
  const std::string json = out_.str();
  // One line on stdout, the keys (docs/design.md, Formats) in order.
  EXPECT_EQ(std::count(json.begin(), json.end(), '\n'), 1);
  size_t at = 0;
  for (const char* key :
       {"\"model\":\"omni\"", "\"rms_px\":", "\"images_used\":7",
        "\"images_rejected\":[{\"image\":\"5.jpg\",\"reason\":\"target not found\"}]",
        "\"intrinsics\":[", "\"distortion\":[", "\"stddev\":{\"intrinsics\":[",
        "\"distortion_terms\":\"k1 k2 p1 p2\"}"}) {
    const size_t found = json.find(key, at);
    ASSERT_NE(found, std::string::npos) << key << " in " << json;
    at = found;
  }
  EXPECT_NE(err_.str().find("[8/8]"), std::string::npos);
  std::vector<NamedCamera> cams;
  std::string error;
  ASSERT_TRUE(LoadCamchain(dir_ / "camchain.yaml", &cams, &error)) << error;
  ASSERT_EQ(cams.size(), 1u);
  EXPECT_EQ(cams[0].camera.width, 1280);
  const Eigen::VectorXd p = cams[0].camera.Params();
  EXPECT_NEAR(p[1] / (1 + p[0]), 198.8, 3.0);
  EXPECT_FALSE(cv::imread((dir_ / "report.png").string()).empty());
  // The camchain carries the fit's RMS and the parameters' covariance, whose
  // diagonal is the square of the reported standard deviations.
  const CameraCalibration& cal = cams[0].camera.calibration;
  EXPECT_GT(cal.rms_px, 0.2);
  EXPECT_LT(cal.rms_px, 0.6);
  ASSERT_EQ(cal.covariance.rows(), 9);
  EXPECT_NEAR(std::sqrt(cal.covariance(0, 0)), 0.007, 0.005);  // xi +- 0.007 (README)
  for (int i = 0; i < 9; ++i) EXPECT_GE(cal.covariance(i, i), 0.0) << i;
  // The sensor.yaml: the same camera, its mount and comment as they were.
  std::vector<NamedCamera> from_sensor;
  ASSERT_TRUE(LoadCamchain(sensor, &from_sensor, &error)) << error;
  EXPECT_EQ(from_sensor[0].camera.Params(), p);
  EXPECT_TRUE(from_sensor[0].camera.calibration == cal);
  std::ifstream in(sensor);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(text.rfind(mount, 0), 0u) << text;
  EXPECT_EQ(text.find("calibration_rms_px: 9"), std::string::npos) << text;
  EXPECT_EQ(text.find("intrinsics: [1, 300"), std::string::npos) << text;
}

// End to end on the 180-degree circular images of ocamcalib-urban-fisheye
// Fisheye2 with the double sphere model: the board (SOURCE.md: 8x6 inner
// corners, 117 mm squares) is found in 12 of the 16 images, and the axial
// focal length f / (1 + xi) matches SOURCE.md's cv::fisheye fit (209.25 px)
// within 1.5%, the principal point its (383.7, 240.3) within 3 px.
TEST_F(CalibrateCliTest, CalibratesTheFisheyeImagesWithDoubleSphere) {
  const fs::path images = fs::path(CORRAL_DATA_DIR) / "ocamcalib-urban-fisheye" / "images";
  CORRAL_SKIP_WITHOUT_DATA(fs::exists(images / "Fisheye2_1.jpg"), images);
  std::ofstream(dir_ / "target.yaml") << "target_type: 'checkerboard'\ntargetCols: 8\n"
                                         "targetRows: 6\nrowSpacingMeters: 0.117\n"
                                         "colSpacingMeters: 0.117\n";
  auto args = Base("ds");
  args.push_back("--json");
  for (int i = 1; i <= 16; ++i) {
    args.push_back((images / ("Fisheye2_" + std::to_string(i) + ".jpg")).string());
  }
  ASSERT_EQ(Run(args), kExitOk) << err_.str();
  const std::string json = out_.str();
  EXPECT_NE(json.find("\"model\":\"ds\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"images_used\":12"), std::string::npos) << json;
  std::vector<NamedCamera> cams;
  std::string error;
  ASSERT_TRUE(LoadCamchain(dir_ / "camchain.yaml", &cams, &error)) << error;
  ASSERT_EQ(cams.size(), 1u);
  EXPECT_EQ(cams[0].camera.width, 748);
  EXPECT_EQ(cams[0].camera.height, 480);
  const Eigen::VectorXd p = cams[0].camera.Params();  // xi, alpha, fu, fv, pu, pv
  EXPECT_NEAR(p[2] / (1 + p[0]), 209.25, 0.015 * 209.25);
  EXPECT_NEAR(p[4], 383.74, 3);
  EXPECT_NEAR(p[5], 240.25, 3);
}

// The same images with Kannala-Brandt (SOURCE.md's reference is itself a
// cv::fisheye fit, of the same model) and EUCM: both write a camchain that
// loads as that model (Kalibr's pinhole + equidistant for kb), with the
// axial focal length (fu for both) within 1.5% of 209.25 px and the
// principal point within 3 px of (383.7, 240.3), as for double sphere.
TEST_F(CalibrateCliTest, CalibratesTheFisheyeImagesWithKannalaBrandtAndEucm) {
  const fs::path images = fs::path(CORRAL_DATA_DIR) / "ocamcalib-urban-fisheye" / "images";
  CORRAL_SKIP_WITHOUT_DATA(fs::exists(images / "Fisheye2_1.jpg"), images);
  std::ofstream(dir_ / "target.yaml") << "target_type: 'checkerboard'\ntargetCols: 8\n"
                                         "targetRows: 6\nrowSpacingMeters: 0.117\n"
                                         "colSpacingMeters: 0.117\n";
  for (const std::string model : {"kb", "eucm"}) {
    SCOPED_TRACE(model);
    auto args = Base(model);
    args.push_back("--json");
    for (int i = 1; i <= 16; ++i) {
      args.push_back((images / ("Fisheye2_" + std::to_string(i) + ".jpg")).string());
    }
    ASSERT_EQ(Run(args), kExitOk) << err_.str();
    const std::string json = out_.str();
    std::cout << model << ": " << json;
    EXPECT_NE(json.find("\"model\":\"" + model + "\""), std::string::npos) << json;
    EXPECT_NE(json.find("\"images_used\":12"), std::string::npos) << json;
    std::ifstream in(dir_ / "camchain.yaml");
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::vector<NamedCamera> cams;
    std::string error;
    ASSERT_TRUE(LoadCamchain(dir_ / "camchain.yaml", &cams, &error)) << error;
    ASSERT_EQ(cams.size(), 1u);
    EXPECT_EQ(cams[0].camera.ModelName(), model);
    const Eigen::VectorXd p = cams[0].camera.Params();
    const int fu = model == "kb" ? 0 : 2;  // kb: fu fv pu pv k1..k4; eucm: alpha beta fu fv pu pv
    if (model == "kb") {
      EXPECT_NE(text.find("camera_model: pinhole\n"), std::string::npos) << text;
      EXPECT_NE(text.find("distortion_model: equidistant\n"), std::string::npos) << text;
    }
    // The JSON's intrinsics: 4 for kb (then k1..k4 as distortion), 6 for eucm.
    const size_t begin = json.find("\"intrinsics\":[");
    ASSERT_NE(begin, std::string::npos) << json;
    const std::string list = json.substr(begin, json.find(']', begin) - begin);
    EXPECT_EQ(std::count(list.begin(), list.end(), ','), model == "kb" ? 3 : 5) << json;
    EXPECT_NEAR(p[fu], 209.25, 0.015 * 209.25);
    EXPECT_NEAR(p[fu + 2], 383.74, 3);
    EXPECT_NEAR(p[fu + 3], 240.25, 3);
  }
}

}  // namespace
}  // namespace corral
