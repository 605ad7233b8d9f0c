// Private to corral_estimation: the estimator's bearing and range residuals
// (eqs. B1, B2) between an observer and a target, optionally moved back to
// the observation's stamp (eq. M1), as Ceres cost functions with analytic
// Jacobians. estimator.cc explains the equations.
#pragma once

#include <memory>

#include <ceres/cost_function.h>
#include <Eigen/Core>

namespace corral::estimation_internal {

// Eq. (B1): r = W E^T normalize(camera_from_robot_o * robot_o_from_robot_i *
// robot_i_from_target * point_in_target), 2 residuals [whitened rad].
struct BearingModel {
  static constexpr int kResiduals = 2;
  using Jacobian = Eigen::Matrix<double, kResiduals, 3, Eigen::RowMajor>;
  Eigen::Matrix3d camera_from_robot_rotation;
  Eigen::Vector3d camera_from_robot_translation;  // [m]
  Eigen::Vector3d point_in_target;                // [m]
  Eigen::Matrix<double, 2, 3> whitened_tangent;   // W E^T

  // r at the planar poses robot_i_from_observer and robot_i_from_target
  // (x [m], y [m], theta [rad]), and its Jacobians with respect to them;
  // false when the point is at the camera centre.
  bool Evaluate(const double* robot_i_from_observer, const double* robot_i_from_target, double* r,
                Jacobian* d_r_d_observer = nullptr, Jacobian* d_r_d_target = nullptr) const;
};

// Eq. (B2): r = (|c_o,xy - t_xy| - range) * weight, 1 residual [whitened m].
struct RangeModel {
  static constexpr int kResiduals = 1;
  using Jacobian = Eigen::Matrix<double, kResiduals, 3, Eigen::RowMajor>;
  Eigen::Vector3d camera_in_robot;  // [m]
  double range = 0;                 // [m]
  double weight = 1;                // 1 / sigma [1/m]

  // As BearingModel::Evaluate; false when the camera is on the target's axis.
  bool Evaluate(const double* robot_i_from_observer, const double* robot_i_from_target, double* r,
                Jacobian* d_r_d_observer = nullptr, Jacobian* d_r_d_target = nullptr) const;
};

// Eq. (M1): the pose dt [s] before the reference stamp of an entity whose
// pose there is `pose` (x, y, theta) and whose body velocity (vx, vy, omega)
// is constant: pose * Exp(-dt * velocity), with its Jacobians.
void Earlier(const double* pose, const double* velocity, double dt, double* out,
             Eigen::Matrix3d* d_out_d_pose = nullptr, Eigen::Matrix3d* d_out_d_velocity = nullptr);

// Earlier's last result for one entity at one dt, shared by the costs of all
// of its observations of that age: Ceres evaluates every residual block at
// one point in turn, so all but the first of them find it here. Kept with
// the exact bits of the pose and velocity it came from, and used only for
// the same bits, so a cost gives what Earlier itself would.
struct EarlierMemo {
  bool valid = false;
  bool derivatives = false;  // d_pose and d_velocity hold Earlier's Jacobians
  double pose[3], velocity[3];
  double at[3];
  Eigen::Matrix3d d_pose, d_velocity;
};

// The cost of `model` between an observer and a target, each a pose block or
// robot i's identity pose (the only constant one), at an observation dt [s]
// old: with dt > 0 each end's pose is followed by its entity's velocity
// block, robot i's too (eq. M1). Blocks (each of size 3): the observer's pose
// unless it is robot i, its velocity if moving, the target's pose unless it
// is robot i, its velocity if moving. Not both ends robot i. With dt > 0,
// each end's memo (optional) is that entity's at this dt, shared with its
// other costs of this dt and used by one thread at a time.
std::unique_ptr<ceres::CostFunction> MakeCost(const BearingModel& model, bool observer_is_self,
                                              bool target_is_self, double dt,
                                              std::shared_ptr<EarlierMemo> observer_memo = nullptr,
                                              std::shared_ptr<EarlierMemo> target_memo = nullptr);
std::unique_ptr<ceres::CostFunction> MakeCost(const RangeModel& model, bool observer_is_self,
                                              bool target_is_self, double dt,
                                              std::shared_ptr<EarlierMemo> observer_memo = nullptr,
                                              std::shared_ptr<EarlierMemo> target_memo = nullptr);

}  // namespace corral::estimation_internal
