// Calibration on synthetic corners with known intrinsics and noise: the
// estimate lies within 3 reported standard deviations of the truth, gross
// outliers are rejected, the input order does not matter, and bad input gets
// a clear error. Also the target YAML and the DLT pose.
#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>

#include "corral/calib/calibrate.h"
#include "corral/calib/target.h"

namespace corral {
namespace {

namespace fs = std::filesystem;

CalibrationTarget Board() {
  CalibrationTarget t;
  t.cols = 6;
  t.rows = 9;
  t.col_spacing = t.row_spacing = 0.04;
  return t;
}

// A random pose of the board facing the camera: its centre at distance
// [0.4, 0.9] m along a direction at polar angle [min_polar, max_polar]
// from the optical axis, tilted up to 45 degrees.
Eigen::Isometry3d RandomPose(std::mt19937& rng, double min_polar, double max_polar) {
  std::uniform_real_distribution<double> u(0, 1);
  const double polar = min_polar + (max_polar - min_polar) * u(rng);
  const double azimuth = 2 * std::numbers::pi * u(rng);
  const Eigen::Vector3d dir(std::sin(polar) * std::cos(azimuth),
                            std::sin(polar) * std::sin(azimuth), std::cos(polar));
  const Eigen::Vector3d centre = (0.4 + 0.5 * u(rng)) * dir;
  // Board normal (its z) points away from the camera, then tilted.
  Eigen::Vector3d z = dir;
  Eigen::Vector3d x = z.unitOrthogonal();
  Eigen::Matrix3d R;
  R << x, z.cross(x), z;
  R = R * Eigen::AngleAxisd(2 * std::numbers::pi * u(rng), Eigen::Vector3d::UnitZ()) *
      Eigen::AngleAxisd(0.8 * (u(rng) - 0.5), Eigen::Vector3d::UnitX()) *
      Eigen::AngleAxisd(0.8 * (u(rng) - 0.5), Eigen::Vector3d::UnitY());
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = R;
  const CalibrationTarget board = Board();
  const Eigen::Vector3d board_centre(0.5 * (board.cols - 1) * board.col_spacing,
                                     0.5 * (board.rows - 1) * board.row_spacing, 0);
  pose.translation() = centre - R * board_centre;
  return pose;
}

// Views of the board whose corners all project inside the image, with
// Gaussian noise sigma [pixel].
std::vector<TargetView> SyntheticViews(const Camera& camera, int count, double sigma,
                                       double min_polar, double max_polar, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, sigma);
  const auto points = Board().Points();
  std::vector<TargetView> views;
  while (static_cast<int>(views.size()) < count) {
    const Eigen::Isometry3d pose = RandomPose(rng, min_polar, max_polar);
    TargetView view;
    view.name = "view" + std::to_string(views.size());
    bool ok = true;
    for (const Eigen::Vector3d& p : points) {
      Eigen::Vector2d px;
      if (!camera.Project(pose * p, &px) || px[0] < 0 || px[1] < 0 || px[0] > camera.width - 1 ||
          px[1] > camera.height - 1) {
        ok = false;
        break;
      }
      view.corners_px.push_back(px + Eigen::Vector2d(noise(rng), noise(rng)));
      view.points_in_target.push_back(p);
    }
    if (ok) views.push_back(view);
  }
  return views;
}

Camera Catadioptric() {
  UnifiedCamera<double>::Params p;
  p << 1.05, 409.0, 410.5, 630.3, 431.9, -0.0083, 0.0118, 0.0228, -0.0042;
  return {UnifiedCamera<double>(p), 1280, 960};
}

Camera TumviDoubleSphere() {
  DoubleSphereCamera<double>::Params p;
  p << -0.17213, 0.59312, 158.286, 158.274, 254.961, 256.889;
  return {DoubleSphereCamera<double>(p), 512, 512};
}

// basalt-camera-calib/SOURCE.md: RealSense T265 cam0 (kb4) and TUM-VI cam0 (eucm).
Camera T265KannalaBrandt() {
  KannalaBrandtCamera<double>::Params p;
  p << 286.601, 286.462, 422.277, 395.225, -0.00676, 0.04517, -0.04352, 0.00837;
  return {KannalaBrandtCamera<double>(p), 848, 800};
}

Camera TumviEucm() {
  EucmCamera<double>::Params p;
  p << 0.62911, 1.04181, 191.148, 191.132, 254.959, 256.882;
  return {EucmCamera<double>(p), 512, 512};
}

CalibrationModel ModelOf(const Camera& camera) {
  if (camera.ModelName() == "ds") return CalibrationModel::kDoubleSphere;
  if (camera.ModelName() == "kb") return CalibrationModel::kKannalaBrandt;
  if (camera.ModelName() == "eucm") return CalibrationModel::kEucm;
  return CalibrationModel::kUnified;
}

CalibrationOptions OptionsFor(const Camera& camera) {
  CalibrationOptions o;
  o.model = ModelOf(camera);
  o.width = camera.width;
  o.height = camera.height;
  return o;
}

// Every estimated parameter within k reported standard deviations of truth;
// a term held at 0 (standard deviation 0) must be 0 in the truth.
::testing::AssertionResult WithinSigmas(const CalibrationResult& r, const Camera& truth, double k) {
  if (!r.success) return ::testing::AssertionFailure() << r.error;
  const Eigen::VectorXd est = r.camera.Params(), exp = truth.Params();
  for (int i = 0; i < est.size(); ++i) {
    if (r.stddev[i] == 0 && est[i] == 0 && exp[i] == 0) continue;
    if (!(r.stddev[i] > 0) || std::abs(est[i] - exp[i]) > k * r.stddev[i]) {
      return ::testing::AssertionFailure()
             << "parameter " << i << ": " << est[i] << " vs truth " << exp[i] << " (stddev "
             << r.stddev[i] << ", " << std::abs(est[i] - exp[i]) / r.stddev[i] << " sigma)";
    }
  }
  return ::testing::AssertionSuccess();
}

struct SyntheticCase {
  const char* name;
  Camera camera;
  double min_polar, max_polar;
  // The bound on |estimate - truth| / stddev over the 3 seeds' parameters.
  // 3 for omni and ds; 4 for kb and eucm, whose 24 and 18 draws include a
  // 3.58 (t265_kb seed 1, pv): over seeds 1-12 the largest of 96 (kb) and
  // 72 (eucm) was 3.58 and 3.28 (views up to 1.4 rad off the axis), as
  // Gaussian tails give.
  double sigmas = 3.0;
};

class SyntheticCalibration : public ::testing::TestWithParam<int> {
 protected:
  static SyntheticCase Case(int i) {
    if (i == 0) return {"catadioptric", Catadioptric(), 0.7, 2.3};  // the mirror's ring
    if (i == 2) return {"t265_kb", T265KannalaBrandt(), 0.0, 1.4, 4.0};
    if (i == 3) return {"tumvi_eucm", TumviEucm(), 0.0, 1.55, 4.0};
    return {"tumvi_ds", TumviDoubleSphere(), 0.0, 1.55};
  }
};

TEST_P(SyntheticCalibration, RecoversIntrinsicsWithinThreeSigma) {
  const SyntheticCase c = Case(GetParam());
  for (uint32_t seed : {1u, 2u, 3u}) {
    SCOPED_TRACE(std::string(c.name) + " seed " + std::to_string(seed));
    const auto views = SyntheticViews(c.camera, 20, 0.3, c.min_polar, c.max_polar, seed);
    const CalibrationResult r = Calibrate(views, OptionsFor(c.camera));
    EXPECT_TRUE(WithinSigmas(r, c.camera, c.sigmas)) << r.FullReport();
    EXPECT_NEAR(r.sigma_px, 0.3, 0.03);
    EXPECT_EQ(r.views_used, 20);
  }
}

TEST_P(SyntheticCalibration, RejectsGrossOutliersAndIgnoresOrder) {
  const SyntheticCase c = Case(GetParam());
  auto views = SyntheticViews(c.camera, 16, 0.3, c.min_polar, c.max_polar, 9);
  // Ten corners off by 8-20 px, and one view whose corners are shifted rows.
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int k = 0; k < 10; ++k) {
    Eigen::Vector2d off(u(rng), u(rng));
    views[k % 15].corners_px[(7 * k) % 54] += (8 + 6 * std::abs(u(rng))) * off.normalized();
  }
  std::shuffle(views[15].corners_px.begin(), views[15].corners_px.begin() + 20, rng);
  const CalibrationResult r = Calibrate(views, OptionsFor(c.camera));
  ASSERT_TRUE(r.success) << r.error;
  EXPECT_TRUE(WithinSigmas(r, c.camera, c.sigmas)) << r.FullReport();
  EXPECT_FALSE(r.views[15].used) << r.FullReport();
  EXPECT_FALSE(r.views[15].rejection.empty());
  int flagged = 0;
  for (int k = 0; k < 10; ++k) flagged += !r.views[k % 15].inlier[(7 * k) % 54];
  EXPECT_EQ(flagged, 10) << r.FullReport();

