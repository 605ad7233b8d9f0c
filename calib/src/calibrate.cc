// Omnidirectional intrinsic calibration: focal-length search, Ceres bundle
// adjustment with robust rejection, covariance of the intrinsics.
#include "corral/calib/calibrate.h"

#include <ceres/ceres.h>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <numeric>

namespace corral {
namespace {

constexpr double kMadToSigma = 1.4826;  // sigma of a Gaussian / its median absolute deviation
// Below this reciprocal condition number of the scaled Gauss-Newton matrix
// the views do not determine the intrinsics (an exact degeneracy leaves
// round-off, about 1e-16).
constexpr double kMinReciprocalCondition = 1e-12;
// A null direction of the intrinsics is a singularity of the model when it
// changes the projection by less than this fraction of the camera
// Jacobian's norm (exact singularities leave about 1e-8 at the fit).
constexpr double kSingularTolerance = 1e-5;

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  const size_t n = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + n, v.end());
  if (v.size() % 2) return v[n];
  return 0.5 * (v[n] + *std::max_element(v.begin(), v.begin() + n));
}

// 1.4826 * median |v - median(v)|.
double RobustSigma(const std::vector<double>& v) {
  const double m = Median(v);
  std::vector<double> d;
  for (double x : v) d.push_back(std::abs(x - m));
  return kMadToSigma * Median(d);
}

// A view's pose as Ceres parameters: angle-axis, then translation.
using PoseParams = std::array<double, 6>;

PoseParams ToParams(const Eigen::Isometry3d& pose) {
  PoseParams p;
  const Eigen::AngleAxisd aa(pose.rotation());
  const Eigen::Vector3d w = aa.angle() * aa.axis();
  p = {w[0], w[1], w[2], pose.translation()[0], pose.translation()[1], pose.translation()[2]};
  return p;
}

Eigen::Isometry3d FromParams(const PoseParams& p) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  const Eigen::Vector3d w(p[0], p[1], p[2]);
  if (w.norm() > 0) pose.linear() = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
  pose.translation() = Eigen::Vector3d(p[3], p[4], p[5]);
  return pose;
}

// The rotation R(w) of an angle-axis w [rad] (Rodrigues: R = I + a [w]_x +
// b [w]_x^2, a = sin(t) / t, b = (1 - cos(t)) / t^2, t = |w|) and the left
// Jacobian of SO(3), J_l = I + b [w]_x + c [w]_x^2, c = (t - sin(t)) / t^3,
// which gives d(R x)/dw = -[R x]_x J_l. Below t = 1e-3 the coefficients'
// Taylor series (to t^2; the next terms are below 1e-13 relative) replace
// the quotients, whose differences lose digits there.
class AngleAxisRotation {
 public:
  explicit AngleAxisRotation(const double* w) {
    Eigen::Matrix3d skew;
    skew << 0, -w[2], w[1], w[2], 0, -w[0], -w[1], w[0], 0;
    const double t2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
    double a, b, c;
    if (t2 < 1e-6) {
      a = 1 - t2 / 6;
      b = 0.5 - t2 / 24;
      c = 1.0 / 6 - t2 / 120;
    } else {
      const double t = std::sqrt(t2);
      const double sin_t = std::sin(t), cos_t = std::cos(t);
      a = sin_t / t;
      b = (1 - cos_t) / t2;
      c = (t - sin_t) / (t2 * t);
    }
    const Eigen::Matrix3d skew2 = skew * skew;
    rotation_ = Eigen::Matrix3d::Identity() + a * skew + b * skew2;
    left_jacobian_ = Eigen::Matrix3d::Identity() + b * skew + c * skew2;
  }

  // R x, and d(R x)/dw when d_rx_d_w is not null.
  Eigen::Vector3d Rotate(const Eigen::Vector3d& x, Eigen::Matrix3d* d_rx_d_w) const {
    const Eigen::Vector3d rx = rotation_ * x;
    if (d_rx_d_w) {
      Eigen::Matrix3d skew_rx;
      skew_rx << 0, -rx[2], rx[1], rx[2], 0, -rx[0], -rx[1], rx[0], 0;
      *d_rx_d_w = -skew_rx * left_jacobian_;
    }
    return rx;
  }

 private:
  Eigen::Matrix3d rotation_;
  Eigen::Matrix3d left_jacobian_;
};

// Residual = Project(cam_from_target * point) - corner [pixel], with
// cam_from_target = (rotation, translation) a view's pose (angle-axis, then
// translation, as PoseParams), and its analytic Jacobians over the
// intrinsics (2 x N) and the pose parameters (2 x 6), either may be null;
// false where the point does not project.
template <template <typename> class Model>
bool Reproject(const Model<double>& model, const AngleAxisRotation& rotation,
               const Eigen::Vector3d& translation, const Eigen::Vector3d& point,
               const Eigen::Vector2d& corner, Eigen::Vector2d* residual,
               Eigen::Matrix<double, 2, Model<double>::kNumParams>* d_r_d_intrinsics,
               Eigen::Matrix<double, 2, 6>* d_r_d_pose) {
  Eigen::Matrix3d d_p_d_w;
  const Eigen::Vector3d point_in_cam =
      rotation.Rotate(point, d_r_d_pose ? &d_p_d_w : nullptr) + translation;
  Eigen::Vector2d px;
  Eigen::Matrix<double, 2, 3> d_px_d_p;
  if (!model.Project(point_in_cam, &px, d_r_d_pose ? &d_px_d_p : nullptr, d_r_d_intrinsics)) {
    return false;
  }
  *residual = px - corner;
  if (d_r_d_pose) {
    d_r_d_pose->leftCols<3>() = d_px_d_p * d_p_d_w;
    d_r_d_pose->rightCols<3>() = d_px_d_p;
  }
  return true;
}

// A residual block of the bundle adjustment: Reproject of some corners of
// one view (residuals 2i, 2i + 1 for corner i), the intrinsics and the
// view's pose its two parameter blocks. Without a robust loss all of a
// view's corners form one block (the sum of squares is the same; the
// rotation is built once per view, and Ceres handles 54 times fewer blocks
// on a 6 x 9 board); the Huber loss applies per corner, so with it each
// corner is a block of its own.
template <template <typename> class Model>
class ReprojectionError final : public ceres::CostFunction {
 public:
  static constexpr int N = Model<double>::kNumParams;

