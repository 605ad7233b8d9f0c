// Calibration on the real fisheye sets of shared/data: both cameras of the
// opencv-fisheye-stereo-jy rig (published corners, 1280x800) and both lenses of
// ocamcalib-urban-fisheye (corners Corral detects; Fisheye2 is a 180+ degree
// circular image). Corral's unified and double sphere models against
// cv::omnidir::calibrate on the same corners by held-out reprojection error
// (3-fold cross-validation), order independence, and the comparable parts of
// the reference values of each SOURCE.md.
//
// And camera 0 of omnidir-multicam-randompattern (a random-dot pattern,
// which Corral does not detect): the matches of OpenCV's random-pattern
// finder serve as the corners of both fits.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <opencv2/calib3d.hpp>
#include <opencv2/ccalib/omnidir.hpp>
#include <opencv2/ccalib/randpattern.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <random>

#include "corral/calib/calibrate.h"
#include "corral/calib/target.h"
#include "shared_data.h"

namespace corral {
namespace {

namespace fs = std::filesystem;

const fs::path kJy = fs::path(CORRAL_DATA_DIR) / "opencv-fisheye-stereo-jy";
const fs::path kUrban = fs::path(CORRAL_DATA_DIR) / "ocamcalib-urban-fisheye";
const fs::path kMulticam = fs::path(CORRAL_DATA_DIR) / "omnidir-multicam-randompattern";

#define SKIP_WITHOUT(file) CORRAL_SKIP_WITHOUT_DATA(fs::exists(file), file)

struct Set {
  std::string name;
  int width, height;
};

CalibrationOptions Options(const Set& set, CalibrationModel model) {
  CalibrationOptions o;
  o.model = model;
  o.width = set.width;
  o.height = set.height;
  return o;
}

const char* Name(CalibrationModel m) {
  switch (m) {
    case CalibrationModel::kUnified:
      return "omni";
    case CalibrationModel::kDoubleSphere:
      return "ds";
    case CalibrationModel::kKannalaBrandt:
      return "kb";
    case CalibrationModel::kEucm:
      return "eucm";
  }
  return "?";
}

// The published corners of one camera of the rig ("left" or "right"): 34
// views of the 8x6 board, image_k of <camera>.xml with the points of
// object.xml.
std::vector<TargetView> JyPublishedViews(const std::string& camera) {
  cv::FileStorage image((kJy / (camera + ".xml")).string(), cv::FileStorage::READ);
  cv::FileStorage object((kJy / "object.xml").string(), cv::FileStorage::READ);
  std::vector<TargetView> views;
  for (int k = 0; k < 34; ++k) {
    const std::string key = "image_" + std::to_string(k);
    std::vector<cv::Point2d> px;
    std::vector<cv::Point3d> pt;
    image[key] >> px;
    object[key] >> pt;
    TargetView v;
    char name[64];
    std::snprintf(name, sizeof(name), "stereo_pair_%03d.jpg", k);
    v.name = name;
    for (size_t i = 0; i < px.size(); ++i) {
      v.corners_px.emplace_back(px[i].x, px[i].y);
      v.points_in_target.emplace_back(pt[i].x, pt[i].y, pt[i].z);
    }
    views.push_back(v);
  }
  return views;
}

CalibrationTarget JyBoard() {
  CalibrationTarget t;
  t.cols = 8;
  t.rows = 6;
  t.col_spacing = t.row_spacing = 0.0244;  // SOURCE.md: square 24.4 mm
  return t;
}

// SOURCE.md: OpenCV's "5 x 7" squares are 6 x 8 corner points, OpenCV's
// Size(8, 6) inner corners.
CalibrationTarget UrbanBoard(double square_m) {
  CalibrationTarget t;
  t.cols = 8;
  t.rows = 6;
  t.col_spacing = t.row_spacing = square_m;
  return t;
}

// Our detection on every image of an ocamcalib lens (once per binary and lens).
const std::vector<TargetView>& UrbanDetected(int lens) {
  static std::map<int, std::vector<TargetView>> cache;
  auto it = cache.find(lens);
  if (it != cache.end()) return it->second;
  std::vector<TargetView> out;
  const CalibrationTarget board = UrbanBoard(lens == 1 ? 0.0325 : 0.117);
  const int count = lens == 1 ? 15 : 16;
  for (int i = 1; i <= count; ++i) {
    const std::string name = "Fisheye" + std::to_string(lens) + "_" + std::to_string(i) + ".jpg";
    const cv::Mat gray = cv::imread((kUrban / "images" / name).string(), cv::IMREAD_GRAYSCALE);
    const auto corners = DetectCheckerboard(gray, board);
    if (corners) {
      out.push_back({name, *corners, board.Points()});
    } else {
      std::cout << name << ": board not found\n";
    }
  }
  return cache.emplace(lens, std::move(out)).first->second;
}

class Timer {
 public:
  double Seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }

 private:
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

// Unified camera from OpenCV's K (skew fixed at 0), xi and D.
Camera FromOpencv(const cv::Mat& K, const cv::Mat& xi, const cv::Mat& D, const Set& set) {
  UnifiedCamera<double>::Params p;
  p << xi.at<double>(0), K.at<double>(0, 0), K.at<double>(1, 1), K.at<double>(0, 2),
      K.at<double>(1, 2), D.at<double>(0), D.at<double>(1), D.at<double>(2), D.at<double>(3);
  return {UnifiedCamera<double>(p), set.width, set.height};
}

// cv::omnidir::calibrate (CALIB_FIX_SKEW, plus `flags`) on the same corners;
// its in-sample RMS in *rms. Cached by `key`: the OpenCV fit dominates the
// test time and is the same for both of Corral's models.
Camera OpencvCalibrate(const std::vector<TargetView>& views, const Set& set, int flags,
                       const std::string& key, double* rms) {
  static std::map<std::string, std::pair<Camera, double>> cache;
  const std::string full_key = set.name + "/" + std::to_string(flags) + "/" + key;
  if (const auto it = cache.find(full_key); it != cache.end()) {
    *rms = it->second.second;
    return it->second.first;
  }
  std::vector<cv::Mat> object, image;
  ToOpencvPoints(views, &object, &image);
  cv::Mat K, xi, D, idx;
  std::vector<cv::Mat> rvecs, tvecs;
  const Timer timer;
  *rms = cv::omnidir::calibrate(
      object, image, cv::Size(set.width, set.height), K, xi, D, rvecs, tvecs,
      cv::omnidir::CALIB_FIX_SKEW | flags,
      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 200, 1e-8), idx);
  // Views cv::omnidir drops (its initialization fails on them) are not
  // in idx; the comparison is only fair on the same views.
  if (idx.total() != views.size()) {
    std::cout << full_key << ": cv::omnidir used " << idx.total() << " of " << views.size()
              << " views\n";
  }
  std::cout << full_key << ": cv::omnidir " << timer.Seconds() << " s\n";
  const Camera camera = FromOpencv(K, xi, D, set);
  cache.emplace(full_key, std::make_pair(camera, *rms));
  return camera;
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

// The focal length at the image centre, which every model has in common: for
// the unified model and double sphere a point near the axis maps to
// f x / ((1 + xi) z) (radtan is the identity there), for Kannala-Brandt
// (cv::fisheye) to f x / z.
double AxialFocal(const Camera& camera, int axis) {
  const Eigen::VectorXd p = camera.Params();
  if (camera.ModelName() == "omni") return p[1 + axis] / (1 + p[0]);
  return p[2 + axis] / (1 + p[0]);
}
Eigen::Vector2d PrincipalPoint(const Camera& camera) {
  const Eigen::VectorXd p = camera.Params();
  return camera.ModelName() == "omni" ? Eigen::Vector2d(p[3], p[4]) : Eigen::Vector2d(p[4], p[5]);
}

// RMS [pixel] on the held-out views, and for Corral and cv::omnidir on
// the training views (poses refitted the same way): the least-squares fit.
struct HeldOut {
  double corral = 0, opencv = 0, opencv_undistorted = 0;
  double corral_fit = 0, opencv_fit = 0;
};

// cv::omnidir with its radtan distortion fixed at 0: the unified model
// without distortion, which double sphere contains for xi <= 1 (alpha = 0).
constexpr int kNoDistortion = cv::omnidir::CALIB_FIX_K1 | cv::omnidir::CALIB_FIX_K2 |
                              cv::omnidir::CALIB_FIX_P1 | cv::omnidir::CALIB_FIX_P2;

// 3-fold cross-validation: views v with v % 3 == fold are held out.
HeldOut CrossValidate(const std::vector<TargetView>& views, const Set& set,
                      CalibrationModel model) {
  double ss[5] = {0, 0, 0, 0, 0};
  int n[5] = {0, 0, 0, 0, 0};
  constexpr int kFolds = 3;
  for (int fold = 0; fold < kFolds; ++fold) {
    std::vector<TargetView> train, test;
    for (size_t v = 0; v < views.size(); ++v)
      (v % kFolds == size_t(fold) ? test : train).push_back(views[v]);
    const CalibrationResult r = Calibrate(train, Options(set, model));
    EXPECT_TRUE(r.success) << r.error;
    if (!r.success) return {};
    double rms = 0;
    const std::string key = "fold" + std::to_string(fold);
    const Camera opencv = OpencvCalibrate(train, set, 0, key, &rms);
    const Camera undistorted = OpencvCalibrate(train, set, kNoDistortion, key, &rms);
    for (const TargetView& v : test) {
      AddHeldOut(r.camera, v, &ss[0], &n[0]);
      AddHeldOut(opencv, v, &ss[1], &n[1]);
      AddHeldOut(undistorted, v, &ss[2], &n[2]);
    }
    for (const TargetView& v : train) {
      AddHeldOut(r.camera, v, &ss[3], &n[3]);
      AddHeldOut(opencv, v, &ss[4], &n[4]);
    }
  }
  HeldOut h;
  double* out[5] = {&h.corral, &h.opencv, &h.opencv_undistorted, &h.corral_fit, &h.opencv_fit};
  for (int i = 0; i < 5; ++i) *out[i] = std::sqrt(ss[i] / n[i]);
  return h;
}

// The unified model: Corral and cv::omnidir fit the same model, so Corral's
// held-out RMS must be no worse (1% for the different rejection and
// stopping rules). Double
// sphere has 6 parameters to cv::omnidir's 9 and contains its undistorted
// unified model (alpha = 0, xi <= 1): no worse than that one. Prints the
// three, and the fits on the training views.
void ExpectHeldOutNoWorse(const HeldOut& h, CalibrationModel model) {
  std::cout << "held-out RMS " << Name(model) << ": corral " << h.corral << " px, cv::omnidir "
            << h.opencv << " px, cv::omnidir without distortion " << h.opencv_undistorted
            << " px; on the training views: corral " << h.corral_fit << " px, cv::omnidir "
            << h.opencv_fit << " px\n";
  if (model == CalibrationModel::kUnified) {
    EXPECT_LE(h.corral, h.opencv * 1.01);
  } else {
    EXPECT_LE(h.corral, h.opencv_undistorted * 1.01);
  }
}

// The fit on all views, and the same views shuffled give the same parameters.
CalibrationResult CalibrateOrderFree(const std::vector<TargetView>& views, const Set& set,
                                     CalibrationModel model) {
  const CalibrationResult all = Calibrate(views, Options(set, model));
  EXPECT_TRUE(all.success) << all.error;
  if (!all.success) return all;
  std::cout << set.name << " " << Name(model) << ": " << all.FullReport();
  std::vector<TargetView> shuffled = views;
  std::shuffle(shuffled.begin(), shuffled.end(), std::mt19937(7));
  const CalibrationResult again = Calibrate(shuffled, Options(set, model));
  EXPECT_TRUE(again.success) << again.error;
  if (!again.success) return all;
  const Eigen::VectorXd d = again.camera.Params() - all.camera.Params();
  // Parameters a model singularity leaves undetermined (infinite stddev)
  // must still come out the same, to 1e-4 relative.
  for (int i = 0; i < d.size(); ++i) {
    const double p = all.camera.Params()[i];
    EXPECT_LE(std::abs(d[i]), std::isfinite(all.stddev[i]) ? 1e-3 * all.stddev[i]
                                                           : 1e-4 * std::max(1.0, std::abs(p)))
        << i;
  }
  EXPECT_EQ(again.views_used, all.views_used);
  return all;
}

void Report(const std::string& what, double seconds) {
  std::cout << what << ": " << seconds << " s\n";
}

// SOURCE.md: OpenCV's detector (cornerSubPix 11x11) lies within 0.17 px
// (left) and 0.28 px (right) of the XML corners, and suggests 0.3 px. Ours
// measured 0.01-0.09 px mean per image on the left (0.36 px, with corners
// 6.7 px off, before its windows grew with the spacing), 0.02-0.11 px on
// the right. Every third image, to keep the test short.
class FisheyeStereoDetection : public ::testing::TestWithParam<std::string> {};

TEST_P(FisheyeStereoDetection, DetectionFindsThePublishedCorners) {
  const std::string camera = GetParam();
  SKIP_WITHOUT(kJy / (camera + ".xml"));
  const auto published = JyPublishedViews(camera);
  const CalibrationTarget board = JyBoard();
  for (size_t k = 0; k < published.size(); k += 3) {
    const cv::Mat gray =
        cv::imread((kJy / camera / published[k].name).string(), cv::IMREAD_GRAYSCALE);
    const auto corners = DetectCheckerboard(gray, board);
    ASSERT_TRUE(corners) << published[k].name;
    double forward = 0, reverse = 0;
    const size_t n = published[k].corners_px.size();
    ASSERT_EQ(corners->size(), n);
    for (size_t i = 0; i < n; ++i) {
      forward += ((*corners)[i] - published[k].corners_px[i]).norm() / n;
      reverse += ((*corners)[n - 1 - i] - published[k].corners_px[i]).norm() / n;
    }
    EXPECT_LT(std::min(forward, reverse), 0.3) << published[k].name;
    std::cout << camera << "/" << published[k].name << ": mean corner distance "
              << std::min(forward, reverse) << " px\n";
  }
}

INSTANTIATE_TEST_SUITE_P(Cameras, FisheyeStereoDetection, ::testing::Values("left", "right"),
                         [](const auto& info) { return info.param; });

// One camera of the rig with its reference values (SOURCE.md), all from
// cv::fisheye (Kannala-Brandt) with CALIB_FIX_SKEW on the published corners.
struct JyCamera {
  std::string name;  // "left" or "right": the XML file and the image folder
  double fx, fy, cx, cy;
  double rms;  // [pixel], cv::fisheye's
};

// left: the values OpenCV's test_fisheye.cpp asserts (older constants),
// which SOURCE.md's check reproduces to 1e-9. right: SOURCE.md's check, the
// right camera calibrated alone with the same flags (OpenCV asserts the
// right camera only from the stereo fit, K2_correct = (560.395, 561.902,
// 678.972, 380.401), which the rig's constraint pulls 0.7% and 3 px away).
//
// On the right camera all four distortion terms overfit: with them Corral's
// least-squares fit reached 0.3240 px held out to cv::omnidir's 0.3173
// (xi 3.2-4.8 and k2 5.7-48 over the folds, the unified model nearly flat
// along f, xi and k2 on this lens), though it fit the training views
// better. The cross-validated choice of terms (DistortionTerms::kSelect)
// drops p1 and p2 there: 0.3062 px.
const JyCamera kJyLeft{"left", 558.478, 560.507, 620.459, 381.939, 0.263782587133549};
const JyCamera kJyRight{"right", 556.612, 557.652, 680.426, 377.288, 0.28288};

struct JyCase {
  JyCamera camera;
  CalibrationModel model;
};
void PrintTo(const JyCase& c, std::ostream* os) { *os << c.camera.name << " " << Name(c.model); }

class FisheyeStereoModels : public ::testing::TestWithParam<JyCase> {};

TEST_P(FisheyeStereoModels, HeldOutErrorNoWorseThanOpencvAndReferenceValues) {
  const auto& [ref, model] = GetParam();
  SKIP_WITHOUT(kJy / (ref.name + ".xml"));
  const Timer timer;
  const Set set{"jy-" + ref.name, 1280, 800};
  const auto views = JyPublishedViews(ref.name);
  // cv::omnidir builds a dense Jacobian (2 n_corners x 6 n_views): 16 s on
  // all 34 views. The comparison with it uses every other view (17), the
  // reference values Corral's fit on all 34, as SOURCE.md's did.
  std::vector<TargetView> half;
  for (size_t v = 0; v < views.size(); v += 2) half.push_back(views[v]);
  const HeldOut h = CrossValidate(half, set, model);
  ExpectHeldOutNoWorse(h, model);

  const CalibrationResult all = CalibrateOrderFree(views, set, model);
  ASSERT_TRUE(all.success);
  double opencv_rms = 0;
  const Camera opencv = OpencvCalibrate(half, set, 0, "half", &opencv_rms);
  const CalibrationResult corral_half = Calibrate(half, Options(set, model));
  ASSERT_TRUE(corral_half.success) << corral_half.error;
  std::cout << "in-sample RMS on 17 views: corral " << corral_half.rms_px << " px, cv::omnidir "
            << opencv_rms << " px; cv::omnidir " << opencv.Params().transpose() << "\n";
  std::cout << set.name << " " << Name(model) << ": axial focal " << AxialFocal(all.camera, 0)
            << ", " << AxialFocal(all.camera, 1) << ", principal point "
            << PrincipalPoint(all.camera).transpose() << "; cv::fisheye " << ref.fx << ", "
            << ref.fy << ", " << ref.cx << " " << ref.cy << "\n";
  // The reference is a different model: compare the axial focal length and
  // the principal point, which all these models share. The models bend the
  // periphery differently and trade the centre against the distortion
  // terms, so 1% and 5 px; cv::omnidir itself lies within those bounds (its
  // stereo fit in SOURCE.md: 1008.37 / 1.802 = 559.6, cx 617.5 on the left,
  // 1023.20 / 1.8342 = 557.8, cx 676.5 on the right).
  EXPECT_NEAR(AxialFocal(all.camera, 0), ref.fx, 0.01 * ref.fx);
  EXPECT_NEAR(AxialFocal(all.camera, 1), ref.fy, 0.01 * ref.fy);
  EXPECT_NEAR(PrincipalPoint(all.camera)[0], ref.cx, 5);
  EXPECT_NEAR(PrincipalPoint(all.camera)[1], ref.cy, 5);
  // A correct fit of a fisheye model on these corners reaches the KB fit's
  // RMS within 20%.
  EXPECT_LT(all.rms_px, 1.2 * ref.rms);
  EXPECT_EQ(all.views_used, 34);
  Report("test time", timer.Seconds());
}

INSTANTIATE_TEST_SUITE_P(Cameras, FisheyeStereoModels,
                         ::testing::Values(JyCase{kJyLeft, CalibrationModel::kUnified},
                                           JyCase{kJyLeft, CalibrationModel::kDoubleSphere},
                                           JyCase{kJyRight, CalibrationModel::kUnified},
                                           JyCase{kJyRight, CalibrationModel::kDoubleSphere}),
                         [](const auto& info) {
                           return info.param.camera.name + "_" + Name(info.param.model);
                         });

// Kannala-Brandt is the model cv::fisheye fits: Corral's bundle adjustment
// (--model kb) and cv::fisheye::calibrate (CALIB_FIX_SKEW, extrinsics
// recomputed, as SOURCE.md's reference) on the same 34 views of published
// corners must reach the same least-squares fit: the same RMS to 1%, the
// focal lengths and principal point within 3 of Corral's standard
// deviations or 0.1 px, and the same pixel for every ray of the image to
// 0.1 px.
void PrintTo(const JyCamera& c, std::ostream* os) { *os << c.name; }

class FisheyeStereoKannalaBrandt : public ::testing::TestWithParam<JyCamera> {};

TEST_P(FisheyeStereoKannalaBrandt, AgreesWithOpencvFisheyeCalibrate) {
  const JyCamera ref = GetParam();
  SKIP_WITHOUT(kJy / (ref.name + ".xml"));
  const Timer timer;
  const Set set{"jy-" + ref.name, 1280, 800};
  const auto views = JyPublishedViews(ref.name);
  const CalibrationResult r = Calibrate(views, Options(set, CalibrationModel::kKannalaBrandt));
  ASSERT_TRUE(r.success) << r.error;
  std::cout << set.name << " kb: " << r.FullReport();
  std::vector<cv::Mat> object, image;
  ToOpencvPoints(views, &object, &image);
  cv::Matx33d K;
  cv::Vec4d D;
  std::vector<cv::Vec3d> rvecs, tvecs;
  const double opencv_rms = cv::fisheye::calibrate(
      object, image, cv::Size(set.width, set.height), K, D, rvecs, tvecs,
      cv::fisheye::CALIB_RECOMPUTE_EXTRINSIC | cv::fisheye::CALIB_FIX_SKEW,
      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 200, 1e-12));
  KannalaBrandtCamera<double>::Params q;
  q << K(0, 0), K(1, 1), K(0, 2), K(1, 2), D[0], D[1], D[2], D[3];
  const KannalaBrandtCamera<double> opencv(q);
  const Eigen::VectorXd p = r.camera.Params();
  std::cout << "cv::fisheye: RMS " << opencv_rms << " px, " << q.transpose() << "; corral RMS "
            << r.rms_px << " px, " << p.transpose() << "\n";
  EXPECT_EQ(r.views_used, 34);
  EXPECT_NEAR(r.rms_px, opencv_rms, 0.01 * opencv_rms);
  EXPECT_NEAR(opencv_rms, ref.rms, 0.01 * ref.rms);  // SOURCE.md's fit, reproduced
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(p[i], q[i], std::max(0.1, 3 * r.stddev[i])) << ParamNames(r.camera)[i];
  }
  // The same ray, both fits: every pixel of a 16-px grid unprojected by
  // cv::fisheye's parameters, projected by Corral's.
  double worst = 0;
  int n = 0;
  for (int v = 0; v < set.height; v += 16) {
    for (int u = 0; u < set.width; u += 16) {
      Eigen::Vector3d b;
      Eigen::Vector2d back;
      if (!opencv.Unproject({u + 0.5, v + 0.5}, &b)) continue;
      ASSERT_TRUE(r.camera.Project(b, &back));
      worst = std::max(worst, (back - Eigen::Vector2d(u + 0.5, v + 0.5)).norm());
      ++n;
    }
  }
  std::cout << set.name << ": largest pixel difference between the two fits " << worst
            << " px over " << n << " pixels\n";
  EXPECT_EQ(n, (set.width / 16) * (set.height / 16));
  EXPECT_LT(worst, 0.1);
  Report("test time", timer.Seconds());
}

