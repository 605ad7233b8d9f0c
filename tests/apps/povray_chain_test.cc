// The whole chain on imagery a renderer nobody on the team wrote made:
// checkerboard views through POV-Ray's equidistant fisheye -> `corral
// calibrate` -> a team rendered by POV-Ray (area light, furnished room, the
// robot's own body and mast, vignetting, noise) with the CALIBRATED
// sensor.yaml -> `corral replay`, held to the sample's targets. Skips
// without povray, fails under CI=true.
#include <yaml-cpp/yaml.h>

#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>

#include <gtest/gtest.h>

#include "command_test.h"
#include "corral/perception/camchain.h"
#include "corral/sim/povray.h"
#include "file_edit.h"
#include "shared_data.h"

namespace corral {
namespace {

namespace fs = std::filesystem;

class PovrayChain : public testing::CommandTest {
 protected:
  // `corral replay DIR --json` meets the sample's targets on every robot:
  // position error median < 2 cm, orientation < 1 deg, no false "caged",
  // orientation bound coverage >= 0.93, object NEES at most 2x its 3 degrees
  // of freedom (and over the team within 2x either way).
  void ExpectTheSampleTargets(const fs::path& dataset, const std::string& model) {
    SCOPED_TRACE(model);
    ASSERT_EQ(Run({"replay", dataset.string(), "--json"}), kExitOk) << err_.str();
    std::stringstream lines(out_.str());
    std::string line;
    int robots = 0;
    std::cout << model
              << ": robot, frames, position median [cm], orientation median [deg], coverage, "
                 "object NEES, false caged\n";
    while (std::getline(lines, line)) {
      const YAML::Node j = YAML::Load(line);
      const bool all = static_cast<bool>(j["summary"]);
      const YAML::Node r = all ? j["summary"] : j;
      const std::string who = all ? "all" : r["robot"].as<std::string>();
      SCOPED_TRACE("robot " + who);
      std::cout << who << ", " << r["frames"].as<int>() << ", "
                << r["position_err_cm"]["median"].as<double>() << ", "
                << r["orientation_err_deg"]["median"].as<double>() << ", "
                << r["bound_coverage"].as<double>() << ", " << r["object_nees"].as<double>() << ", "
                << r["false_caged"].as<int>() << "\n";
      EXPECT_EQ(r["frames"].as<int>(), all ? 96 : 24);
      EXPECT_LT(r["position_err_cm"]["median"].as<double>(), 2.0);
      EXPECT_LT(r["orientation_err_deg"]["median"].as<double>(), 1.0);
      EXPECT_EQ(r["false_caged"].as<int>(), 0);
      EXPECT_GE(r["bound_coverage"].as<double>(), 0.93);
      EXPECT_LE(r["object_nees"].as<double>(), 6.0);
      if (all) {
        EXPECT_GE(r["object_nees"].as<double>(), 1.5);
      } else {
        ++robots;
      }
    }
    EXPECT_EQ(robots, 4);
  }
};

YAML::Node LastJsonLine(const std::string& out) {
  std::stringstream lines(out);
  std::string line, last;
  while (std::getline(lines, line)) {
    if (!line.empty() && line[0] == '{') last = line;
  }
  return YAML::Load(last);
}

TEST_F(PovrayChain, BoardViewsCalibrateTheLensAndTheTeamReplaysWithinTheSampleTargets) {
  std::string error;
  if (!FindPovray(&error)) {
    if (testing::UnderCi()) FAIL() << error;
    GTEST_SKIP() << error;
  }
  // 1. Board views through the lens (640x480, 200 deg).
  const fs::path board = root_ / "board.yaml";
  std::ofstream(board) << "target_type: checkerboard\ntargetCols: 7\ntargetRows: 6\n"
                          "rowSpacingMeters: 0.05\ncolSpacingMeters: 0.05\n";
  const fs::path views = root_ / "views";
  ASSERT_EQ(Run({"render-board", board.string(), "--out", views.string(), "--views", "24", "--seed",
                 "3"}),
            kExitOk)
      << err_.str();
  std::vector<std::string> images;
  for (int k = 0; k < 24; ++k) {
    char name[32];
    std::snprintf(name, sizeof(name), "view_%03d.png", k);
    ASSERT_TRUE(fs::exists(views / name)) << name;
    images.push_back((views / name).string());
  }
  std::vector<NamedCamera> truth;
  ASSERT_TRUE(LoadCamchain(views / "true_camchain.yaml", &truth, &error)) << error;
  const Eigen::VectorXd true_params = truth[0].camera.Params();

  // 2. Calibrate: ds (the team's model) and kb (which holds the lens exactly).
  const auto calibrate = [&](const std::string& model) {
    const fs::path camchain = root_ / (model + ".yaml");
    std::vector<std::string> args = {"calibrate",       "--model",      model,
                                     "--target",        board.string(), "--out",
                                     camchain.string(), "--json"};
    args.insert(args.end(), images.begin(), images.end());
    EXPECT_EQ(Run(args), kExitOk) << err_.str();
    const YAML::Node j = LastJsonLine(out_.str());
    std::cout << model << ": rms " << j["rms_px"].as<double>() << " px, "
              << j["images_used"].as<int>() << " of 24 views\n";
    EXPECT_LT(j["rms_px"].as<double>(), 0.3) << model;
    EXPECT_GE(j["images_used"].as<int>(), 20) << model;
    return camchain;
  };
  const fs::path ds = calibrate("ds");
  const fs::path kb = calibrate("kb");
  std::vector<NamedCamera> kb_camera;
  ASSERT_TRUE(LoadCamchain(kb, &kb_camera, &error)) << error;
  const Eigen::VectorXd kb_params = kb_camera[0].camera.Params();
  // The true lens is Kannala-Brandt with k = 0: the fit finds its focal
  // length to 0.5 % and its centre to half a pixel.
  EXPECT_NEAR(kb_params[0] / true_params[0], 1.0, 0.005);
  EXPECT_NEAR(kb_params[1] / true_params[1], 1.0, 0.005);
  EXPECT_NEAR(kb_params[2], true_params[2], 0.5);
  EXPECT_NEAR(kb_params[3], true_params[3], 0.5);

  // 3. The team rendered with the calibrated ds sensor.yaml: four robots
  // around a hexagon, 24 instants (t = 0 to 2.3 s).
  const fs::path team = root_ / "team";
  ASSERT_EQ(
      Run({"render",
           (fs::path(CORRAL_SOURCE_DIR) / "tests/apps/data/live/hexagon-4-shuffled.yaml").string(),
           "--renderer", "povray", "--calibration", ds.string(), "--out", team.string(),
           "--duration", "2.4", "--fps", "10"}),
      kExitOk)
      << err_.str();
  std::vector<NamedCamera> ds_camera, in_dataset;
  ASSERT_TRUE(LoadCamchain(ds, &ds_camera, &error)) << error;
  ASSERT_TRUE(LoadCamchain(team / "robot7/mav0/cam0/sensor.yaml", &in_dataset, &error)) << error;
  EXPECT_EQ(in_dataset[0].camera.ModelName(), "ds");
  EXPECT_EQ(in_dataset[0].camera.Params(), ds_camera[0].camera.Params());

  // 4. Replay, held to the sample's targets, with the ds sensor.yaml as
  // rendered, then with the kb calibration written into a copy (the frames do
  // not depend on the sensor.yaml).
  ExpectTheSampleTargets(team, "ds");
  const fs::path team_kb = root_ / "team_kb";
  fs::copy(team, team_kb, fs::copy_options::recursive);
  for (const int id : {7, 2, 11, 5}) {
    const fs::path sensor = team_kb / ("robot" + std::to_string(id)) / "mav0/cam0/sensor.yaml";
    std::string s = testing::ReadText(sensor);
    s.resize(s.find("camera_model:"));
    std::ostringstream keys;
    keys.precision(17);
    keys << "camera_model: pinhole\nintrinsics: [" << kb_params[0] << ", " << kb_params[1] << ", "
         << kb_params[2] << ", " << kb_params[3] << "]\ndistortion_model: equidistant\n"
         << "distortion_coefficients: [" << kb_params[4] << ", " << kb_params[5] << ", "
         << kb_params[6] << ", " << kb_params[7] << "]\n";
    std::ofstream(sensor, std::ios::trunc) << s << keys.str();
  }
  ExpectTheSampleTargets(team_kb, "kb");
}

TEST_F(PovrayChain, BadInputIsRefused) {
  const fs::path scenario =
      fs::path(CORRAL_SOURCE_DIR) / "tests/apps/data/live/hexagon-4-shuffled.yaml";
  EXPECT_NE(
      Run({"render", scenario.string(), "--renderer", "blender", "--out", (root_ / "a").string()}),
      kExitOk);
  EXPECT_FALSE(fs::exists(root_ / "a"));
  // A calibration of another size than the frames.
  const fs::path small = root_ / "small.yaml";
  std::ofstream(small) << "cam0:\n  camera_model: ds\n  intrinsics: [-0.2, 0.57, 100, 100, 159.5, "
                          "119.5]\n  distortion_model: none\n  distortion_coeffs: []\n"
                          "  resolution: [320, 240]\n";
  EXPECT_EQ(Run({"render", scenario.string(), "--renderer", "povray", "--calibration",
                 small.string(), "--out", (root_ / "b").string()}),
            kExitRefused);
  EXPECT_NE(err_.str().find("320x240 is not the rendered 640x480"), std::string::npos)
      << err_.str();
  EXPECT_FALSE(fs::exists(root_ / "b"));
  EXPECT_EQ(Run({"render", scenario.string(), "--renderer", "povray", "--fisheye-angle", "10",
                 "--out", (root_ / "c").string()}),
            kExitRefused);
  // render-board draws checkerboards only, and never overwrites.
  const fs::path grid = root_ / "grid.yaml";
  std::ofstream(grid) << "target_type: aprilgrid\ntagCols: 6\ntagRows: 6\ntagSize: 0.088\n"
                         "tagSpacing: 0.3\n";
  EXPECT_EQ(Run({"render-board", grid.string(), "--out", (root_ / "d").string()}), kExitRefused);
  EXPECT_NE(err_.str().find("checkerboard"), std::string::npos) << err_.str();
  fs::create_directories(root_ / "e");
  const fs::path board = root_ / "board.yaml";
  std::ofstream(board) << "target_type: checkerboard\ntargetCols: 7\ntargetRows: 6\n"
                          "rowSpacingMeters: 0.05\ncolSpacingMeters: 0.05\n";
  EXPECT_EQ(Run({"render-board", board.string(), "--out", (root_ / "e").string()}), kExitRefused);
  EXPECT_NE(err_.str().find("exists"), std::string::npos) << err_.str();
  // A board too large to stay inside the image circle.
  const fs::path huge = root_ / "huge.yaml";
  std::ofstream(huge) << "target_type: checkerboard\ntargetCols: 7\ntargetRows: 6\n"
                         "rowSpacingMeters: 0.05\ncolSpacingMeters: 0.05\n";
  EXPECT_EQ(Run({"render-board", huge.string(), "--out", (root_ / "f").string(), "--fisheye-angle",
                 "60", "--max-off-axis", "80", "--views", "3"}),
            kExitRefused);
}

}  // namespace
}  // namespace corral