  ReprojectionError(std::vector<Eigen::Vector3d> points, std::vector<Eigen::Vector2d> corners)
      : points_(std::move(points)), corners_(std::move(corners)) {
    set_num_residuals(2 * static_cast<int>(points_.size()));
    mutable_parameter_block_sizes()->push_back(N);
    mutable_parameter_block_sizes()->push_back(6);
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const Model<double> model{typename Model<double>::Params(
        Eigen::Map<const typename Model<double>::Params>(parameters[0]))};
    const AngleAxisRotation rotation(parameters[1]);
    const Eigen::Vector3d translation(parameters[1][3], parameters[1][4], parameters[1][5]);
    const int rows = num_residuals();
    const bool intrinsics = jacobians && jacobians[0];
    const bool pose = jacobians && jacobians[1];
    Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, N, Eigen::RowMajor>> d_intrinsics(
        intrinsics ? jacobians[0] : nullptr, rows, N);
    Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::RowMajor>> d_pose(
        pose ? jacobians[1] : nullptr, rows, 6);
    for (size_t i = 0; i < points_.size(); ++i) {
      Eigen::Vector2d r;
      Eigen::Matrix<double, 2, N> d_r_d_intrinsics;
      Eigen::Matrix<double, 2, 6> d_r_d_pose;
      if (!Reproject(model, rotation, translation, points_[i], corners_[i], &r,
                     intrinsics ? &d_r_d_intrinsics : nullptr, pose ? &d_r_d_pose : nullptr)) {
        return false;
      }
      residuals[2 * i] = r[0];
      residuals[2 * i + 1] = r[1];
      if (intrinsics) d_intrinsics.template middleRows<2>(2 * i) = d_r_d_intrinsics;
      if (pose) d_pose.middleRows<2>(2 * i) = d_r_d_pose;
    }
    return true;
  }

 private:
  std::vector<Eigen::Vector3d> points_;   // [m]
  std::vector<Eigen::Vector2d> corners_;  // [pixel]
};

// Adds view's corners (those with inlier[i], all when inlier is null) as
// residual blocks of the intrinsics and the pose: one block per corner with
// a loss, one for the view without.
template <template <typename> class Model>
void AddView(const TargetView& view, const std::vector<bool>* inlier, ceres::LossFunction* loss,
             double* intrinsics, double* pose, ceres::Problem* problem) {
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector2d> corners;
  for (size_t i = 0; i < view.corners_px.size(); ++i) {
    if (inlier && !(*inlier)[i]) continue;
    if (loss) {
      problem->AddResidualBlock(
          new ReprojectionError<Model>({view.points_in_target[i]}, {view.corners_px[i]}), loss,
          intrinsics, pose);
    } else {
      points.push_back(view.points_in_target[i]);
      corners.push_back(view.corners_px[i]);
    }
  }
  if (!points.empty()) {
    problem->AddResidualBlock(new ReprojectionError<Model>(std::move(points), std::move(corners)),
                              nullptr, intrinsics, pose);
  }
}

// Projection residuals of every corner of a view [pixel]; NaN where a corner
// does not project.
template <template <typename> class Model>
std::vector<Eigen::Vector2d> Residuals(const Model<double>& model, const TargetView& view,
                                       const Eigen::Isometry3d& cam_from_target) {
  std::vector<Eigen::Vector2d> r;
  for (size_t i = 0; i < view.corners_px.size(); ++i) {
    Eigen::Vector2d px;
    if (model.Project(cam_from_target * view.points_in_target[i], &px)) {
      r.push_back(px - view.corners_px[i]);
    } else {
      r.push_back(Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN()));
    }
  }
  return r;
}

ceres::Solver::Options SolverOptions() {
  ceres::Solver::Options o;
  o.linear_solver_type = ceres::DENSE_SCHUR;
  o.max_num_iterations = 200;
  o.function_tolerance = 1e-12;
  o.gradient_tolerance = 1e-12;
  o.parameter_tolerance = 1e-12;
  o.num_threads = 1;
  o.logging_type = ceres::SILENT;
  // With bounds on a parameter block (ModelTraits::Bound) Ceres runs a
  // projected line search along every trust-region step; with cubic
  // interpolation its first trial already evaluates the whole Jacobian, on
  // top of the one each accepted step needs. The trust region alone decides
  // the steps here (the bounds still project them): one trial at the full
  // step, its cost only, and no contraction.
  o.line_search_interpolation_type = ceres::BISECTION;
  o.max_num_line_search_step_size_iterations = 1;
  o.max_line_search_step_contraction = 0.5;
  return o;
}

// The refits of the distortion selection compare mean squared errors that
// differ by a percent or more: a relative cost change of 1e-8 is converged.
ceres::Solver::Options SelectionSolverOptions() {
  ceres::Solver::Options o = SolverOptions();
  o.function_tolerance = 1e-8;
  o.parameter_tolerance = 1e-8;
  return o;
}

// Model-specific choices: the parameters at the initial focal length gamma
// (both models reduce to the unified model with xi = 1, no distortion), which
// stay fixed in the first stage, and the bounds.
template <template <typename> class Model>
struct ModelTraits;

template <>
struct ModelTraits<UnifiedCamera> {
  static constexpr int kFocal = 1;  // index of fu
  static Eigen::VectorXd Initial(double gamma, double cx, double cy) {
    Eigen::VectorXd p(9);
    p << 1.0, gamma, gamma, cx, cy, 0, 0, 0, 0;
    return p;
  }
  static std::vector<int> FirstStageFixed() { return {0, 5, 6, 7, 8}; }
  static void Bound(ceres::Problem* problem, double* p) {
    problem->SetParameterLowerBound(p, 0, 0.0);
    problem->SetParameterUpperBound(p, 0, 20.0);
  }
  // The distortion terms held at 0 by each set, simplest last.
  static std::vector<int> Held(DistortionTerms terms) {
    switch (terms) {
      case DistortionTerms::kRadial:
        return {7, 8};
      case DistortionTerms::kK1:
        return {6, 7, 8};
      case DistortionTerms::kNone:
        return {5, 6, 7, 8};
      default:
        return {};
    }
  }
  static constexpr bool kHasDistortion = true;
  static constexpr bool kAxialOverOnePlusXi = true;
};

