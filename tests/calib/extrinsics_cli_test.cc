// Tests of `corral calibrate-extrinsics` on synthetic images of a floor
// checkerboard seen by a down-looking omnidirectional camera.
#include <cstdio>
#include <fstream>
#include <iterator>
#include <numbers>

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>
#include <opencv2/imgcodecs.hpp>

#include "../apps/command_test.h"
#include "corral/perception/camchain.h"
#include "corral/perception/mount.h"

namespace corral {
namespace {

namespace fs = std::filesystem;

constexpr double kSquare = 0.04;  // [m]
constexpr int kCols = 6, kRows = 9;

Camera Omni() {
  UnifiedCamera<double>::Params p;
  p << 1.0, 380, 381, 511.5, 383.5, 0, 0, 0, 0;
  return {UnifiedCamera<double>(p), 1024, 768};
}

// The floor seen through the mount: a checkerboard whose inner corner (0, 0)
// sits at (x, y) in the robot frame, turned by yaw, on a light floor; 3 x 3
// samples per pixel.
cv::Mat FloorBoard(const Camera& camera, const Eigen::Isometry3d& robot_from_camera, double x,
                   double y, double yaw) {
  cv::Mat img(camera.height, camera.width, CV_8UC1);
  const Eigen::Rotation2Dd to_board(-yaw);
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      double sum = 0;
      for (int k = 0; k < 9; ++k) {
        Eigen::Vector3d bearing;
        double value = 40;  // outside the model, or above the horizon
        if (camera.Unproject(Eigen::Vector2d(u + (k % 3 - 1) / 3.0, v + (k / 3 - 1) / 3.0),
                             &bearing)) {
          const Eigen::Vector3d d = robot_from_camera.linear() * bearing;
          const Eigen::Vector3d o = robot_from_camera.translation();
          if (d.z() < -1e-9) {
            const Eigen::Vector3d p = o - (o.z() / d.z()) * d;
            const Eigen::Vector2d q = to_board * (p.head<2>() - Eigen::Vector2d(x, y)) / kSquare;
            const int i = static_cast<int>(std::floor(q.x())),
                      j = static_cast<int>(std::floor(q.y()));
            const bool on_board = i >= -1 && i <= kCols - 1 && j >= -1 && j <= kRows - 1;
            value = on_board ? ((i + j) % 2 == 0 ? 20 : 235) : 235;
          }
        }
        sum += value;
      }
      img.at<uint8_t>(v, u) = static_cast<uint8_t>(std::lround(sum / 9));
    }
  }
  return img;
}

class ExtrinsicsCli : public testing::CommandTest {
 protected:
  void WriteInputs(double height, double yaw) {
    const Camera camera = Omni();
    const Eigen::Isometry3d mount = DownLookingMount(height, yaw);
    std::ofstream(root_ / "target.yaml")
        << "target_type: checkerboard\ntargetCols: " << kCols << "\ntargetRows: " << kRows
        << "\nrowSpacingMeters: " << kSquare << "\ncolSpacingMeters: " << kSquare << "\n";
    std::ofstream(root_ / "sensor.yaml")
        << "sensor_type: camera\nT_BS: {cols: 4, rows: 4, data: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, "
           "1, 0, 0, 0, 0, 1]}\nrate_hz: 10\nresolution: [1024, 768]\ncamera_model: omni\n"
           "intrinsics: [1.0, 380, 381, 511.5, 383.5]\ndistortion_model: radtan\n"
           "distortion_coefficients: [0, 0, 0, 0]\n";
    std::ofstream views(root_ / "views.yaml");
    views << "views:\n";
    for (int k = 0; k < 3; ++k) {
      const double a = 2 * std::numbers::pi * k / 3;
      const double x = 0.35 * std::cos(a), y = 0.35 * std::sin(a), turn = a + 0.4;
      const std::string name = "view" + std::to_string(k) + ".png";
      cv::imwrite((root_ / name).string(), FloorBoard(camera, mount, x, y, turn));
      views << "  - {image: " << name << ", target_pose: [" << x << ", " << y << ", " << turn
            << "]}\n";
    }
  }

  std::vector<std::string> Args() {
    return {
        "calibrate-extrinsics",           "--camera", (root_ / "sensor.yaml").string(), "--target",
        (root_ / "target.yaml").string(), "--views",  (root_ / "views.yaml").string(),  "--json"};
  }
};