INSTANTIATE_TEST_SUITE_P(Cameras, FisheyeStereoKannalaBrandt, ::testing::Values(kJyLeft, kJyRight),
                         [](const auto& info) { return info.param.name; });

struct UrbanCase {
  int lens;
  CalibrationModel model;
};

class UrbanFisheye : public ::testing::TestWithParam<UrbanCase> {};

TEST_P(UrbanFisheye, DetectCalibrateHeldOutAndReferenceValues) {
  SKIP_WITHOUT(kUrban / "images" / "Fisheye1_1.jpg");
  const Timer timer;
  const auto [lens, model] = GetParam();
  const Set set = lens == 1 ? Set{"Fisheye1", 1032, 778} : Set{"Fisheye2", 748, 480};
  const auto& views = UrbanDetected(lens);
  std::cout << set.name << ": board found in " << views.size() << " images\n";
  // SOURCE.md: OpenCV's findChessboardCornersSB finds 14 of 15 (Fisheye1)
  // and 15 of 16 (Fisheye2).
  ASSERT_GE(views.size(), 12u);
  const HeldOut h = CrossValidate(views, set, model);
  ExpectHeldOutNoWorse(h, model);

  const CalibrationResult all = CalibrateOrderFree(views, set, model);
  ASSERT_TRUE(all.success);
  double opencv_rms = 0;
  const Camera opencv = OpencvCalibrate(views, set, 0, "all", &opencv_rms);
  std::cout << "in-sample RMS: corral " << all.rms_px << " px, cv::omnidir " << opencv_rms
            << " px; cv::omnidir " << opencv.Params().transpose() << "\n";
  // SOURCE.md, our check with findChessboardCornersSB corners: cv::fisheye
  // and cv::omnidir fit to RMS 0.384 (Fisheye1) and 0.305-0.308 px
  // (Fisheye2); the axial focal length is 337.2 / 336.7 (Fisheye1) and
  // 209.25 / 209.26 (Fisheye2) for both models (cv::omnidir: 767.48 /
  // 2.2769, 510.29 / 2.4391), the principal point (543.3, 377.5) and
  // (383.7, 240.3). Other corners (ours) and another fit: 1.5% and 3 px.
  const double f[2] = {lens == 1 ? 337.20 : 209.25, lens == 1 ? 336.74 : 209.26};
  const Eigen::Vector2d c =
      lens == 1 ? Eigen::Vector2d(543.33, 377.47) : Eigen::Vector2d(383.74, 240.25);
  EXPECT_NEAR(AxialFocal(all.camera, 0), f[0], 0.015 * f[0]);
  EXPECT_NEAR(AxialFocal(all.camera, 1), f[1], 0.015 * f[1]);
  EXPECT_NEAR(PrincipalPoint(all.camera)[0], c[0], 3);
  EXPECT_NEAR(PrincipalPoint(all.camera)[1], c[1], 3);
  // SOURCE.md's suggested test: RMS below 0.5 px.
  EXPECT_LT(all.rms_px, 0.5);
  Report("test time", timer.Seconds());
}

