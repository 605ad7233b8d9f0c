// Intrinsic calibration of an omnidirectional or fisheye camera (unified,
// double sphere, Kannala-Brandt or EUCM model) from views of a planar target: initialization by a
// search over the generalized focal length, Ceres bundle adjustment of the intrinsics and every
// view's target pose with a Huber loss, rejection of outlier corners and views by robust
// statistics, the unified model's distortion terms chosen by cross-validation over the views, and
// standard deviations of the intrinsics from the Gauss-Newton covariance.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "corral/perception/camera_model.h"

namespace corral {

// One image's detected target: corners_px[i] is the image of
// points_in_target[i].
struct TargetView {
  std::string name;
  std::vector<Eigen::Vector2d> corners_px;
  std::vector<Eigen::Vector3d> points_in_target;  // [m], planar: z = 0
};

// The views as OpenCV's calibration functions take them
// (cv::omnidir::calibrate, cv::calibrateCamera): per view an N x 1 CV_64FC3 of
// target points and an N x 1 CV_64FC2 of pixels.
void ToOpencvPoints(const std::vector<TargetView>& views, std::vector<cv::Mat>* object_points,
                    std::vector<cv::Mat>* image_points);

enum class CalibrationModel { kUnified, kDoubleSphere, kKannalaBrandt, kEucm };

// The unified model's radial-tangential terms that are fitted, the others
// held at 0 (as cv::omnidir's CALIB_FIX_K1 ... CALIB_FIX_P2): all four
// (k1 k2 p1 p2), radial (k1 k2), k1 alone, or none. kSelect chooses among
// these nested sets by cross-validation over the views (see Calibrate).
// The other models have no such choice (Kannala-Brandt fits all of k1..k4).
enum class DistortionTerms { kSelect, kAll, kRadial, kK1, kNone };

// "k1 k2 p1 p2", "k1 k2", "k1", "none"; "select" for kSelect.
const char* Name(DistortionTerms terms);

// The names of the camera's parameters in the camchain's order, as the
// reports print them ("xi", "fu", ..., "k4").
std::vector<std::string> ParamNames(const Camera& camera);

struct CalibrationOptions {
  CalibrationModel model = CalibrationModel::kUnified;
  int width = 0;   // image size [pixel]
  int height = 0;  // [pixel]
  // Usable views needed, after rejection. Three views of a planar target
  // determine a pinhole's five intrinsics (Zhang: two constraints per
  // homography), and a fisheye model's xi / alpha / k terms are fixed by the
  // curvature of every view's many corners; a set that leaves them
  // undetermined is refused by the covariance's rank and focal-length tests.
  int min_views = 3;
  int min_corners_per_view = 8;  // inlier corners a view needs to stay in
  // A corner is an outlier when its residual exceeds corner_sigmas robust
  // standard deviations (1.4826 MAD of all residual components). Real
  // corner residuals are heavy-tailed (detector bias on strongly curved
  // boards), so the rule targets gross errors: on the catadioptric set a cut
  // at 3.7 sigma (the 2-D Gaussian 99.9% quantile) dropped 5-10% of genuine
  // edge corners and raised the held-out RMS from 0.42 to 0.52 px.
  double corner_sigmas = 8.0;
  // A view is rejected when its RMS exceeds the median view RMS by
  // view_sigmas robust deviations (1.4826 MAD of the view RMS values) and is
  // more than view_ratio times the median, or when more than
  // max_outlier_fraction of its corners are outliers.
  double view_sigmas = 5.0;
  double view_ratio = 2.0;
  double max_outlier_fraction = 0.2;
  int max_rejection_rounds = 6;
  // The views are degenerate (they do not determine the intrinsics) when the
  // standard deviation of an axial focal length f / (1 + xi) (the scale at
  // the image centre) exceeds this fraction of its value.
  double max_relative_focal_stddev = 0.05;
  DistortionTerms distortion = DistortionTerms::kSelect;
  int selection_folds = 5;  // of the cross-validation that kSelect runs

