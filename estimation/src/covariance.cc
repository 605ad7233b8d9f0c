// BlockCovariances: J^T J summed row by row, its inverse by one dense eigen
// decomposition.
#include "covariance.h"

#include <ceres/crs_matrix.h>
#include <ceres/manifold.h>
#include <Eigen/Eigenvalues>

namespace corral::estimation_internal {

bool BlockCovariances(ceres::Problem* problem, const std::vector<double*>& blocks,
                      std::map<const double*, Eigen::Matrix3d>* covariance) {
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = blocks;
  ceres::CRSMatrix crs;
  problem->Evaluate(eo, nullptr, nullptr, nullptr, &crs);
  // J^T J row by row: a row has at most 12 nonzeros (two poses, two
  // velocities), so this costs rows x 12^2, not the dense rows x cols^2.
  Eigen::MatrixXd information = Eigen::MatrixXd::Zero(crs.num_cols, crs.num_cols);
  for (int r = 0; r < crs.num_rows; ++r) {
    for (int a = crs.rows[r]; a < crs.rows[r + 1]; ++a) {
      const double va = crs.values[a];
      for (int b = crs.rows[r]; b < crs.rows[r + 1]; ++b) {
        information(crs.cols[a], crs.cols[b]) += va * crs.values[b];
      }
    }
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(information);
  const Eigen::VectorXd& lambda = eigen.eigenvalues();  // ascending
  if (eigen.info() != Eigen::Success || lambda.size() == 0 ||
      !(lambda(0) >= 1e-14 * lambda(lambda.size() - 1)) || !(lambda(0) > 0)) {
    return false;
  }
  const Eigen::MatrixXd inverse =
      eigen.eigenvectors() * lambda.cwiseInverse().asDiagonal() * eigen.eigenvectors().transpose();
  int column = 0;
  for (double* b : blocks) {
    const int tangent = problem->ParameterBlockTangentSize(b);
    Eigen::Matrix<double, 3, Eigen::Dynamic, Eigen::RowMajor> plus(3, tangent);
    if (const ceres::Manifold* m = problem->GetManifold(b)) {
      m->PlusJacobian(b, plus.data());
    } else {
      plus.setIdentity();
    }
    (*covariance)[b] = plus * inverse.block(column, column, tangent, tangent) * plus.transpose();
    column += tangent;
  }
  return true;
}

}  // namespace corral::estimation_internal