template <>
struct ModelTraits<DoubleSphereCamera> {
  static constexpr int kFocal = 2;
  // DS with xi = 0, alpha = 1/2 is the unified model with xi = 1 and f = 2 f_ds.
  static Eigen::VectorXd Initial(double gamma, double cx, double cy) {
    Eigen::VectorXd p(6);
    p << 0.0, 0.5, gamma / 2, gamma / 2, cx, cy;
    return p;
  }
  static std::vector<int> FirstStageFixed() { return {0, 1}; }
  static std::vector<int> Held(DistortionTerms) { return {}; }
  static constexpr bool kHasDistortion = false;
  static constexpr bool kAxialOverOnePlusXi = true;
  static void Bound(ceres::Problem* problem, double* p) {
    problem->SetParameterLowerBound(p, 0, -1.0 + 1e-9);
    problem->SetParameterUpperBound(p, 0, 1.0);
    problem->SetParameterLowerBound(p, 1, 0.0);
    problem->SetParameterUpperBound(p, 1, 1.0);
  }
};

template <>
struct ModelTraits<KannalaBrandtCamera> {
  static constexpr int kFocal = 0;
  // Equidistant (k = 0) at the unified model's axial focal length gamma / 2.
  static Eigen::VectorXd Initial(double gamma, double cx, double cy) {
    Eigen::VectorXd p(8);
    p << gamma / 2, gamma / 2, cx, cy, 0, 0, 0, 0;
    return p;
  }
  static std::vector<int> FirstStageFixed() { return {4, 5, 6, 7}; }
  // k1..k4 are all fitted, as Kalibr and cv::fisheye::calibrate do.
  static std::vector<int> Held(DistortionTerms) { return {}; }
  static constexpr bool kHasDistortion = false;
  static constexpr bool kAxialOverOnePlusXi = false;
  static void Bound(ceres::Problem*, double*) {}
};

template <>
struct ModelTraits<EucmCamera> {
  static constexpr int kFocal = 2;
  // EUCM with beta = 1 is the unified model with xi = alpha / (1 - alpha)
  // and f = f_eucm (1 + xi): xi = 1 is alpha = 1/2, f_eucm = gamma / 2.
  static Eigen::VectorXd Initial(double gamma, double cx, double cy) {
    Eigen::VectorXd p(6);
    p << 0.5, 1.0, gamma / 2, gamma / 2, cx, cy;
    return p;
  }
  static std::vector<int> FirstStageFixed() { return {0, 1}; }
  static std::vector<int> Held(DistortionTerms) { return {}; }
  static constexpr bool kHasDistortion = false;
  static constexpr bool kAxialOverOnePlusXi = false;
  static void Bound(ceres::Problem* problem, double* p) {
    problem->SetParameterLowerBound(p, 0, 0.0);
    problem->SetParameterUpperBound(p, 0, 1.0);
    problem->SetParameterLowerBound(p, 1, 1e-9);
  }
};

// The unified camera with xi = 1 and no distortion at focal length gamma:
// the model both searches run in.
UnifiedCamera<double> GammaCamera(double gamma, double cx, double cy) {
  UnifiedCamera<double>::Params p;
  p << 1.0, gamma, gamma, cx, cy, 0, 0, 0, 0;
  return UnifiedCamera<double>(p);
}

// Median reprojection error of a view after the DLT pose from the bearings
// of `camera`; infinity when no pose.
template <typename M>
double ViewScore(const M& camera, const TargetView& view, Eigen::Isometry3d* pose) {
  std::vector<Eigen::Vector3d> bearings;
  std::vector<Eigen::Vector3d> points;
  for (size_t i = 0; i < view.corners_px.size(); ++i) {
    Eigen::Vector3d b;
    if (camera.Unproject(view.corners_px[i], &b)) {
      bearings.push_back(b);
      points.push_back(view.points_in_target[i]);
    }
  }
  if (bearings.size() < 6 || !TargetPoseFromBearings(bearings, points, pose)) {
    return std::numeric_limits<double>::infinity();
  }
  std::vector<double> errors;
  for (size_t i = 0; i < view.corners_px.size(); ++i) {
    Eigen::Vector2d px;
    errors.push_back(camera.Project(*pose * view.points_in_target[i], &px)
                         ? (px - view.corners_px[i]).norm()
                         : std::numeric_limits<double>::infinity());
  }
  return Median(errors);
}

std::string Format(const char* format, double a, double b = 0) {
  char buf[128];
  std::snprintf(buf, sizeof(buf), format, a, b);
  return buf;
}

template <template <typename> class Model>
class Calibrator {
 public:
  static constexpr int N = Model<double>::kNumParams;

  Calibrator(const std::vector<TargetView>& views, const CalibrationOptions& options)
      : views_(views), options_(options), poses_(views.size()) {}

