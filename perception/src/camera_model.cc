// The type-erased Camera: dispatch to the model it holds, parameter checks.
#include "corral/perception/camera_model.h"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>
#include <type_traits>

namespace corral {
namespace {

std::string Describe(const char* name, double value) {
  char buf[96];
  std::snprintf(buf, sizeof(buf), "%s = %.17g", name, value);
  return buf;
}

}  // namespace

bool Camera::Project(const Eigen::Vector3d& point_in_cam, Eigen::Vector2d* px) const {
  return std::visit([&](const auto& m) { return m.Project(point_in_cam, px); }, model);
}

bool Camera::Unproject(const Eigen::Vector2d& px, Eigen::Vector3d* bearing) const {
  return std::visit([&](const auto& m) { return m.Unproject(px, bearing); }, model);
}

bool Camera::ProjectWithJacobians(const Eigen::Vector3d& point_in_cam, Eigen::Vector2d* px,
                                  Eigen::Matrix<double, 2, 3>* d_px_d_p,
                                  Eigen::MatrixXd* d_px_d_params) const {
  return std::visit(
      [&](const auto& m) {
        constexpr int n = std::decay_t<decltype(m)>::kNumParams;
        Eigen::Matrix<double, 2, n> d_params;
        if (!m.Project(point_in_cam, px, d_px_d_p, d_px_d_params ? &d_params : nullptr)) {
          return false;
        }
        if (d_px_d_params) *d_px_d_params = d_params;
        return true;
      },
      model);
}

bool CalibrationPixelCovariance(const Camera& camera, const Eigen::Vector3d& point_in_cam,
                                Eigen::Matrix2d* covariance,
                                Eigen::Matrix<double, 2, 3>* d_px_d_p) {
  const Eigen::MatrixXd& sigma = camera.calibration.covariance;
  Eigen::Vector2d px;
  Eigen::MatrixXd d_px_d_params;
  if (!camera.ProjectWithJacobians(point_in_cam, &px, d_px_d_p,
                                   sigma.size() ? &d_px_d_params : nullptr)) {
    return false;
  }
  const double rms =
      camera.calibration.rms_px >= 0 ? camera.calibration.rms_px : kDefaultCalibrationRmsPx;
  *covariance = rms * rms * Eigen::Matrix2d::Identity();
  if (sigma.size()) *covariance += d_px_d_params * sigma * d_px_d_params.transpose();
  return true;
}

bool CalibrationValid(const CameraCalibration& calibration, int num_params, std::string* error) {
  if (!std::isfinite(calibration.rms_px)) {
    *error = "calibration_rms_px: must be finite";
    return false;
  }
  const Eigen::MatrixXd& c = calibration.covariance;
  if (c.size() == 0) return true;
  auto at = [](Eigen::Index i, Eigen::Index j) {
    return "intrinsics_covariance[" + std::to_string(i) + "][" + std::to_string(j) + "]";
  };
  if (c.rows() != num_params || c.cols() != num_params) {
    *error = "intrinsics_covariance: expected " + std::to_string(num_params) + " x " +
             std::to_string(num_params) + " (one row per parameter), got " +
             std::to_string(c.rows()) + " x " + std::to_string(c.cols());
    return false;
  }
  for (Eigen::Index i = 0; i < c.rows(); ++i) {
    for (Eigen::Index j = 0; j < c.cols(); ++j) {
      if (!std::isfinite(c(i, j))) {
        *error = at(i, j) + ": must be finite";
        return false;
      }
    }
    if (c(i, i) < 0) {
      *error = Describe(at(i, i).c_str(), c(i, i)) + ": a variance must be >= 0";
      return false;
    }
  }
  const double tol = 1e-9 * c.diagonal().maxCoeff();
  for (Eigen::Index i = 0; i < c.rows(); ++i) {
    for (Eigen::Index j = i + 1; j < c.cols(); ++j) {
      if (std::abs(c(i, j) - c(j, i)) > tol) {
        *error = Describe(at(i, j).c_str(), c(i, j)) + ", " + Describe(at(j, i).c_str(), c(j, i)) +
                 ": not symmetric";
        return false;
      }
    }
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(c);
  if (eig.info() != Eigen::Success || eig.eigenvalues().minCoeff() < -tol) {
    *error = Describe("intrinsics_covariance: smallest eigenvalue", eig.eigenvalues().minCoeff()) +
             ": not positive semidefinite";
    return false;
  }
  return true;
}

std::string_view Camera::ModelName() const {
  return std::visit([](const auto& m) { return m.kName; }, model);
}

Eigen::VectorXd Camera::Params() const {
  return std::visit([](const auto& m) { return Eigen::VectorXd(m.params()); }, model);
}

bool ParamsValid(const CameraModel& model, std::string* error) {
  const Eigen::VectorXd p =
      std::visit([](const auto& m) { return Eigen::VectorXd(m.params()); }, model);
  if (!p.allFinite()) {
    *error = "parameters must be finite";
    return false;
  }
  int fu = 0;  // index of fu; fv follows
  if (std::holds_alternative<UnifiedCamera<double>>(model)) {
    fu = 1;
    if (!(p[0] >= 0)) {
      *error = Describe("xi", p[0]) + ": must be >= 0";
      return false;
    }
  } else if (std::holds_alternative<DoubleSphereCamera<double>>(model)) {
    fu = 2;
    if (!(p[0] > -1 && p[0] <= 1)) {
      *error = Describe("xi", p[0]) + ": must lie in (-1, 1]";
      return false;
    }
    if (!(p[1] >= 0 && p[1] <= 1)) {
      *error = Describe("alpha", p[1]) + ": must lie in [0, 1]";
      return false;
    }
  } else if (std::holds_alternative<EucmCamera<double>>(model)) {
    fu = 2;
    if (!(p[0] >= 0 && p[0] <= 1)) {
      *error = Describe("alpha", p[0]) + ": must lie in [0, 1]";
      return false;
    }
    if (!(p[1] > 0)) {
      *error = Describe("beta", p[1]) + ": must be > 0";
      return false;
    }
  }
  if (!(p[fu] > 0 && p[fu + 1] > 0)) {
    *error = Describe("fu", p[fu]) + ", " + Describe("fv", p[fu + 1]) + ": must be > 0";
    return false;
  }
  return true;
}

}  // namespace corral