  std::vector<TargetView> reversed(views.rbegin(), views.rend());
  const CalibrationResult back = Calibrate(reversed, OptionsFor(c.camera));
  ASSERT_TRUE(back.success) << back.error;
  const Eigen::VectorXd d = back.camera.Params() - r.camera.Params();
  for (int i = 0; i < d.size(); ++i) EXPECT_LT(std::abs(d[i]), 1e-3 * r.stddev[i]) << i;
}

INSTANTIATE_TEST_SUITE_P(
    Models, SyntheticCalibration, ::testing::Values(0, 1, 2, 3), [](const auto& info) {
      return std::string(std::array{"omni", "ds", "kb", "eucm"}[static_cast<int>(info.param)]);
    });

// The cross-validated choice of the unified model's distortion terms keeps
// the terms a camera has and drops those it lacks: a catadioptric camera
// with all four terms, the same with k1 alone (k1 = -0.05: 2.4 px at the
// image corners, far above the 0.3 px noise), the same without distortion.
TEST(DistortionSelection, KeepsTheTermsTheCameraHasAndDropsTheOthers) {
  struct Case {
    Eigen::Vector4d distortion;  // k1 k2 p1 p2
    DistortionTerms expected;
  };
  for (const Case& c :
       {Case{{-0.0083, 0.0118, 0.0228, -0.0042}, DistortionTerms::kAll},
        Case{{-0.05, 0, 0, 0}, DistortionTerms::kK1}, Case{{0, 0, 0, 0}, DistortionTerms::kNone}}) {
    SCOPED_TRACE(Name(c.expected));
    UnifiedCamera<double>::Params p = Catadioptric().Params();
    p.tail<4>() = c.distortion;
    const Camera truth{UnifiedCamera<double>(p), 1280, 960};
    const auto views = SyntheticViews(truth, 20, 0.3, 0.7, 2.3, 11);
    const CalibrationResult r = Calibrate(views, OptionsFor(truth));
    ASSERT_TRUE(r.success) << r.error;
    EXPECT_EQ(r.distortion, c.expected) << r.FullReport();
    ASSERT_EQ(r.distortion_candidates.size(), 4u);
    EXPECT_TRUE(WithinSigmas(r, truth, 3.0)) << r.FullReport();
    // The candidates' held-out RMS against the noise's: per corner 0.3
    // sqrt(2) px, less the 6 of 108 degrees of freedom each held-out
    // view's own pose takes. No set fits below it; the true one within 5%.
    const double floor = 0.3 * std::sqrt(2.0) * std::sqrt(1 - 6.0 / 108);
    for (const DistortionCandidate& d : r.distortion_candidates) {
      EXPECT_GT(d.held_out_rms_px, 0.95 * floor) << Name(d.terms);
      if (d.terms == c.expected) {
        EXPECT_LT(d.held_out_rms_px, 1.05 * floor);
      }
    }
  }
}

