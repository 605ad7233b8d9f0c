// Honest bounds through a lens the calibrated model only approximates, on
// our own renderer: `corral render` draws the sample's scenario through its
// unified (xi = 1, stereographic) camera; a Kannala-Brandt model is
// calibrated from board views of that lens that cover only the image's
// inner part (a board held under a down-looking camera), as a real
// calibration leaves the edge where the robots are seen; `corral replay`
// runs with that sensor.yaml twice: with the calibration keys (RMS and the
// intrinsics' covariance in every bearing covariance) and with
// calibration_rms_px: 0 and no covariance (the detector's noise alone).
#include <yaml-cpp/yaml.h>

#include <cstdio>
#include <fstream>
#include <map>
#include <numbers>
#include <random>
#include <sstream>

#include <gtest/gtest.h>

#include "command_test.h"
#include "corral/calib/calibrate.h"
#include "corral/calib/target.h"
#include "corral/perception/camchain.h"
#include "corral/sim/renderer.h"

namespace corral {
namespace {

namespace fs = std::filesystem;

const fs::path kScenario = fs::path(CORRAL_SOURCE_DIR) / "datasets" / "sample" / "scenario.yaml";

// Views of a 6 x 9 checkerboard (4 cm) at 0.25-0.6 m whose centres lie
// within max_polar [rad] of the optical axis and whose corners all project,
// with Gaussian corner noise sigma [pixel].
std::vector<TargetView> CentralViews(const Camera& camera, int count, double max_polar,
                                     double sigma, uint32_t seed) {
  CalibrationTarget board;
  board.cols = 6;
  board.rows = 9;
  board.col_spacing = board.row_spacing = 0.04;
  const std::vector<Eigen::Vector3d> points = board.Points();
  const Eigen::Vector3d board_centre(0.5 * (board.cols - 1) * board.col_spacing,
                                     0.5 * (board.rows - 1) * board.row_spacing, 0);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> noise(0, sigma);
  std::vector<TargetView> views;
  while (static_cast<int>(views.size()) < count) {
    const double polar = max_polar * std::sqrt(u(rng)), azimuth = 2 * std::numbers::pi * u(rng);
    const Eigen::Vector3d dir(std::sin(polar) * std::cos(azimuth),
                              std::sin(polar) * std::sin(azimuth), std::cos(polar));
    Eigen::Matrix3d r;
    const Eigen::Vector3d x = dir.unitOrthogonal();
    r << x, dir.cross(x), dir;
    r = r * Eigen::AngleAxisd(2 * std::numbers::pi * u(rng), Eigen::Vector3d::UnitZ()) *
        Eigen::AngleAxisd(0.8 * (u(rng) - 0.5), Eigen::Vector3d::UnitX()) *
        Eigen::AngleAxisd(0.8 * (u(rng) - 0.5), Eigen::Vector3d::UnitY());
    const Eigen::Vector3d centre = (0.25 + 0.35 * u(rng)) * dir;
    TargetView view;
    view.name = "view" + std::to_string(views.size());
    bool ok = true;
    for (const Eigen::Vector3d& p : points) {
      Eigen::Vector2d px;
      if (!camera.Project(centre + r * (p - board_centre), &px) || px.x() < 0 || px.y() < 0 ||
          px.x() > camera.width - 1 || px.y() > camera.height - 1) {
        ok = false;
        break;
      }
      view.corners_px.push_back(px + Eigen::Vector2d(noise(rng), noise(rng)));
      view.points_in_target.push_back(p);
    }
    if (ok) views.push_back(std::move(view));
  }
  return views;
}

// Every robot's sensor.yaml with `camera` in it (SensorYamlWithCamera).
void WriteSensors(const fs::path& dir, const Camera& camera) {
  for (const auto& entry : fs::directory_iterator(dir)) {
    const fs::path sensor = entry.path() / "mav0" / "cam0" / "sensor.yaml";
    if (!fs::exists(sensor)) continue;
    std::ifstream in(sensor);
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    in.close();
    std::ofstream(sensor) << SensorYamlWithCamera(text, camera);
  }
}

struct Scores {
  double coverage = 0, nees = 0, position_cm = 0, orientation_deg = 0;
};

using MiscalibratedLens = testing::CommandTest;

// Before (the detector's noise alone), some robot's bound is overconfident
// (coverage below 0.93 or NEES over 2x its 3 degrees of freedom); with the
// calibration's covariance every robot's coverage is >= 0.93 and NEES within
// 2x of 3, and the errors stay those of the sample (< 2 cm, < 1 deg median).
TEST_F(MiscalibratedLens, TheCalibrationsCovarianceMakesTheBoundsHonest) {
  const fs::path data = root_ / "data";
  ASSERT_EQ(
      Run({"render", kScenario.string(), "--out", data.string(), "--fps", "10", "--duration", "4"}),
      kExitOk)
      << err_.str();
  const Camera lens = DownLookingOmniCamera(640, 480);
  CalibrationOptions options;
  options.model = CalibrationModel::kKannalaBrandt;
  options.width = lens.width;
  options.height = lens.height;
  const CalibrationResult fit = Calibrate(CentralViews(lens, 12, 1.0, 0.15, 7), options);
  ASSERT_TRUE(fit.success) << fit.error;
  std::printf("kb fitted to the unified lens: RMS %.3f px over %d views\n", fit.rms_px,
              fit.views_used);
  // How far the fitted model is from the lens toward the horizon.
  for (const double deg : {30.0, 60.0, 75.0, 85.0, 90.0}) {
    const double t = deg * std::numbers::pi / 180;
    const Eigen::Vector3d b(std::sin(t), 0, std::cos(t));
    Eigen::Vector2d truth, ours;
    Eigen::Matrix2d cov;
    if (lens.Project(b, &truth) && fit.camera.Project(b, &ours) &&
        CalibrationPixelCovariance(fit.camera, b, &cov)) {
      std::printf("  %2.0f deg off axis: model error %.2f px, calibration sd %.2f px\n", deg,
                  (ours - truth).norm(), std::sqrt(cov.trace()));
    }
  }

  auto replay = [&](const Camera& camera) {
    WriteSensors(data, camera);
    EXPECT_EQ(Run({"replay", data.string(), "--json"}), kExitOk) << err_.str();
    std::map<int, Scores> out;
    std::istringstream lines(out_.str());
    for (std::string line; std::getline(lines, line);) {
      const YAML::Node j = YAML::Load(line);
      if (j["summary"]) continue;
      Scores& s = out[j["robot"].as<int>()];
      s.coverage = j["bound_coverage"].as<double>();
      s.nees = j["object_nees"].as<double>();
      s.position_cm = j["object_position_err_cm"]["median"].as<double>();
      s.orientation_deg = j["object_orientation_err_deg"]["median"].as<double>();
    }
    return out;
  };
  Camera detector_only = fit.camera;
  detector_only.calibration = CameraCalibration{};
  detector_only.calibration.rms_px = 0;
  const std::map<int, Scores> before = replay(detector_only);
  const std::map<int, Scores> after = replay(fit.camera);
  ASSERT_EQ(before.size(), 3u);
  ASSERT_EQ(after.size(), 3u);
  bool overconfident_before = false;
  std::printf("robot | coverage before -> after | NEES before -> after | median cm, deg after\n");
  for (const auto& [id, a] : after) {
    const Scores& b = before.at(id);
    std::printf("%5d | %.3f -> %.3f | %6.2f -> %6.2f | %.2f, %.2f\n", id, b.coverage, a.coverage,
                b.nees, a.nees, a.position_cm, a.orientation_deg);
    overconfident_before = overconfident_before || b.coverage < 0.93 || b.nees > 6;
    EXPECT_GE(a.coverage, 0.93) << "robot " << id;
    // Within 2x of its 3 degrees of freedom, and lower than before.
    EXPECT_LT(a.nees, 6.0) << "robot " << id;
    EXPECT_GT(a.nees, 1.5) << "robot " << id;
    EXPECT_LT(a.nees, b.nees) << "robot " << id;
    EXPECT_LT(a.position_cm, 2.0) << "robot " << id;
    EXPECT_LT(a.orientation_deg, 1.0) << "robot " << id;
  }
  EXPECT_TRUE(overconfident_before);
}

}  // namespace
}  // namespace corral
