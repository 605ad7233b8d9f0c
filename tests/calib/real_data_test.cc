// Calibration on the real catadioptric set (shared/data/
// omnidir-catadioptric-checkerboard): the published corners against the
// reference values of its SOURCE.md, our own detection against the published
// corners, and Corral against cv::omnidir::calibrate on the same detected
// corners by held-out reprojection error (3-fold cross-validation).
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <opencv2/ccalib/omnidir.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <random>

#include "corral/calib/calibrate.h"
#include "corral/calib/target.h"
#include "shared_data.h"

namespace corral {
namespace {

namespace fs = std::filesystem;

const fs::path kSet = fs::path(CORRAL_DATA_DIR) / "omnidir-catadioptric-checkerboard";

#define SKIP_WITHOUT_DATA() CORRAL_SKIP_WITHOUT_DATA(fs::exists(kSet / "omni_calib_data.xml"), kSet)

CalibrationTarget Board() {
  CalibrationTarget t;
  t.cols = 6;
  t.rows = 9;
  t.col_spacing = t.row_spacing = 0.2;  // SOURCE.md: spacing 0.2, unit not stated
  return t;
}

// The 15 views of omni_calib_data.xml, named after their images (SOURCE.md's mapping).
std::vector<TargetView> PublishedViews() {
  cv::FileStorage fs((kSet / "omni_calib_data.xml").string(), cv::FileStorage::READ);
  std::vector<cv::Mat> object, image;
  fs["objectPoints"] >> object;
  fs["imagePoints"] >> image;
  const int names[] = {1, 2, 3, 4, 6, 7, 8, 10, 11, 12, 13, 14, 15, 16, 17};
  std::vector<TargetView> views;
  for (size_t v = 0; v < image.size(); ++v) {
    TargetView view;
    view.name = std::to_string(names[v]) + ".jpg";
    cv::Mat corners;
    image[v].convertTo(corners, CV_64FC2);  // stored as float
    for (int i = 0; i < corners.rows * corners.cols; ++i) {
      const cv::Vec2d px = corners.at<cv::Vec2d>(i);
      const cv::Vec3d p = object[v].at<cv::Vec3d>(i);
      view.corners_px.emplace_back(px[0], px[1]);
      view.points_in_target.emplace_back(p[0], p[1], p[2]);
    }
    views.push_back(view);
  }
  return views;
}

// Our detection on all 18 images (detected once per test binary).
const std::vector<TargetView>& DetectedViews() {
  static const std::vector<TargetView> views = [] {
    std::vector<TargetView> out;
    const CalibrationTarget board = Board();
    for (int i = 1; i <= 18; ++i) {
      const std::string name = std::to_string(i) + ".jpg";
      const cv::Mat gray = cv::imread((kSet / "images" / name).string(), cv::IMREAD_GRAYSCALE);
      const auto corners = DetectCheckerboard(gray, board);
      if (corners) out.push_back({name, *corners, board.Points()});
    }
    return out;
  }();
  return views;
}

CalibrationOptions Options() {
  CalibrationOptions o;
  o.width = 1280;
  o.height = 960;
  return o;
}

// Unified camera from OpenCV's K (skew fixed at 0), xi and D.
Camera FromOpencv(const cv::Mat& K, const cv::Mat& xi, const cv::Mat& D) {
  UnifiedCamera<double>::Params p;
  p << xi.at<double>(0), K.at<double>(0, 0), K.at<double>(1, 1), K.at<double>(0, 2),
      K.at<double>(1, 2), D.at<double>(0), D.at<double>(1), D.at<double>(2), D.at<double>(3);
  return {UnifiedCamera<double>(p), 1280, 960};
}

Camera OpencvCalibrate(const std::vector<TargetView>& views) {
  std::vector<cv::Mat> object, image;
  ToOpencvPoints(views, &object, &image);
  cv::Mat K, xi, D, idx;
  std::vector<cv::Mat> rvecs, tvecs;
  cv::omnidir::calibrate(
      object, image, cv::Size(1280, 960), K, xi, D, rvecs, tvecs, cv::omnidir::CALIB_FIX_SKEW,
      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 200, 1e-8), idx);
  return FromOpencv(K, xi, D);
}

// Sum of squared held-out residuals and their count, with poses fitted per
// view under the fixed intrinsics.
void AddHeldOut(const Camera& camera, const TargetView& view, double* ss, int* n) {
  Eigen::Isometry3d pose;
  double rms = 0;
  ASSERT_TRUE(EstimateTargetPose(camera, view, &pose, &rms)) << view.name;
  *ss += rms * rms * view.corners_px.size();
  *n += static_cast<int>(view.corners_px.size());
}

// SOURCE.md, cv::omnidir::calibrate with CALIB_FIX_SKEW on the published
// corners: rms 0.8143, fx 407.630, fy 409.176, cx 630.663, cy 431.516,
// xi 1.04956. Without rejection Corral solves the same problem.
TEST(CatadioptricRealData, PublishedCornersWithoutRejectionGiveTheReference) {
  SKIP_WITHOUT_DATA();
  CalibrationOptions o = Options();
  o.corner_sigmas = o.view_sigmas = 1e9;
  const CalibrationResult r = Calibrate(PublishedViews(), o);
  ASSERT_TRUE(r.success) << r.error;
  const Eigen::VectorXd p = r.camera.Params();
  EXPECT_NEAR(r.rms_px, 0.8143, 0.002);
  EXPECT_NEAR(p[0], 1.04956, 0.01);
  EXPECT_NEAR(p[1], 407.630, 1);
  EXPECT_NEAR(p[2], 409.176, 1);
  EXPECT_NEAR(p[3], 630.663, 1);
  EXPECT_NEAR(p[4], 431.516, 1);
  EXPECT_EQ(r.views_used, 15);
}

// With the rejection rule some published corners (several are rounded to
// whole pixels) drop out, which moves the estimate along the f-xi ridge;
// SOURCE.md: compare f / (1 + xi) and the principal point.
TEST(CatadioptricRealData, PublishedCornersWithRejectionKeepTheWellDeterminedValues) {
  SKIP_WITHOUT_DATA();
  const CalibrationResult r = Calibrate(PublishedViews(), Options());
  ASSERT_TRUE(r.success) << r.error;
  std::cout << r.FullReport();
  const Eigen::VectorXd p = r.camera.Params();
  EXPECT_NEAR(p[1] / (1 + p[0]), 407.6302535778861 / (1 + 1.049560056916242), 0.5);
  EXPECT_NEAR(p[3], 630.663, 1);
  EXPECT_NEAR(p[4], 431.516, 1);
  EXPECT_LE(r.rms_px, 0.8143);
  EXPECT_EQ(r.views_used, 15);
}

// The solution the bundle adjustment reached with automatic differentiation
// and Ceres' projected line search (its FullReport on the published corners,
// printed to 6 decimals) is the one the analytic Jacobians and the plain
// trust region reach: the same rejections, the RMS to its printed digits and
// every parameter within a thousandth of its standard deviation.
TEST(CatadioptricRealData, PublishedCornersGiveTheAutodiffSolution) {
  SKIP_WITHOUT_DATA();
  const CalibrationResult r = Calibrate(PublishedViews(), Options());
  ASSERT_TRUE(r.success) << r.error;
  EXPECT_EQ(r.distortion, DistortionTerms::kAll);
  EXPECT_EQ(r.views_used, 15);
  int inliers = 0;
  for (const ViewResult& v : r.views) inliers += v.inliers;
  EXPECT_EQ(inliers, 15 * 54 - 9);
  EXPECT_NEAR(r.rms_px, 0.7223, 5e-5);
  const double value[] = {1.002282,  398.175462, 399.771219, 630.238476, 431.075574,
                          -0.033444, 0.011537,   0.021130,   -0.003627};
  const double stddev[] = {0.016808, 3.435981, 3.434798, 0.627705, 0.612683,
                           0.007625, 0.000821, 0.000630, 0.000188};
  const Eigen::VectorXd p = r.camera.Params();
  for (int i = 0; i < 9; ++i) {
    EXPECT_NEAR(p[i], value[i], 1e-3 * stddev[i] + 5e-7) << ParamNames(r.camera)[i];
    EXPECT_NEAR(r.stddev[i], stddev[i], 1e-3 * stddev[i] + 5e-7) << ParamNames(r.camera)[i];
  }
}

TEST(CatadioptricRealData, DetectionFindsThePublishedCorners) {
  SKIP_WITHOUT_DATA();
  const auto& detected = DetectedViews();
  std::vector<std::string> names;
  for (const auto& v : detected) names.push_back(v.name);
  // SOURCE.md: images 5, 9 and 18 have no view; OpenCV's detector fails on them.
  EXPECT_EQ(detected.size(), 15u);
  for (const TargetView& published : PublishedViews()) {
    const auto it = std::find_if(detected.begin(), detected.end(),
                                 [&](const TargetView& v) { return v.name == published.name; });
    ASSERT_NE(it, detected.end()) << published.name << " not detected";
    // The board may come out in the reverse order (a 180-degree turn).
    // SOURCE.md: OpenCV's detector lies 0.29-0.89 px from the published
    // corners on average per image.
    double forward = 0, reverse = 0;
    const size_t n = published.corners_px.size();
    for (size_t i = 0; i < n; ++i) {
      forward += (it->corners_px[i] - published.corners_px[i]).norm() / n;
      reverse += (it->corners_px[n - 1 - i] - published.corners_px[i]).norm() / n;
    }
    EXPECT_LT(std::min(forward, reverse), 1.0) << published.name;
    std::cout << published.name << ": mean corner distance " << std::min(forward, reverse)
              << " px\n";
  }
}

TEST(CatadioptricRealData, HeldOutErrorNoWorseThanOpencvAndOrderFree) {
  SKIP_WITHOUT_DATA();
  const auto& views = DetectedViews();
  ASSERT_GE(views.size(), 12u);
  double ss_corral = 0, ss_opencv = 0;
  int n_corral = 0, n_opencv = 0;
  constexpr int kFolds = 3;
  for (int fold = 0; fold < kFolds; ++fold) {
    std::vector<TargetView> train, test;
    for (size_t v = 0; v < views.size(); ++v)
      (v % kFolds == size_t(fold) ? test : train).push_back(views[v]);
    const CalibrationResult r = Calibrate(train, Options());
    ASSERT_TRUE(r.success) << r.error;
    const Camera opencv = OpencvCalibrate(train);
    for (const TargetView& v : test) {
      AddHeldOut(r.camera, v, &ss_corral, &n_corral);
      AddHeldOut(opencv, v, &ss_opencv, &n_opencv);
    }
  }
  const double corral = std::sqrt(ss_corral / n_corral), opencv = std::sqrt(ss_opencv / n_opencv);
  std::cout << "held-out RMS: corral " << corral << " px, cv::omnidir " << opencv << " px\n";
  EXPECT_LE(corral, opencv * 1.01);

  // All views: SOURCE.md's note, fresh detection with cv::omnidir (fix skew):
  // f / (1 + xi) = 198.8, cx 630.4, cy 431.5.
  const CalibrationResult all = Calibrate(views, Options());
  ASSERT_TRUE(all.success) << all.error;
  std::cout << all.FullReport();
  const Eigen::VectorXd p = all.camera.Params();
  EXPECT_NEAR(p[1] / (1 + p[0]), 198.8, 2.0);
  EXPECT_NEAR(p[3], 630.4, 2.0);
  EXPECT_NEAR(p[4], 431.5, 2.0);

  std::vector<TargetView> shuffled = views;
  std::shuffle(shuffled.begin(), shuffled.end(), std::mt19937(42));
  const CalibrationResult again = Calibrate(shuffled, Options());
  ASSERT_TRUE(again.success) << again.error;
  const Eigen::VectorXd d = again.camera.Params() - p;
  for (int i = 0; i < d.size(); ++i) EXPECT_LT(std::abs(d[i]), 1e-3 * all.stddev[i]) << i;
}

}  // namespace
}  // namespace corral