  CalibrationResult Run() {
    CalibrationResult result;
    result.views.resize(views_.size());
    for (size_t v = 0; v < views_.size(); ++v) {
      result.views[v].name = views_[v].name;
      inlier_.emplace_back(views_[v].corners_px.size(), true);
      used_.push_back(true);
    }
    if (!Initialize(&result)) return result;
    if (ModelTraits<Model>::kHasDistortion && options_.distortion != DistortionTerms::kSelect) {
      result.distortion = options_.distortion;
      held_ = ModelTraits<Model>::Held(options_.distortion);
    }
    // Stage 1: xi = 1 (and no distortion) held, focal lengths, centre, poses.
    Solve(true, HuberScale());
    for (int round = 0;; ++round) {
      Solve(false, HuberScale());
      result.rejection_rounds = round;
      if (!Reject(&result) || round + 1 >= options_.max_rejection_rounds) break;
      if (CountUsed() < options_.min_views) break;
    }
    if (CountUsed() < options_.min_views) {
      result.error = "too few usable views: " + std::to_string(CountUsed()) + " of " +
                     std::to_string(views_.size()) + " (need " +
                     std::to_string(options_.min_views) + ")";
      Fill(&result);
      return result;
    }
    if (ModelTraits<Model>::kHasDistortion && options_.distortion == DistortionTerms::kSelect) {
      SelectDistortion(&result);
    }
    // Final: plain least squares on the inliers, so the covariance is that
    // of the estimate reported.
    ceres::Problem problem;
    Build(&problem, false, nullptr);
    ceres::Solver::Summary summary;
    ceres::Solve(SolverOptions(), &problem, &summary);
    Fill(&result);
    const int p = N - static_cast<int>(held_.size()) + 6 * CountUsed();
    const int n = 2 * CountInliers();
    result.sigma_px = std::sqrt(2 * summary.final_cost / std::max(1, n - p));
    Eigen::MatrixXd cov;
    std::vector<bool> singular;
    if (!IntrinsicsCovariance(&cov, &singular)) {
      result.error =
          "degenerate views: the intrinsics are not determined (rank-deficient covariance); "
          "show the target at more distances, tilts and image positions";
      return result;
    }
    result.stddev = (cov.diagonal() * result.sigma_px * result.sigma_px).cwiseSqrt();
    for (int i = 0; i < N; ++i) {
      if (singular[i]) result.stddev[i] = std::numeric_limits<double>::infinity();
    }
    // The covariance of the parameters [their units^2]: J^T J's inverse
    // scaled by the residual variance, what the bearings' uncertainty
    // carries (CalibrationPixelCovariance).
    result.covariance = cov * (result.sigma_px * result.sigma_px);
    result.camera.calibration.rms_px = result.rms_px;
    result.camera.calibration.covariance = result.covariance;
    if (std::count(singular.begin(), singular.end(), true)) {
      result.note =
          "the fit lies on a singularity of the model (double sphere: xi = 0; eucm: alpha = 0), "
          "where parameters trade without changing the projection; their standard deviations "
          "are infinite, the projection is determined";
    }
    // The axial focal length, the scale at the image centre, is what the
    // views must determine: g = f / (1 + xi) for the unified and double
    // sphere models, g = f for Kannala-Brandt and EUCM. On a fisheye lens
    // the unified model's f and xi trade along a ridge (f uncertain to 10%
    // on opencv-fisheye-stereo-jy, g to 0.2%) with the projection fixed.
    const int fu = ModelTraits<Model>::kFocal;
    double relative = 0;
    for (const int f : {fu, fu + 1}) {
      const double xi = ModelTraits<Model>::kAxialOverOnePlusXi ? intrinsics_[0] : 0.0;
      const double g = intrinsics_[f] / (1 + xi);
      Eigen::Matrix<double, N, 1> dg = Eigen::Matrix<double, N, 1>::Zero();
      if (ModelTraits<Model>::kAxialOverOnePlusXi) dg[0] = -g / (1 + xi);
      dg[f] = 1 / (1 + xi);
      const double sigma_g = std::sqrt(dg.dot(cov * dg)) * result.sigma_px;
      relative = std::max(relative, sigma_g / g);
    }
    if (!(relative <= options_.max_relative_focal_stddev)) {
      result.error =
          Format("degenerate views: the focal length is uncertain to %.0f%%", 100 * relative) +
          "; show the target at more distances, tilts and image positions";
      return result;
    }
    result.success = true;
    return result;
  }

 private:
  // The covariance of the intrinsics (in units of sigma^2): the inverse of
  // the Gauss-Newton matrix J^T J of the intrinsics and used poses, with
  // J's columns scaled to unit norm first. The rank test then compares
  // correlations, not units: unscaled (ceres::Covariance), pixels per metre
  // of translation against pixels per unit of k2 put a reciprocal condition
  // number of 3e-15 on the well-determined fisheye fit of
  // opencv-fisheye-stereo-jy and refused it as degenerate.
  //
  // A null direction of J^T J that leaves the camera's projection unchanged
  // everywhere in the image (not only at the views' corners) is a
  // singularity of the parameterization, not of the views: the double
  // sphere model at xi = 0, where the fit of ocamcalib-urban-fisheye
  // Fisheye1 lies. The inverse then leaves it out, the parameters that
  // move along it get an infinite standard deviation (*singular lists
  // them), and functions of the projection such as f / (1 + xi) keep a
  // finite one. False when the views do not determine the projection.
  //
  // The distortion terms held at 0 are known, not estimated: their rows
  // and columns are left out, and their covariance is 0.
  bool IntrinsicsCovariance(Eigen::MatrixXd* cov, std::vector<bool>* singular) {
    ceres::Problem problem;
    Build(&problem, false, nullptr, /*hold=*/false);
    ceres::Problem::EvaluateOptions eo;
    eo.parameter_blocks.push_back(intrinsics_.data());
    for (size_t v = 0; v < views_.size(); ++v) {
      if (used_[v]) eo.parameter_blocks.push_back(poses_[v].data());
    }
    eo.apply_loss_function = false;
    ceres::CRSMatrix crs;
    if (!problem.Evaluate(eo, nullptr, nullptr, nullptr, &crs)) return false;
    const Eigen::Map<const Eigen::SparseMatrix<double, Eigen::RowMajor>> jacobian(
        crs.num_rows, crs.num_cols, static_cast<int>(crs.values.size()), crs.rows.data(),
        crs.cols.data(), crs.values.data());
    std::vector<int> free;  // the estimated columns: free intrinsics, then the poses
    for (int i = 0; i < crs.num_cols; ++i) {
      if (i >= N || std::find(held_.begin(), held_.end(), i) == held_.end()) free.push_back(i);
    }
    const int nf = N - static_cast<int>(held_.size());
    const Eigen::MatrixXd full = Eigen::MatrixXd(jacobian.transpose() * jacobian);
    const Eigen::MatrixXd h = full(free, free);
    const Eigen::VectorXd diag = h.diagonal();
    if (!(diag.minCoeff() > 0)) return false;
    const Eigen::VectorXd s = diag.cwiseSqrt().cwiseInverse();
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(s.asDiagonal() * h * s.asDiagonal());
    if (eig.info() != Eigen::Success) return false;
    const Eigen::VectorXd lambda = eig.eigenvalues();  // increasing
    const Eigen::MatrixXd top = eig.eigenvectors().topRows(nf);
    const std::vector<int> free_intrinsics(free.begin(), free.begin() + nf);
    // The camera's Jacobian over a grid of image points, in scaled units.
    const Eigen::MatrixXd camera =
        CameraJacobian()(Eigen::all, free_intrinsics) * s.head(nf).asDiagonal();
    const double camera_norm = camera.norm();
    Eigen::VectorXd inverse = lambda.cwiseInverse();
    singular->assign(N, false);
    for (int k = 0; k < lambda.size(); ++k) {
      if (lambda[k] > kMinReciprocalCondition * lambda.tail<1>()[0]) break;
      // The projection change along the direction, against that of the
      // intrinsics' part moved alone.
      const Eigen::VectorXd v = top.col(k);
      if (!(v.norm() > 1e-3 && (camera * v).norm() < kSingularTolerance * camera_norm * v.norm())) {
        return false;
      }
      inverse[k] = 0;
      for (int i = 0; i < nf; ++i) {
        (*singular)[free[i]] = (*singular)[free[i]] || std::abs(v[i]) > 1e-3;
      }
    }
    cov->setZero(N, N);
    (*cov)(free_intrinsics, free_intrinsics) = s.head(nf).asDiagonal() * top *
                                               inverse.asDiagonal() * top.transpose() *
                                               s.head(nf).asDiagonal();
    return cov->allFinite();
  }

