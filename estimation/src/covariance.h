// Private to corral_estimation: the pose blocks' covariance of a solved
// problem (the estimator's replacement for ceres::Covariance).
#pragma once

#include <map>
#include <vector>

#include <ceres/problem.h>
#include <Eigen/Core>

namespace corral::estimation_internal {

// The ambient 3x3 covariance of each of `blocks`, every parameter block of
// `problem` (size 3): (J^T J)^-1 in the tangent space at the solution, by one
// eigen decomposition, lifted by each block's manifold's plus Jacobian P as
// P C P^T. False when J^T J is rank deficient: lambda_min / lambda_max below
// 1e-14, ceres::Covariance's DENSE_SVD test. One decomposition of the small
// dense J^T J is cheaper than ceres::Covariance's SVD of J, with the same
// result.
bool BlockCovariances(ceres::Problem* problem, const std::vector<double*>& blocks,
                      std::map<const double*, Eigen::Matrix3d>* covariance);

}  // namespace corral::estimation_internal