INSTANTIATE_TEST_SUITE_P(Lenses, UrbanFisheye,
                         ::testing::Values(UrbanCase{1, CalibrationModel::kUnified},
                                           UrbanCase{1, CalibrationModel::kDoubleSphere},
                                           UrbanCase{2, CalibrationModel::kUnified},
                                           UrbanCase{2, CalibrationModel::kDoubleSphere}),
                         [](const auto& info) {
                           return "Fisheye" + std::to_string(info.param.lens) + "_" +
                                  Name(info.param.model);
                         });

}  // namespace
}  // namespace corral

namespace corral {
namespace {

// Camera 0's images of omnidir-multicam-randompattern ("0-<stamp>.jpg", 15)
// matched against the pattern by cv::randpattern::RandomPatternCornerFinder
// (AKAZE features, at least 25 matches per image, SOURCE.md's setting; the
// pattern 800 x 600 units); the images it matches, in name order.
std::vector<TargetView> RandomPatternViews() {
  const fs::path dir = kMulticam / "images_omnidir";
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind("0-", 0) == 0) names.push_back(name);
  }
  std::sort(names.begin(), names.end());
  cv::randpattern::RandomPatternCornerFinder finder(800, 600, 25);
  finder.loadPattern(cv::imread((dir / "pattern_small.jpg").string(), cv::IMREAD_GRAYSCALE));
  std::vector<TargetView> views;
  for (const std::string& name : names) {
    const cv::Mat gray = cv::imread((dir / name).string(), cv::IMREAD_GRAYSCALE);
    TargetView view{name, {}, {}};
    for (const cv::Mat& m : finder.computeObjectImagePointsForSingle(gray)) {
      cv::Mat points;
      m.convertTo(points, CV_64F);
      points = points.reshape(1, static_cast<int>(points.total()));
      for (int i = 0; i < points.rows; ++i) {
        if (points.cols == 2)
          view.corners_px.emplace_back(points.at<double>(i, 0), points.at<double>(i, 1));
        if (points.cols == 3) {
          view.points_in_target.emplace_back(points.at<double>(i, 0), points.at<double>(i, 1),
                                             points.at<double>(i, 2));
        }
      }
    }
    if (view.corners_px.size() >= 25 && view.corners_px.size() == view.points_in_target.size()) {
      views.push_back(std::move(view));
    } else {
      std::cout << name << ": " << view.corners_px.size() << " matches, not used\n";
    }
  }
  return views;
}