TEST_F(ExtrinsicsCli, RecoversTheMountAndWritesItIntoSensorYaml) {
  WriteInputs(0.45, 0.3);
  ASSERT_EQ(Run(Args()), 0) << err_.str();
  double height = 0, yaw = 0;
  ASSERT_EQ(std::sscanf(out_.str().c_str(), "{\"height\":%lf,\"height_stddev\":%*f,\"yaw\":%lf",
                        &height, &yaw),
            2)
      << out_.str();
  EXPECT_NEAR(height, 0.45, 0.005) << err_.str();
  EXPECT_NEAR(yaw, 0.3, 0.01);
  // The rewritten sensor.yaml keeps its camera and holds the new T_BS.
  const YAML::Node sensor = YAML::LoadFile((root_ / "sensor.yaml").string());
  EXPECT_EQ(sensor["camera_model"].as<std::string>(), "omni");
  const YAML::Node data = sensor["T_BS"]["data"];
  ASSERT_EQ(data.size(), 16u);
  const Eigen::Matrix4d truth = DownLookingMount(0.45, 0.3).matrix();
  for (int i = 0; i < 16; ++i) EXPECT_NEAR(data[i].as<double>(), truth(i / 4, i % 4), 0.01) << i;
  std::string error;
  std::vector<NamedCamera> cameras;
  EXPECT_TRUE(LoadCamchain(root_ / "sensor.yaml", &cameras, &error)) << error;
}

std::string ReadAll(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// A rewrite replaces T_BS alone: the file's comments, other lines and
// permissions stay.
TEST_F(ExtrinsicsCli, KeepsTheSensorFilesCommentsAndMode) {
  WriteInputs(0.45, 0.3);
  const fs::path sensor = root_ / "sensor.yaml";
  const std::string original = ReadAll(sensor);
  std::ofstream(sensor, std::ios::trunc) << "# robot 3's camera, mounted 2026-12-01\n"
                                         << original << "# end of file\n";
  fs::permissions(sensor, fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read |
                              fs::perms::others_read);
  ASSERT_EQ(Run(Args()), 0) << err_.str();
  const std::string text = ReadAll(sensor);
  EXPECT_EQ(text.rfind("# robot 3's camera, mounted 2026-12-01\nsensor_type: camera\nT_BS:\n", 0),
            0u)
      << text;
  EXPECT_NE(text.find("\nrate_hz: 10\nresolution: [1024, 768]\ncamera_model: omni\n"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("\n# end of file\n"), std::string::npos) << text;
  EXPECT_EQ(fs::status(sensor).permissions() & fs::perms::all,
            fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read |
                fs::perms::others_read);
  const Eigen::Matrix4d truth = DownLookingMount(0.45, 0.3).matrix();
  const YAML::Node data = YAML::LoadFile(sensor.string())["T_BS"]["data"];
  ASSERT_EQ(data.size(), 16u);
  for (int i = 0; i < 16; ++i) EXPECT_NEAR(data[i].as<double>(), truth(i / 4, i % 4), 0.01) << i;
}

// A view of another size than sensor.yaml's is refused up front, a fit whose
// RMS says it failed is refused after: sensor.yaml is never rewritten.
TEST_F(ExtrinsicsCli, RefusesAWrongSizedViewAndAFailedFit) {
  WriteInputs(0.45, 0.3);
  const fs::path sensor = root_ / "sensor.yaml";
  const std::string original = ReadAll(sensor);
  const fs::path view = root_ / "view1.png";
  const cv::Mat full = cv::imread(view.string(), cv::IMREAD_GRAYSCALE);
  cv::imwrite(view.string(), full(cv::Rect(0, 0, 800, 600)).clone());
  EXPECT_EQ(Run(Args()), 2);
  EXPECT_NE(err_.str().find(view.string() + ": is 800x600, " + sensor.string() + " says 1024x768"),
            std::string::npos)
      << err_.str();
  EXPECT_EQ(ReadAll(sensor), original);

  // The right images with the target poses of other views: no mount fits.
  WriteInputs(0.45, 0.3);
  std::string views = ReadAll(root_ / "views.yaml");
  const auto swap = [&](const std::string& a, const std::string& b) {
    const size_t i = views.find(a);
    ASSERT_NE(i, std::string::npos);
    views.replace(i, a.size(), b);
  };
  swap("view0.png", "viewX.png");
  swap("view1.png", "view0.png");
  swap("viewX.png", "view1.png");
  std::ofstream(root_ / "views.yaml", std::ios::trunc) << views;
  EXPECT_EQ(Run(Args()), 1);
  EXPECT_NE(err_.str().find("the fit failed: RMS "), std::string::npos) << err_.str();
  EXPECT_NE(err_.str().find(sensor.string() + " not rewritten"), std::string::npos) << err_.str();
  EXPECT_EQ(ReadAll(sensor), original);
}

TEST_F(ExtrinsicsCli, RefusesBadViews) {
  WriteInputs(0.45, 0.0);
  std::ofstream(root_ / "views.yaml") << "views: []\n";
  EXPECT_EQ(Run(Args()), 2);
  EXPECT_NE(err_.str().find("views: missing or empty"), std::string::npos) << err_.str();
}

}  // namespace
}  // namespace corral
