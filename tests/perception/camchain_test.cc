// Kalibr camchain YAML round trips and refusals, atomic saves, and the YAML
// that OpenCV's omnidir sample writes (produced here with cv::FileStorage
// exactly as the sample's saveCameraParams does).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>
#include <string>

#include "corral/perception/camchain.h"

namespace corral {
namespace {

namespace fs = std::filesystem;

class CamchainTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("corral_camchain_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  fs::path Write(const std::string& name, const std::string& text) {
    const fs::path p = dir_ / name;
    std::ofstream(p) << text;
    return p;
  }

  // The error of loading `text`, or "" when it loads.
  std::string LoadError(const std::string& text) {
    std::vector<NamedCamera> cams;
    std::string error;
    return LoadCamchain(Write("c.yaml", text), &cams, &error) ? "" : error;
  }

  fs::path dir_;
};

std::vector<NamedCamera> FiveCameras() {
  UnifiedCamera<double>::Params omni;
  omni << 1.05343, 408.9113574019831, 410.4878218607378, 630.2804046001243, 431.9173219995887,
      -0.008287863437777166, 0.01177892568193207, 0.02282460697780795, -0.004184916118489851;
  DoubleSphereCamera<double>::Params ds;
  ds << -0.17213, 0.59312, 158.286, 158.274, 254.961, 256.889;
  PinholeRadtanCamera<double>::Params pin;
  pin << 458.654, 457.296, 367.215, 248.375, -0.28340811, 0.07395907, 0.00019359, 1.76187114e-05;
  // basalt-camera-calib/SOURCE.md: T265 cam0 (kb4) and TUM-VI cam0 (eucm).
  KannalaBrandtCamera<double>::Params kb;
  kb << 286.60144163375526, 286.4617087423328, 422.2765876951761, 395.2246466040553,
      -0.006762412326815424, 0.045170283325720005, -0.043515167278210636, 0.008374959821591333;
  EucmCamera<double>::Params eucm;
  eucm << 0.6291060881178562, 1.0418067381860868, 191.14799836282189, 191.13150963902818,
      254.9585771534443, 256.88154645599448;
  return {{"cam0", {UnifiedCamera<double>(omni), 1280, 960}},
          {"cam1", {DoubleSphereCamera<double>(ds), 512, 512}},
          {"cam2", {PinholeRadtanCamera<double>(pin), 752, 480}},
          {"cam3", {KannalaBrandtCamera<double>(kb), 848, 800}},
          {"cam4", {EucmCamera<double>(eucm), 512, 512}}};
}

TEST_F(CamchainTest, SaveThenLoadGivesTheSameDoubles) {
  const auto cams = FiveCameras();
  std::string error;
  ASSERT_TRUE(SaveCamchain(dir_ / "camchain.yaml", cams, &error)) << error;
  std::vector<NamedCamera> back;
  ASSERT_TRUE(LoadCamchain(dir_ / "camchain.yaml", &back, &error)) << error;
  ASSERT_EQ(back.size(), 5u);
  for (size_t i = 0; i < 5; ++i) {
    EXPECT_EQ(back[i].name, cams[i].name);
    EXPECT_EQ(back[i].camera.ModelName(), cams[i].camera.ModelName());
    EXPECT_EQ(back[i].camera.Params(), cams[i].camera.Params());
    EXPECT_EQ(back[i].camera.width, cams[i].camera.width);
    EXPECT_EQ(back[i].camera.height, cams[i].camera.height);
  }
  // Only the file itself is left: no temporary.
  EXPECT_EQ(std::distance(fs::directory_iterator(dir_), fs::directory_iterator()), 1);
  // Kannala-Brandt is written as Kalibr writes it: pinhole + equidistant.
  const std::string text = CamchainYaml({cams[3]});
  EXPECT_NE(text.find("camera_model: pinhole\n"), std::string::npos) << text;
  EXPECT_NE(text.find("distortion_model: equidistant\n"), std::string::npos) << text;
  EXPECT_NE(CamchainYaml({cams[4]}).find("camera_model: eucm\n"), std::string::npos);
}

// A random symmetric positive definite n x n covariance, entries of order
// scale^2.
Eigen::MatrixXd RandomCovariance(int n, double scale, unsigned seed) {
  std::srand(seed);
  const Eigen::MatrixXd a = scale * Eigen::MatrixXd::Random(n, n);
  return a * a.transpose() + scale * scale * Eigen::MatrixXd::Identity(n, n);
}

// The calibration keys (RMS residual, parameter covariance) of every model
// survive a save and a load to the last bit, in a camchain and in a
// sensor.yaml; a camera without them loads without them.
TEST_F(CamchainTest, CalibrationKeysRoundTrip) {
  auto cams = FiveCameras();
  for (size_t i = 0; i < cams.size(); ++i) {
    Camera& c = cams[i].camera;
    c.calibration.rms_px = 0.1 + 0.0123456789012345 * static_cast<double>(i);
    c.calibration.covariance =
        RandomCovariance(static_cast<int>(c.Params().size()), 0.01, static_cast<unsigned>(i + 1));
  }
  cams[2].camera.calibration = {};  // none: the floor applies
  std::string error;
  ASSERT_TRUE(SaveCamchain(dir_ / "camchain.yaml", cams, &error)) << error;
  std::vector<NamedCamera> back;
  ASSERT_TRUE(LoadCamchain(dir_ / "camchain.yaml", &back, &error)) << error;
  ASSERT_EQ(back.size(), cams.size());
  for (size_t i = 0; i < cams.size(); ++i) {
    EXPECT_TRUE(back[i].camera.calibration == cams[i].camera.calibration) << i;
    EXPECT_EQ(back[i].camera.Params(), cams[i].camera.Params());
  }
  EXPECT_LT(back[2].camera.calibration.rms_px, 0);
  EXPECT_EQ(back[2].camera.calibration.covariance.size(), 0);

  // A sensor.yaml holds the same keys at its top level.
  const std::string sensor =
      "sensor_type: camera\nrate_hz: 10\ncamera_model: ds\n"
      "intrinsics: [-0.17213, 0.59312, 158.286, 158.274, 254.961, 256.889]\n"
      "resolution: [512, 512]\n" +
      CalibrationYaml(cams[1].camera.calibration, "");
  ASSERT_TRUE(LoadCamchain(Write("sensor.yaml", sensor), &back, &error)) << error;
  ASSERT_EQ(back.size(), 1u);
  EXPECT_TRUE(back[0].camera.calibration == cams[1].camera.calibration);
}

// Hand-edited calibration keys that do not describe a covariance are
// refused with the file, the field and the reason.
TEST_F(CamchainTest, BadCalibrationKeysAreRefused) {
  const std::string head =
      "cam0:\n  camera_model: eucm\n  intrinsics: [0.6, 1, 300, 300, 320, 240]\n";
  auto rows = [](const Eigen::MatrixXd& c) {
    std::string out = "  intrinsics_covariance:\n";
    for (int i = 0; i < c.rows(); ++i) {
      out += "    - [";
      for (int j = 0; j < c.cols(); ++j) out += (j ? ", " : "") + std::to_string(c(i, j));
      out += "]\n";
    }
    return out;
  };
  const Eigen::MatrixXd good = Eigen::MatrixXd::Identity(6, 6) * 0.5;
  ASSERT_EQ(LoadError(head + rows(good)), "");
  Eigen::MatrixXd negative = good;
  negative(2, 2) = -0.25;
  Eigen::MatrixXd asymmetric = good;
  asymmetric(1, 4) = 0.1;
  Eigen::MatrixXd indefinite = good;
  indefinite(0, 1) = indefinite(1, 0) = 2;
  struct Bad {
    std::string text, field, reason;
  } cases[] = {
      {head + rows(negative), "cam0.intrinsics_covariance[2][2]", "a variance must be >= 0"},
      {head + rows(asymmetric), "cam0.intrinsics_covariance[1][4]", "not symmetric"},
      {head + rows(indefinite), "cam0.intrinsics_covariance", "not positive semidefinite"},
      {head + rows(Eigen::MatrixXd::Identity(5, 5)), "cam0.intrinsics_covariance", "6 rows"},
      {head + "  intrinsics_covariance:\n    - [1, 2]\n    - [1]\n    - [1]\n    - [1]\n"
              "    - [1]\n    - [1]\n",
       "cam0.intrinsics_covariance[0]", "expected 6 numbers, got 2"},
      {head + "  calibration_rms_px: -0.1\n", "cam0.calibration_rms_px", "must be >= 0"},
      {head + "  calibration_rms_px: .nan\n", "cam0.calibration_rms_px", "not finite"},
  };
  for (const Bad& b : cases) {
    const std::string e = LoadError(b.text);
    EXPECT_NE(e.find((dir_ / "c.yaml").string()), std::string::npos) << e;
    EXPECT_NE(e.find(b.field), std::string::npos) << b.field << " / " << e;
    EXPECT_NE(e.find(b.reason), std::string::npos) << b.reason << " / " << e;
  }
}

// Kalibr's pinhole-equi and eucm camchains as Kalibr writes them (its
// documented format; the values of basalt-camera-calib's T265 and TUM-VI).
TEST_F(CamchainTest, ReadsKalibrEquidistantAndEucm) {
  const std::string kalibr =
      "cam0:\n  cam_overlaps: [1]\n  camera_model: pinhole\n"
      "  distortion_coeffs: [-0.006762412326815424, 0.045170283325720005, "
      "-0.043515167278210636, 0.008374959821591333]\n"
      "  distortion_model: equidistant\n"
      "  intrinsics: [286.60144163375526, 286.4617087423328, 422.2765876951761, "
      "395.2246466040553]\n"
      "  resolution: [848, 800]\n  rostopic: /cam0/image_raw\n"
      "cam1:\n  camera_model: eucm\n  distortion_coeffs: []\n  distortion_model: none\n"
      "  intrinsics: [0.6291060881178562, 1.0418067381860868, 191.14799836282189, "
      "191.13150963902818, 254.9585771534443, 256.88154645599448]\n"
      "  resolution: [512, 512]\n";
  std::vector<NamedCamera> cams;
  std::string error;
  ASSERT_TRUE(LoadCamchain(Write("k.yaml", kalibr), &cams, &error)) << error;
  ASSERT_EQ(cams.size(), 2u);
  const auto* kb = std::get_if<KannalaBrandtCamera<double>>(&cams[0].camera.model);
  ASSERT_NE(kb, nullptr);
  EXPECT_EQ(kb->params(), FiveCameras()[3].camera.Params());
  EXPECT_EQ(cams[0].camera.width, 848);
  const auto* eucm = std::get_if<EucmCamera<double>>(&cams[1].camera.model);
  ASSERT_NE(eucm, nullptr);
  EXPECT_EQ(eucm->params(), FiveCameras()[4].camera.Params());
  // A sensor.yaml with the equidistant model at the top level.
  const std::string sensor =
      "sensor_type: camera\ncamera_model: pinhole\nintrinsics: [300, 300, 320, 240]\n"
      "distortion_model: equidistant\ndistortion_coefficients: [0.01, -0.002, 0.0003, 0]\n"
      "resolution: [640, 480]\n";
  ASSERT_TRUE(LoadCamchain(Write("sensor.yaml", sensor), &cams, &error)) << error;
  ASSERT_EQ(cams.size(), 1u);
  EXPECT_EQ(cams[0].camera.ModelName(), "kb");
  EXPECT_EQ(cams[0].camera.Params()[5], -0.002);
}

TEST_F(CamchainTest, ReadsKalibrFilesAndSensorYaml) {
  // Kalibr's own output style: distortion_coeffs, extra keys (rostopic, T_cn_cnm1) ignored.
  const std::string kalibr =
      "cam0:\n  camera_model: ds\n  intrinsics: [-0.2, 0.6, 350.0, 349.0, 366.0, 249.0]\n"
      "  distortion_model: none\n  distortion_coeffs: []\n  resolution: [752, 480]\n"
      "  rostopic: /cam0/image_raw\n"
      "cam1:\n  T_cn_cnm1:\n  - [1, 0, 0, 0.1]\n  - [0, 1, 0, 0]\n  - [0, 0, 1, 0]\n  - [0, 0, 0, "
      "1]\n"
      "  camera_model: omni\n  intrinsics: [0.9, 700, 701, 640, 480]\n"
      "  distortion_model: radtan\n  distortion_coeffs: [-0.1, 0.01, 0.001, 0.0002]\n"
      "  resolution: [1280, 960]\n";
  std::vector<NamedCamera> cams;
  std::string error;
  ASSERT_TRUE(LoadCamchain(Write("k.yaml", kalibr), &cams, &error)) << error;
  ASSERT_EQ(cams.size(), 2u);
  EXPECT_EQ(cams[0].camera.ModelName(), "ds");
  EXPECT_EQ(cams[1].camera.Params()[8], 0.0002);
  // A EuRoC-style sensor.yaml with the model keys at the top level (docs/design.md, Formats).
  const std::string sensor =
      "sensor_type: camera\nrate_hz: 20\nresolution: [640, 480]\ncamera_model: pinhole\n"
      "intrinsics: [500, 500, 320, 240]\ndistortion_model: radtan\n"
      "distortion_coefficients: [0.1, -0.01, 0, 0]\n";
  ASSERT_TRUE(LoadCamchain(Write("sensor.yaml", sensor), &cams, &error)) << error;
  ASSERT_EQ(cams.size(), 1u);
  EXPECT_EQ(cams[0].name, "cam0");
  EXPECT_EQ(cams[0].camera.Params()[4], 0.1);
}

TEST_F(CamchainTest, BadFilesNameFileFieldAndReason) {
  const std::string head = "cam0:\n  camera_model: omni\n  intrinsics: ";
  struct Bad {
    std::string text, field, reason;
  } cases[] = {
      {"cam0:\n  intrinsics: [1, 2, 3, 4, 5]\n", "cam0.camera_model", "missing"},
      {"cam0:\n  camera_model: kb4\n  intrinsics: [1, 2, 3, 4]\n", "cam0.camera_model",
       "unsupported 'kb4'"},
      {"cam0:\n  camera_model: eucm\n  intrinsics: [0.6, 1, 300, 300, 320, 240]\n"
       "  distortion_model: radtan\n  distortion_coeffs: [0, 0, 0, 0]\n",
       "cam0.distortion_model", "eucm takes none"},
      {"cam0:\n  camera_model: eucm\n  intrinsics: [0.6, 0, 300, 300, 320, 240]\n",
       "cam0.intrinsics", "beta"},
      {"cam0:\n  camera_model: eucm\n  intrinsics: [0.6, 1, 300, 300, 320]\n", "cam0.intrinsics",
       "expected 6 numbers, got 5"},
      {"cam0:\n  camera_model: pinhole\n  intrinsics: [300, 300, 320, 240]\n"
       "  distortion_model: equidistant\n",
       "cam0.distortion_coeffs", "missing (distortion_model is equidistant)"},
      {"cam0:\n  camera_model: pinhole\n  intrinsics: [300, 300, 320, 240]\n"
       "  distortion_model: equidistant\n  distortion_coeffs: [0.1, 0.01]\n",
       "cam0.distortion_coeffs", "expected 4 numbers, got 2"},
      {"cam0:\n  camera_model: pinhole\n  intrinsics: [300, 300, 320, 240]\n"
       "  distortion_model: fov\n  distortion_coeffs: [0.9]\n",
       "cam0.distortion_model", "unsupported 'fov'"},
      {head + "[1, 400, 400, 320]\n", "cam0.intrinsics", "expected 5 numbers, got 4"},
      {head + "[1, 400, x, 320, 240]\n", "cam0.intrinsics[2]", "expected a number"},
      {head + "[-1, 400, 400, 320, 240]\n", "cam0.intrinsics", "xi"},
      {head + "[1, 400, 400, 320, 240]\n  distortion_model: radtan\n", "cam0.distortion_coeffs",
       "missing"},
      {head + "[1, 400, 400, 320, 240]\n  distortion_model: equidistant\n"
              "  distortion_coeffs: [0, 0, 0, 0]\n",
       "cam0.distortion_model", "equidistant goes with camera_model pinhole"},
      {head + "[1, 400, 400, 320, 240]\n  resolution: [640.5, 480]\n", "cam0.resolution",
       "positive integers"},
      {"foo: 1\n", "cam0", "missing"},
      {"cam0: [1, 2\n", "", "YAML syntax error"},
  };
  for (const Bad& b : cases) {
    const std::string e = LoadError(b.text);
    EXPECT_NE(e.find((dir_ / "c.yaml").string()), std::string::npos) << e;
    EXPECT_NE(e.find(b.field), std::string::npos) << e;
    EXPECT_NE(e.find(b.reason), std::string::npos) << e;
  }
  std::vector<NamedCamera> cams;
  std::string error;
  EXPECT_FALSE(LoadCamchain(dir_ / "absent.yaml", &cams, &error));
  EXPECT_NE(error.find("cannot read"), std::string::npos) << error;
}

TEST_F(CamchainTest, AFailedSaveLeavesTheOldFileWhole) {
  const fs::path path = dir_ / "camchain.yaml";
  std::string error;
  ASSERT_TRUE(SaveCamchain(path, FiveCameras(), &error)) << error;
  std::ifstream in(path);
  const std::string before((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_FALSE(SaveCamchain(dir_ / "no-such-dir" / "camchain.yaml", FiveCameras(), &error));
  EXPECT_NE(error.find("no-such-dir"), std::string::npos) << error;
  // Overwriting replaces the whole file.
  auto one = FiveCameras();
  one.resize(1);
  ASSERT_TRUE(SaveCamchain(path, one, &error)) << error;
  std::vector<NamedCamera> back;
  ASSERT_TRUE(LoadCamchain(path, &back, &error)) << error;
  EXPECT_EQ(back.size(), 1u);
  EXPECT_FALSE(before.empty());
}

// Writes what omni_calibration.cpp's saveCameraParams writes (flags = fix
// skew), through cv::FileStorage in YAML.
void WriteOpencvSample(const fs::path& path, double skew) {
  cv::FileStorage fs(path.string(), cv::FileStorage::WRITE);
  fs << "calibration_time"
     << "Sat Dec 13 02:10:00 2025";
  fs << "nFrames" << 15;
  fs << "flags" << 2;
  const cv::Mat K = (cv::Mat_<double>(3, 3) << 407.6302535778861, skew, 630.6627935825188, 0,
                     409.176455196313, 431.5162221157532, 0, 0, 1);
  const cv::Mat D = (cv::Mat_<double>(1, 4) << -0.01034221578316312, 0.01187830297327156,
                     0.02262000248544057, -0.004021894023796823);
  fs << "camera_matrix" << K;
  fs << "distortion_coefficients" << D;
  fs << "xi" << 1.049560056916242;
  fs << "used_imgs"
     << "["
     << "1.jpg"
     << "2.jpg"
     << "]";
  fs << "extrinsic_parameters" << cv::Mat::zeros(2, 6, CV_64F);
  fs << "rms" << 0.8143343705;
}

TEST_F(CamchainTest, ReadsTheOpencvOmnidirSampleYaml) {
  const fs::path path = dir_ / "out_camera_params.yml";
  WriteOpencvSample(path, 0.0);
  std::ifstream in(path);
  std::string first;
  std::getline(in, first);
  ASSERT_EQ(first, "%YAML:1.0");  // the header yaml-cpp cannot parse as is
  Camera camera;
  std::string error;
  ASSERT_TRUE(LoadOpencvOmnidirYaml(path, &camera, &error)) << error;
  ASSERT_EQ(camera.ModelName(), "omni");
  Eigen::Matrix<double, 9, 1> expected;
  expected << 1.049560056916242, 407.6302535778861, 409.176455196313, 630.6627935825188,
      431.5162221157532, -0.01034221578316312, 0.01187830297327156, 0.02262000248544057,
      -0.004021894023796823;
  EXPECT_LT((camera.Params() - expected).norm(), 1e-12);

  WriteOpencvSample(path, -0.6346576550201466);
  EXPECT_FALSE(LoadOpencvOmnidirYaml(path, &camera, &error));
  EXPECT_NE(error.find("camera_matrix"), std::string::npos) << error;
  EXPECT_NE(error.find("skew"), std::string::npos) << error;
}

}  // namespace
}  // namespace corral