// SOURCE.md's reference is one run of cv::multicalib's per-camera omnidir
// initialization (Debian's OpenCV): xi 0.397, K (558.9, 558.8, 415.2,
// 223.9), so the axial focal length f / (1 + xi) is 400.1 and 400.0. The
// unified model trades f against xi along a ridge, so the axial focal
// length (1%) and the principal point (3 px) are compared; the matches carry
// feature-matching outliers, which Corral rejects and cv::omnidir fits.
TEST(RandomPatternCamera0, HeldOutErrorNoWorseThanOpencvAndReferenceValues) {
  SKIP_WITHOUT(kMulticam / "images_omnidir" / "pattern_small.jpg");
  const Timer timer;
  const Set set{"multicam-cam0", 856, 480};
  const std::vector<TargetView> views = RandomPatternViews();
  std::cout << "random-pattern matches in " << views.size() << " images, " << timer.Seconds()
            << " s\n";
  ASSERT_GE(views.size(), 12u);
  const HeldOut h = CrossValidate(views, set, CalibrationModel::kUnified);
  ExpectHeldOutNoWorse(h, CalibrationModel::kUnified);
  const CalibrationResult all = CalibrateOrderFree(views, set, CalibrationModel::kUnified);
  ASSERT_TRUE(all.success);
  std::cout << set.name << ": axial focal " << AxialFocal(all.camera, 0) << ", "
            << AxialFocal(all.camera, 1) << ", principal point "
            << PrincipalPoint(all.camera).transpose() << "\n";
  EXPECT_NEAR(AxialFocal(all.camera, 0), 558.9 / 1.397, 0.01 * 400.1);
  EXPECT_NEAR(AxialFocal(all.camera, 1), 558.8 / 1.397, 0.01 * 400.0);
  EXPECT_NEAR(PrincipalPoint(all.camera)[0], 415.2, 3);
  EXPECT_NEAR(PrincipalPoint(all.camera)[1], 223.9, 3);
  Report("test time", timer.Seconds());
}

}  // namespace
}  // namespace corral