  // d px / d intrinsics of the current camera at a 16 x 16 grid of pixels
  // over the image (those that unproject), stacked.
  Eigen::MatrixXd CameraJacobian() const {
    const Model<double> model{typename Model<double>::Params(
        Eigen::Map<const typename Model<double>::Params>(intrinsics_.data()))};
    std::vector<Eigen::Matrix<double, 2, N>> rows;
    constexpr int kGrid = 16;
    for (int i = 0; i < kGrid; ++i) {
      for (int j = 0; j < kGrid; ++j) {
        const Eigen::Vector2d px((i + 0.5) * options_.width / kGrid,
                                 (j + 0.5) * options_.height / kGrid);
        Eigen::Vector3d bearing;
        Eigen::Vector2d back;
        Eigen::Matrix<double, 2, N> d;
        if (model.Unproject(px, &bearing) && model.Project(bearing, &back, nullptr, &d)) {
          rows.push_back(d);
        }
      }
    }
    Eigen::MatrixXd out(2 * rows.size(), N);
    for (size_t r = 0; r < rows.size(); ++r) out.middleRows<2>(2 * r) = rows[r];
    return out;
  }

  // Principal point at the image centre; the focal length from a log grid
  // of 64 values over [0.1, 4] x the larger image side, scoring each by the
  // median over views of the median reprojection error after a DLT pose.
  bool Initialize(CalibrationResult* result) {
    const double cx = options_.width / 2.0, cy = options_.height / 2.0;
    const double side = std::max(options_.width, options_.height);
    double best = std::numeric_limits<double>::infinity(), best_gamma = 0;
    constexpr int kSteps = 64;
    for (int i = 0; i < kSteps; ++i) {
      const double gamma = side * 0.1 * std::pow(40.0, i / (kSteps - 1.0));
      const UnifiedCamera<double> camera = GammaCamera(gamma, cx, cy);
      std::vector<double> scores;
      for (const TargetView& view : views_) {
        Eigen::Isometry3d pose;
        scores.push_back(ViewScore(camera, view, &pose));
      }
      const double score = Median(scores);
      if (score < best) {
        best = score;
        best_gamma = gamma;
      }
    }
    if (!std::isfinite(best)) {
      result->error = "initialization failed: no focal length gives target poses";
      return false;
    }
    result->initial_gamma = best_gamma;
    const UnifiedCamera<double> camera = GammaCamera(best_gamma, cx, cy);
    for (size_t v = 0; v < views_.size(); ++v) {
      Eigen::Isometry3d pose;
      if (!std::isfinite(ViewScore(camera, views_[v], &pose))) {
        used_[v] = false;
        result->views[v].rejection = "no initial target pose";
        continue;
      }
      poses_[v] = ToParams(pose);
    }
    const Eigen::VectorXd init = ModelTraits<Model>::Initial(best_gamma, cx, cy);
    std::copy(init.data(), init.data() + N, intrinsics_.begin());
    return true;
  }

  // Adds the inlier corners of the used views; with `loss`, a Huber loss.
  // With `hold`, the held distortion terms stay constant.
  void Build(ceres::Problem* problem, bool first_stage, ceres::LossFunction* loss,
             bool hold = true) {
    problem->AddParameterBlock(intrinsics_.data(), N);
    for (size_t v = 0; v < views_.size(); ++v) {
      if (used_[v]) {
        AddView<Model>(views_[v], &inlier_[v], loss, intrinsics_.data(), poses_[v].data(), problem);
      }
    }
    ModelTraits<Model>::Bound(problem, intrinsics_.data());
    std::vector<int> constant = first_stage ? ModelTraits<Model>::FirstStageFixed() : held_;
    if (first_stage) constant.insert(constant.end(), held_.begin(), held_.end());
    std::sort(constant.begin(), constant.end());
    constant.erase(std::unique(constant.begin(), constant.end()), constant.end());
    if (hold && !constant.empty()) {
      problem->SetManifold(intrinsics_.data(), new ceres::SubsetManifold(N, constant));
    }
  }

  // DistortionTerms::kSelect (see Calibrate): cross-validation over the used
  // views of every set from all four terms to none, refitted from the
  // current solution; sets held_ and the result's record of it.
  void SelectDistortion(CalibrationResult* result) {
    std::vector<size_t> used;
    for (size_t v = 0; v < views_.size(); ++v) {
      if (used_[v]) used.push_back(v);
    }
    // Folds by the views' corners, not their order.
    std::sort(used.begin(), used.end(), [&](size_t a, size_t b) {
      return std::lexicographical_compare(
          views_[a].corners_px.begin(), views_[a].corners_px.end(), views_[b].corners_px.begin(),
          views_[b].corners_px.end(), [](const Eigen::Vector2d& p, const Eigen::Vector2d& q) {
            return p.x() < q.x() || (p.x() == q.x() && p.y() < q.y());
          });
    });
    const int folds = std::min<int>(options_.selection_folds, static_cast<int>(used.size()));
    const std::array<double, N> intrinsics = intrinsics_;
    const std::vector<PoseParams> poses = poses_;
    constexpr DistortionTerms kSets[] = {DistortionTerms::kAll, DistortionTerms::kRadial,
                                         DistortionTerms::kK1, DistortionTerms::kNone};
    // mse[s][k]: held-out mean squared error of used[k] under set s [pixel^2].
    std::vector<std::vector<double>> mse;
    for (const DistortionTerms terms : kSets) {
      held_ = ModelTraits<Model>::Held(terms);
      std::vector<double> e(used.size(), 0.0);
      double ss = 0;
      int n = 0;
      for (int fold = 0; fold < folds; ++fold) {
        intrinsics_ = intrinsics;
        for (const int i : held_) intrinsics_[i] = 0;
        poses_ = poses;
        for (size_t k = fold; k < used.size(); k += folds) used_[used[k]] = false;
        ceres::Problem problem;
        Build(&problem, false, nullptr);
        ceres::Solver::Summary summary;
        ceres::Solve(SelectionSolverOptions(), &problem, &summary);
        for (size_t k = fold; k < used.size(); k += folds) {
          used_[used[k]] = true;
          int corners = 0;
          e[k] = HeldOutSquaredError(used[k], &corners);
          ss += e[k];
          n += corners;
          e[k] /= std::max(1, corners);
        }
      }
      result->distortion_candidates.push_back({terms, std::sqrt(ss / std::max(1, n))});
      mse.push_back(std::move(e));
    }
    intrinsics_ = intrinsics;
    poses_ = poses;
    const auto mean = [](const std::vector<double>& x) {
      return std::accumulate(x.begin(), x.end(), 0.0) / x.size();
    };
    size_t best = 0;
    for (size_t s = 1; s < mse.size(); ++s) {
      if (mean(mse[s]) < mean(mse[best])) best = s;
    }
    size_t chosen = best;
    for (size_t s = mse.size(); s-- > best + 1;) {
      std::vector<double> d(used.size());
      for (size_t k = 0; k < used.size(); ++k) d[k] = mse[s][k] - mse[best][k];
      const double m = mean(d);
      double var = 0;
      for (const double x : d) var += (x - m) * (x - m);
      const double se = std::sqrt(var / std::max<size_t>(1, d.size() - 1) / d.size());
      if (m <= se) {
        chosen = s;
        break;
      }
    }
    result->distortion = kSets[chosen];
    held_ = ModelTraits<Model>::Held(kSets[chosen]);
    for (const int i : held_) intrinsics_[i] = 0;
  }