// Terms held by choice: exactly 0 with standard deviation 0, the others
// estimated; no selection is run.
TEST(DistortionSelection, HeldTermsStayZero) {
  const Camera camera = Catadioptric();
  CalibrationOptions o = OptionsFor(camera);
  o.distortion = DistortionTerms::kRadial;
  const CalibrationResult r = Calibrate(SyntheticViews(camera, 12, 0.3, 0.7, 2.3, 12), o);
  ASSERT_TRUE(r.success) << r.error;
  EXPECT_EQ(r.distortion, DistortionTerms::kRadial);
  EXPECT_TRUE(r.distortion_candidates.empty());
  const Eigen::VectorXd p = r.camera.Params();
  EXPECT_EQ(p[7], 0.0);
  EXPECT_EQ(p[8], 0.0);
  EXPECT_EQ(r.stddev[7], 0.0);
  EXPECT_EQ(r.stddev[8], 0.0);
  for (int i = 0; i < 7; ++i) EXPECT_GT(r.stddev[i], 0) << i;
  EXPECT_NE(p[6], 0.0);
}

TEST(CalibrateBadInput, TooFewAndDegenerateViewsAreRefused) {
  const Camera camera = Catadioptric();
  auto views = SyntheticViews(camera, 2, 0.3, 0.7, 2.3, 5);
  CalibrationResult r = Calibrate(views, OptionsFor(camera));
  EXPECT_FALSE(r.success);
  EXPECT_NE(r.error.find("too few"), std::string::npos) << r.error;

  // The same view six times (a camera that never moved): not determined.
  std::vector<TargetView> same(6, views[0]);
  r = Calibrate(same, OptionsFor(camera));
  EXPECT_FALSE(r.success) << r.FullReport();
  EXPECT_NE(r.error.find("degenerate"), std::string::npos) << r.error;

  CalibrationOptions bad = OptionsFor(camera);
  bad.width = 0;
  r = Calibrate(SyntheticViews(camera, 6, 0.3, 0.7, 2.3, 6), bad);
  EXPECT_FALSE(r.success);
  EXPECT_NE(r.error.find("image size"), std::string::npos) << r.error;

  bad = OptionsFor(camera);
  bad.selection_folds = 1;
  r = Calibrate(SyntheticViews(camera, 6, 0.3, 0.7, 2.3, 6), bad);
  EXPECT_FALSE(r.success);
  EXPECT_NE(r.error.find("selection_folds"), std::string::npos) << r.error;
}