  bool IsValid(std::string* error) const;
};

struct ViewResult {
  std::string name;
  bool used = false;
  std::string rejection;  // why the view is not used; empty when used
  double rms_px = 0;      // over its inlier corners [pixel]
  int inliers = 0;
  int outliers = 0;
  Eigen::Isometry3d cam_from_target = Eigen::Isometry3d::Identity();
  // Per corner: projection - detection [pixel] (NaN when it does not
  // project), and whether the corner is an inlier.
  std::vector<Eigen::Vector2d> residuals_px;
  std::vector<bool> inlier;
};

// One candidate set of distortion terms of the selection: its
// cross-validated RMS [pixel] over the held-out views' inlier corners.
struct DistortionCandidate {
  DistortionTerms terms = DistortionTerms::kAll;
  double held_out_rms_px = 0;
};

struct CalibrationResult {
  bool success = false;
  std::string error;  // when !success
  Camera camera;
  // Per parameter, in the camchain's order; infinite for parameters that a
  // singularity of the model leaves undetermined (see note), 0 for the
  // distortion terms held at 0.
  Eigen::VectorXd stddev;
  // The parameters' covariance [their units^2], in the camchain's order:
  // the Gauss-Newton inverse over the intrinsics and the used views' poses
  // (the intrinsics' block, the poses marginalized) times sigma_px^2; 0 in
  // the rows and columns of held terms and along a singularity of the model
  // (which leaves the projection unchanged). camera.calibration carries it
  // with rms_px.
  Eigen::MatrixXd covariance;
  // The unified model's distortion terms fitted (kAll for the other models,
  // which have no choice of terms), and with DistortionTerms::kSelect every candidate,
  // from all four terms to none.
  DistortionTerms distortion = DistortionTerms::kAll;
  std::vector<DistortionCandidate> distortion_candidates;
  std::string note;     // a caveat of a successful result; empty when none
  double rms_px = 0;    // over all inlier corners of the used views
  double sigma_px = 0;  // residual standard deviation, sqrt(SSR / (2n - p))
  int views_used = 0;
  int rejection_rounds = 0;
  double initial_gamma = 0;       // the focal length the search chose (xi = 1 units) [pixel]
  std::vector<ViewResult> views;  // input order

  std::string BriefReport() const;
  std::string FullReport() const;
};

// Calibrates the chosen model from the views. Never aborts on bad data: a
// failure (too few views, no initialization, degenerate views whose
// covariance is rank deficient) comes back in result.error. The result does
// not depend on the order of the views (up to round-off).
//
// DistortionTerms::kSelect (the default): after outlier rejection with all
// four terms, each candidate set is refitted with selection_folds folds of
// the used views held out in turn (folds by a content order of the views,
// so independent of their order) and scored by each held-out view's mean
// squared error under its own best pose. The simplest set whose mean
// exceeds the best one's by at most one standard error of the paired
// per-view differences is fitted (the one-standard-error rule). On the
// fisheye lens of opencv-fisheye-stereo-jy (right camera) all four terms
// overfit: xi, k1 and k2 trade along a ridge, and the tangential terms
// raised the held-out RMS from 0.306 to 0.324 px.
CalibrationResult Calibrate(const std::vector<TargetView>& views,
                            const CalibrationOptions& options);

// The residual the calibration minimizes for one target point: the
// camera's image of cam_from_target * point_in_target [m] minus the detected
// corner_px [pixel], with cam_from_target as the bundle adjustment holds a
// view's pose (angle-axis [rad] in pose[0..2], translation [m] in
// pose[3..5]), and its analytic Jacobians over the camera's parameters (2 x
// Params().size(), Kalibr's order) and over the pose (2 x 6); either may be
// null. False where the point does not project.
bool ReprojectionResidual(const Camera& camera, const std::array<double, 6>& pose,
                          const Eigen::Vector3d& point_in_target, const Eigen::Vector2d& corner_px,
                          Eigen::Vector2d* residual_px, Eigen::MatrixXd* d_r_d_params = nullptr,
                          Eigen::Matrix<double, 2, 6>* d_r_d_pose = nullptr);

// The pose of a planar target from unit bearings of its points (linear DLT
// of b x (H [X Y 1]) = 0, then the closest rotation); false when degenerate.
bool TargetPoseFromBearings(const std::vector<Eigen::Vector3d>& bearings,
                            const std::vector<Eigen::Vector3d>& points_in_target,
                            Eigen::Isometry3d* cam_from_target);

// The target pose of a view with the intrinsics held fixed (DLT, then
// least squares on the reprojection error) and its RMS [pixel]: the
// held-out error of a calibration. False when the view does not fit.
bool EstimateTargetPose(const Camera& camera, const TargetView& view,
                        Eigen::Isometry3d* cam_from_target, double* rms_px);

}  // namespace corral