  // Sum of squared residuals [pixel^2] of view v's inlier corners under the
  // current intrinsics, its pose refitted alone; their count in *corners.
  double HeldOutSquaredError(size_t v, int* corners) {
    ceres::Problem problem;
    AddView<Model>(views_[v], &inlier_[v], nullptr, intrinsics_.data(), poses_[v].data(), &problem);
    problem.SetParameterBlockConstant(intrinsics_.data());
    ceres::Solver::Options o = SelectionSolverOptions();
    o.linear_solver_type = ceres::DENSE_QR;
    ceres::Solver::Summary summary;
    ceres::Solve(o, &problem, &summary);
    *corners = problem.NumResiduals() / 2;
    return 2 * summary.final_cost;
  }

  void Solve(bool first_stage, double huber) {
    ceres::Problem::Options po;
    po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(po);
    ceres::HuberLoss loss(huber);
    Build(&problem, first_stage, &loss);
    ceres::Solver::Summary summary;
    ceres::Solve(SolverOptions(), &problem, &summary);
  }

  // Residual components of all inlier corners of the used views.
  std::vector<double> Components() const {
    const Model<double> model{typename Model<double>::Params(
        Eigen::Map<const typename Model<double>::Params>(intrinsics_.data()))};
    std::vector<double> c;
    for (size_t v = 0; v < views_.size(); ++v) {
      if (!used_[v]) continue;
      const auto r = Residuals(model, views_[v], FromParams(poses_[v]));
      for (size_t i = 0; i < r.size(); ++i) {
        if (inlier_[v][i] && r[i].allFinite()) {
          c.push_back(r[i][0]);
          c.push_back(r[i][1]);
        }
      }
    }
    return c;
  }

  // Huber's 1.345 sigma (95% efficiency under Gaussian noise), sigma from
  // the MAD of the current residuals; at least 0.05 px.
  double HuberScale() const { return std::max(0.05, 1.345 * RobustSigma(Components())); }

  // One round of the rejection rule over all corners of the used views (a
  // corner may come back in). True when anything changed.
  bool Reject(CalibrationResult* result) {
    const Model<double> model{typename Model<double>::Params(
        Eigen::Map<const typename Model<double>::Params>(intrinsics_.data()))};
    const double sigma = RobustSigma(Components());
    const double limit = options_.corner_sigmas * sigma;
    bool changed = false;
    std::vector<double> rms(views_.size(), 0.0);
    std::vector<double> used_rms;
    for (size_t v = 0; v < views_.size(); ++v) {
      if (!used_[v]) continue;
      const auto r = Residuals(model, views_[v], FromParams(poses_[v]));
      double ss = 0;
      int n = 0;
      for (size_t i = 0; i < r.size(); ++i) {
        const bool in = r[i].allFinite() && r[i].norm() <= limit;
        changed |= in != inlier_[v][i];
        inlier_[v][i] = in;
        if (in) {
          ss += r[i].squaredNorm();
          ++n;
        }
      }
      rms[v] = n ? std::sqrt(ss / n) : std::numeric_limits<double>::infinity();
      const int outliers = static_cast<int>(r.size()) - n;
      if (n < options_.min_corners_per_view) {
        Drop(v, "only " + std::to_string(n) + " inlier corners", result);
        changed = true;
      } else if (outliers > options_.max_outlier_fraction * r.size()) {
        Drop(v,
             std::to_string(outliers) + " of " + std::to_string(r.size()) + " corners are outliers",
             result);
        changed = true;
      } else {
        used_rms.push_back(rms[v]);
      }
    }
    const double median = Median(used_rms), spread = RobustSigma(used_rms);
    const double view_limit =
        std::max(median + options_.view_sigmas * spread, options_.view_ratio * median);
    for (size_t v = 0; v < views_.size(); ++v) {
      if (used_[v] && rms[v] > view_limit) {
        Drop(v,
             Format("RMS %.3f px above the limit %.3f px", rms[v], view_limit) +
                 Format(" (median %.3f px)", median),
             result);
        changed = true;
      }
    }
    return changed;
  }

  void Drop(size_t v, const std::string& why, CalibrationResult* result) {
    used_[v] = false;
    result->views[v].rejection = why;
  }

  int CountUsed() const { return static_cast<int>(std::count(used_.begin(), used_.end(), true)); }
  int CountInliers() const {
    int n = 0;
    for (size_t v = 0; v < views_.size(); ++v) {
      if (used_[v]) n += static_cast<int>(std::count(inlier_[v].begin(), inlier_[v].end(), true));
    }
    return n;
  }