TEST(TargetPose, DltRecoversThePoseFromExactBearings) {
  std::mt19937 rng(3);
  const auto points = Board().Points();
  for (int k = 0; k < 20; ++k) {
    const Eigen::Isometry3d pose = RandomPose(rng, 0.0, 2.5);
    std::vector<Eigen::Vector3d> bearings;
    for (const auto& p : points) bearings.push_back((pose * p).normalized());
    Eigen::Isometry3d est;
    ASSERT_TRUE(TargetPoseFromBearings(bearings, points, &est));
    EXPECT_LT((est.matrix() - pose.matrix()).norm(), 1e-9);
  }
  // Collinear points do not fix a pose.
  std::vector<Eigen::Vector3d> line, rays;
  for (int i = 0; i < 6; ++i) {
    line.emplace_back(0.1 * i, 0, 0);
    rays.push_back(Eigen::Vector3d(0.1 * i, 0, 1).normalized());
  }
  Eigen::Isometry3d est;
  EXPECT_FALSE(TargetPoseFromBearings(rays, line, &est));
}

class TargetFileTest : public ::testing::Test {
 protected:
  fs::path Write(const std::string& text) {
    const fs::path p =
        fs::temp_directory_path() / ("corral_target_" + std::to_string(::getpid()) + ".yaml");
    std::ofstream(p) << text;
    paths_.push_back(p);
    return p;
  }
  void TearDown() override {
    for (const auto& p : paths_) fs::remove(p);
  }
  std::vector<fs::path> paths_;
};

TEST_F(TargetFileTest, ReadsKalibrTargets) {
  CalibrationTarget t;
  std::string error;
  ASSERT_TRUE(LoadTarget(Write("target_type: 'checkerboard'\ntargetCols: 6\ntargetRows: 9\n"
                               "rowSpacingMeters: 0.02\ncolSpacingMeters: 0.03\n"),
                         &t, &error))
      << error;
  EXPECT_EQ(t.type, CalibrationTarget::Type::kCheckerboard);
  const auto points = t.Points();
  ASSERT_EQ(points.size(), 54u);
  EXPECT_EQ(points[1], Eigen::Vector3d(0.03, 0, 0));  // x fastest
  EXPECT_EQ(points[6], Eigen::Vector3d(0, 0.02, 0));
  ASSERT_TRUE(LoadTarget(Write("target_type: 'aprilgrid'\ntagCols: 6\ntagRows: 6\n"
                               "tagSize: 0.088\ntagSpacing: 0.3\n"),
                         &t, &error))
      << error;
  EXPECT_EQ(t.type, CalibrationTarget::Type::kAprilgrid);
  EXPECT_EQ(t.tag_size, 0.088);
}

TEST_F(TargetFileTest, BadTargetsNameFileFieldAndReason) {
  const std::pair<std::string, std::string> cases[] = {
      {"targetCols: 6\n", "target_type: missing"},
      {"target_type: circles\n", "target_type: unsupported 'circles'"},
      {"target_type: checkerboard\ntargetCols: 6\ntargetRows: 9\nrowSpacingMeters: 0.02\n",
       "colSpacingMeters: missing"},
      {"target_type: checkerboard\ntargetCols: 6.5\ntargetRows: 9\nrowSpacingMeters: 0.02\n"
       "colSpacingMeters: 0.02\n",
       "targetCols: expected an integer"},
      {"target_type: checkerboard\ntargetCols: 6\ntargetRows: 9\nrowSpacingMeters: -1\n"
       "colSpacingMeters: 0.02\n",
       "rowSpacingMeters: must be > 0"},
  };
  for (const auto& [text, message] : cases) {
    CalibrationTarget t;
    std::string error;
    const fs::path p = Write(text);
    EXPECT_FALSE(LoadTarget(p, &t, &error));
    EXPECT_NE(error.find(p.string() + ": " + message), std::string::npos) << error;
  }
}

}  // namespace
}  // namespace corral
