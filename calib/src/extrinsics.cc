// Mount height and yaw of a down-looking camera by Ceres least squares.
#include "corral/calib/extrinsics.h"

#include <ceres/ceres.h>

#include <cmath>
#include <limits>
#include <numbers>

#include "corral/perception/mount.h"

namespace corral {
namespace {

// The reprojection error of one corner; parameters (height [m], yaw [rad]).
struct MountResidual {
  bool operator()(const double* const params, double* residual) const {
    const Eigen::Isometry3d camera_from_robot = DownLookingMount(params[0], params[1]).inverse();
    Eigen::Vector2d px;
    if (!camera->Project(camera_from_robot * point_in_robot, &px)) return false;
    residual[0] = px.x() - corner_px.x();
    residual[1] = px.y() - corner_px.y();
    return true;
  }
  const Camera* camera;
  Eigen::Vector3d point_in_robot;
  Eigen::Vector2d corner_px;
};

// Sum of squared reprojection errors; +inf where a point does not project.
double Cost(const Camera& camera, const std::vector<MountView>& views, double height, double yaw) {
  double cost = 0.0;
  const double p[2] = {height, yaw};
  for (const MountView& v : views) {
    for (size_t i = 0; i < v.corners_px.size(); ++i) {
      double r[2];
      if (!MountResidual{&camera, v.points_in_robot[i], v.corners_px[i]}(p, r)) {
        return std::numeric_limits<double>::infinity();
      }
      cost += r[0] * r[0] + r[1] * r[1];
    }
  }
  return cost;
}

}  // namespace

std::optional<MountEstimate> EstimateMount(const Camera& camera,
                                           const std::vector<MountView>& views,
                                           double initial_height, std::string* error) {
  auto fail = [&](const std::string& why) {
    if (error) *error = why;
    return std::nullopt;
  };
  int n = 0;
  for (const MountView& v : views) {
    if (v.corners_px.size() != v.points_in_robot.size()) return fail("corners and points differ");
    n += static_cast<int>(v.corners_px.size());
  }
  if (n < 4) return fail("needs at least 4 target corners, got " + std::to_string(n));
  // The yaw is the one angle a down-looking camera cannot guess: try 72.
  double params[2] = {initial_height, 0.0};
  double best = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 72; ++k) {
    const double yaw = -std::numbers::pi + 2.0 * std::numbers::pi * k / 72;
    const double c = Cost(camera, views, initial_height, yaw);
    if (c < best) {
      best = c;
      params[1] = yaw;
    }
  }
  if (!std::isfinite(best)) return fail("the target points do not project at any yaw");
  ceres::Problem problem;
  for (const MountView& v : views) {
    for (size_t i = 0; i < v.corners_px.size(); ++i) {
      problem.AddResidualBlock(
          new ceres::NumericDiffCostFunction<MountResidual, ceres::CENTRAL, 2, 2>(
              new MountResidual{&camera, v.points_in_robot[i], v.corners_px[i]}),
          new ceres::HuberLoss(1.0), params);
    }
  }
  ceres::Solver::Options options;
  options.max_num_iterations = 100;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  if (!summary.IsSolutionUsable()) return fail("the fit failed: " + summary.message);
  MountEstimate m;
  m.height = params[0];
  m.yaw = std::remainder(params[1], 2.0 * std::numbers::pi);
  m.corners = n;
  const double cost = Cost(camera, views, params[0], params[1]);
  m.rms_px = std::sqrt(cost / n);
  ceres::Covariance::Options cov_options;
  ceres::Covariance covariance(cov_options);
  const std::vector<std::pair<const double*, const double*>> blocks{{params, params}};
  double c[4];
  if (n > 1 && covariance.Compute(blocks, &problem) &&
      covariance.GetCovarianceBlock(params, params, c)) {
    // Ceres' covariance assumes unit residual variance; scale by the fit's.
    const double sigma2 = cost / std::max(1, 2 * n - 2);
    m.height_stddev = std::sqrt(c[0] * sigma2);
    m.yaw_stddev = std::sqrt(c[3] * sigma2);
  }
  return m;
}

}  // namespace corral