  void Fill(CalibrationResult* result) const {
    const typename Model<double>::Params params =
        Eigen::Map<const typename Model<double>::Params>(intrinsics_.data());
    const Model<double> model(params);
    result->camera.model = model;
    result->camera.width = options_.width;
    result->camera.height = options_.height;
    double ss = 0;
    int n = 0;
    for (size_t v = 0; v < views_.size(); ++v) {
      ViewResult& out = result->views[v];
      out.used = used_[v];
      out.cam_from_target = FromParams(poses_[v]);
      out.residuals_px = Residuals(model, views_[v], out.cam_from_target);
      out.inlier = inlier_[v];
      double view_ss = 0;
      out.inliers = out.outliers = 0;
      for (size_t i = 0; i < out.residuals_px.size(); ++i) {
        if (!used_[v]) out.inlier[i] = false;
        if (inlier_[v][i] && out.residuals_px[i].allFinite()) {
          view_ss += out.residuals_px[i].squaredNorm();
          ++out.inliers;
        } else {
          ++out.outliers;
        }
      }
      out.rms_px = out.inliers ? std::sqrt(view_ss / out.inliers) : 0;
      if (used_[v]) {
        ss += view_ss;
        n += out.inliers;
      }
    }
    result->views_used = CountUsed();
    result->rms_px = n ? std::sqrt(ss / n) : 0;
  }

  const std::vector<TargetView>& views_;
  const CalibrationOptions& options_;
  std::array<double, N> intrinsics_{};
  std::vector<PoseParams> poses_;
  std::vector<std::vector<bool>> inlier_;
  std::vector<bool> used_;
  std::vector<int> held_;  // distortion terms held at 0 (DistortionTerms)
};

template <template <typename> class Model>
bool RefinePose(const Model<double>& model, const TargetView& view, Eigen::Isometry3d* pose,
                double* rms_px) {
  PoseParams p = ToParams(*pose);
  std::array<double, Model<double>::kNumParams> intrinsics;
  std::copy(model.params().data(), model.params().data() + intrinsics.size(), intrinsics.begin());
  ceres::Problem problem;
  AddView<Model>(view, nullptr, nullptr, intrinsics.data(), p.data(), &problem);
  problem.SetParameterBlockConstant(intrinsics.data());
  ceres::Solver::Options options = SolverOptions();
  options.linear_solver_type = ceres::DENSE_QR;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  if (!summary.IsSolutionUsable()) return false;
  *pose = FromParams(p);
  *rms_px = std::sqrt(2 * summary.final_cost / view.corners_px.size());
  return std::isfinite(*rms_px);
}

}  // namespace

bool ReprojectionResidual(const Camera& camera, const std::array<double, 6>& pose,
                          const Eigen::Vector3d& point_in_target, const Eigen::Vector2d& corner_px,
                          Eigen::Vector2d* residual_px, Eigen::MatrixXd* d_r_d_params,
                          Eigen::Matrix<double, 2, 6>* d_r_d_pose) {
  return std::visit(
      [&]<template <typename> class Model>(const Model<double>& model) {
        Eigen::Matrix<double, 2, Model<double>::kNumParams> d_params;
        if (!Reproject(model, AngleAxisRotation(pose.data()),
                       Eigen::Vector3d(pose[3], pose[4], pose[5]), point_in_target, corner_px,
                       residual_px, d_r_d_params ? &d_params : nullptr, d_r_d_pose)) {
          return false;
        }
        if (d_r_d_params) *d_r_d_params = d_params;
        return true;
      },
      camera.model);
}

std::vector<std::string> ParamNames(const Camera& camera) {
  const std::string_view name = camera.ModelName();
  if (name == "omni") return {"xi", "fu", "fv", "pu", "pv", "k1", "k2", "p1", "p2"};
  if (name == "ds") return {"xi", "alpha", "fu", "fv", "pu", "pv"};
  if (name == "eucm") return {"alpha", "beta", "fu", "fv", "pu", "pv"};
  if (name == "kb") return {"fu", "fv", "pu", "pv", "k1", "k2", "k3", "k4"};
  return {"fu", "fv", "pu", "pv", "k1", "k2", "p1", "p2"};
}

const char* Name(DistortionTerms terms) {
  switch (terms) {
    case DistortionTerms::kSelect:
      return "select";
    case DistortionTerms::kAll:
      return "k1 k2 p1 p2";
    case DistortionTerms::kRadial:
      return "k1 k2";
    case DistortionTerms::kK1:
      return "k1";
    case DistortionTerms::kNone:
      return "none";
  }
  return "?";
}

bool CalibrationOptions::IsValid(std::string* error) const {
  if (width <= 0 || height <= 0) {
    *error = "image size must be positive";
    return false;
  }
  if (min_views < 3 || min_corners_per_view < 4) {
    *error = "need min_views >= 3 and min_corners_per_view >= 4";
    return false;
  }
  if (!(corner_sigmas > 0 && view_sigmas > 0 && view_ratio >= 1 && max_outlier_fraction > 0 &&
        max_outlier_fraction <= 1 && max_rejection_rounds >= 1 && max_relative_focal_stddev > 0)) {
    *error = "rejection thresholds out of range";
    return false;
  }
  if (selection_folds < 2) {
    *error = "selection_folds must be at least 2";
    return false;
  }
  return true;
}

bool TargetPoseFromBearings(const std::vector<Eigen::Vector3d>& bearings,
                            const std::vector<Eigen::Vector3d>& points_in_target,
                            Eigen::Isometry3d* cam_from_target) {
  const int n = static_cast<int>(bearings.size());
  if (n < 4 || points_in_target.size() != bearings.size()) return false;
  // Normalize the target points: centroid at 0, mean distance sqrt(2).
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& p : points_in_target) mean += p.head<2>();
  mean /= n;
  double dist = 0;
  for (const auto& p : points_in_target) dist += (p.head<2>() - mean).norm();
  if (!(dist > 0)) return false;
  const double s = std::sqrt(2.0) * n / dist;
  Eigen::Matrix3d T;
  T << s, 0, -s * mean[0], 0, s, -s * mean[1], 0, 0, 1;
  Eigen::Matrix<double, Eigen::Dynamic, 9> A(3 * n, 9);
  for (int j = 0; j < n; ++j) {
    const Eigen::Vector3d q =
        T * Eigen::Vector3d(points_in_target[j][0], points_in_target[j][1], 1);
    const Eigen::Vector3d& b = bearings[j];
    // b x (H q) = [b]_x (I3 kron q^T) h, h = H row-major.
    Eigen::Matrix3d skew;
    skew << 0, -b[2], b[1], b[2], 0, -b[0], -b[1], b[0], 0;
    for (int r = 0; r < 3; ++r) {
      for (int k = 0; k < 3; ++k) A.block<1, 3>(3 * j + r, 3 * k) = skew(r, k) * q.transpose();
    }
  }
  // A's singular values and right singular vectors are those of the 9 x 9
  // triangle R of A = QR, whose SVD is the cheap one.
  const Eigen::HouseholderQR<Eigen::Matrix<double, Eigen::Dynamic, 9>> qr(A);
  const Eigen::Matrix<double, 9, 9> triangle =
      qr.matrixQR().topRows<9>().triangularView<Eigen::Upper>();
  const Eigen::JacobiSVD<Eigen::Matrix<double, 9, 9>> svd(triangle, Eigen::ComputeFullV);
  const Eigen::Matrix<double, 9, 1> sv = svd.singularValues();
  if (!(sv[7] > 1e-9 * sv[0])) return false;  // a second null vector: degenerate
  const Eigen::Matrix<double, 9, 1> h = svd.matrixV().col(8);
  Eigen::Matrix3d H = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(h.data()) * T;
  double sign = 0;
  for (int j = 0; j < n; ++j) {
    sign += bearings[j].dot(H * Eigen::Vector3d(points_in_target[j][0], points_in_target[j][1], 1));
  }
  const double scale = 2.0 / (H.col(0).norm() + H.col(1).norm()) * (sign < 0 ? -1 : 1);
  H *= scale;
  Eigen::Matrix3d R;
  R << H.col(0), H.col(1), H.col(0).cross(H.col(1));
  const Eigen::JacobiSVD<Eigen::Matrix3d> rsvd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (rsvd.matrixU() * rsvd.matrixV().transpose()).determinant() < 0 ? -1 : 1;
  cam_from_target->setIdentity();
  cam_from_target->linear() = rsvd.matrixU() * D * rsvd.matrixV().transpose();
  cam_from_target->translation() = H.col(2);
  return cam_from_target->matrix().allFinite();
}

bool EstimateTargetPose(const Camera& camera, const TargetView& view,
                        Eigen::Isometry3d* cam_from_target, double* rms_px) {
  std::vector<Eigen::Vector3d> bearings, points;
  for (size_t i = 0; i < view.corners_px.size(); ++i) {
    Eigen::Vector3d b;
    if (camera.Unproject(view.corners_px[i], &b)) {
      bearings.push_back(b);
      points.push_back(view.points_in_target[i]);
    }
  }
  if (bearings.size() < 6 || !TargetPoseFromBearings(bearings, points, cam_from_target)) {
    return false;
  }
  return std::visit(
      [&](const auto& model) { return RefinePose(model, view, cam_from_target, rms_px); },
      camera.model);
}

void ToOpencvPoints(const std::vector<TargetView>& views, std::vector<cv::Mat>* object_points,
                    std::vector<cv::Mat>* image_points) {
  object_points->clear();
  image_points->clear();
  for (const TargetView& v : views) {
    const int n = static_cast<int>(v.corners_px.size());
    cv::Mat o(n, 1, CV_64FC3), m(n, 1, CV_64FC2);
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d& p = v.points_in_target[i];
      o.at<cv::Vec3d>(i) = cv::Vec3d(p.x(), p.y(), p.z());
      m.at<cv::Vec2d>(i) = cv::Vec2d(v.corners_px[i].x(), v.corners_px[i].y());
    }
    object_points->push_back(o);
    image_points->push_back(m);
  }
}

CalibrationResult Calibrate(const std::vector<TargetView>& views,
                            const CalibrationOptions& options) {
  CalibrationResult result;
  if (!options.IsValid(&result.error)) return result;
  for (const TargetView& v : views) {
    if (v.corners_px.size() != v.points_in_target.size()) {
      result.error = v.name + ": " + std::to_string(v.corners_px.size()) + " corners but " +
                     std::to_string(v.points_in_target.size()) + " target points";
      return result;
    }
  }
  if (static_cast<int>(views.size()) < options.min_views) {
    result.error = "too few views with the target: " + std::to_string(views.size()) + " (need " +
                   std::to_string(options.min_views) + ")";
    return result;
  }
  switch (options.model) {
    case CalibrationModel::kUnified:
      return Calibrator<UnifiedCamera>(views, options).Run();
    case CalibrationModel::kDoubleSphere:
      return Calibrator<DoubleSphereCamera>(views, options).Run();
    case CalibrationModel::kKannalaBrandt:
      return Calibrator<KannalaBrandtCamera>(views, options).Run();
    case CalibrationModel::kEucm:
      return Calibrator<EucmCamera>(views, options).Run();
  }
  result.error = "unknown calibration model";
  return result;
}

std::string CalibrationResult::BriefReport() const {
  if (!success) return "calibration failed: " + error;
  return std::string(camera.ModelName()) + ": " + std::to_string(views_used) + " of " +
         std::to_string(views.size()) + " views used, " + Format("RMS %.4f px", rms_px);
}

std::string CalibrationResult::FullReport() const {
  std::string out = BriefReport() + "\n";
  if (success && !note.empty()) out += "  note: " + note + "\n";
  if (success && camera.ModelName() == "omni") {
    out += std::string("  distortion terms: ") + Name(distortion);
    for (size_t i = 0; i < distortion_candidates.size(); ++i) {
      out += i ? ", " : " (cross-validated RMS: ";
      out += Name(distortion_candidates[i].terms);
      out += Format(" %.4f px", distortion_candidates[i].held_out_rms_px);
    }
    out += distortion_candidates.empty() ? "\n" : ")\n";
  }
  if (success) {
    const std::vector<std::string> names = ParamNames(camera);
    const Eigen::VectorXd p = camera.Params();
    for (int i = 0; i < p.size(); ++i) {
      char line[128];
      std::snprintf(line, sizeof(line), "  %-6s %14.6f +- %.6f\n", names[i].c_str(), p[i],
                    stddev[i]);
      out += line;
    }
  }
  for (const ViewResult& v : views) {
    char line[256];
    if (v.used) {
      std::snprintf(line, sizeof(line), "  %-24s used      RMS %.4f px, %d corners (%d outliers)\n",
                    v.name.c_str(), v.rms_px, v.inliers, v.outliers);
    } else {
      std::snprintf(line, sizeof(line), "  %-24s rejected  %s\n", v.name.c_str(),
                    v.rejection.c_str());
    }
    out += line;
  }
  return out;
}

}  // namespace corral
