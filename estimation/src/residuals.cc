// The estimator's residuals (eqs. B1, B2, M1) with hand-derived Jacobians:
// they replaced ceres::AutoDiffCostFunction, whose 6- to 12-wide jets were
// the largest part of TeamEstimator::Update (tests/estimation/residuals_test
// holds the autodiff functor as the oracle).
#include "residuals.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <utility>

#include <glog/logging.h>

namespace corral::estimation_internal {

// With q = robot_i_from_target * p and in_observer = robot_i_from_observer^-1
// * q, both planar (R the rotation by theta, z unchanged):
//   d in_observer / d observer = [-R_o^T | (y, -x) of in_observer]
//   d in_observer / d target   = R_o^T [I | (-(q_y - t_y), q_x - t_x)]
// and for u = c / |c|, c = in_camera: d u / d c = (I - u u^T) / |c|.
bool BearingModel::Evaluate(const double* robot_i_from_observer, const double* robot_i_from_target,
                            double* r, Jacobian* d_r_d_observer, Jacobian* d_r_d_target) const {
  const double* o = robot_i_from_observer;
  const double* t = robot_i_from_target;
  const Eigen::Vector3d& p = point_in_target;
  const double ct = std::cos(t[2]), st = std::sin(t[2]);
  const double qx = ct * p.x() - st * p.y() + t[0], qy = st * p.x() + ct * p.y() + t[1];
  const double co = std::cos(o[2]), so = std::sin(o[2]);
  const double dx = qx - o[0], dy = qy - o[1];
  const Eigen::Vector3d in_observer(co * dx + so * dy, -so * dx + co * dy, p.z());
  const Eigen::Vector3d in_camera =
      camera_from_robot_rotation * in_observer + camera_from_robot_translation;
  const double n = in_camera.norm();
  if (!(n > 1e-9)) return false;
  const Eigen::Vector3d u = in_camera / n;
  Eigen::Map<Eigen::Vector2d> residual(r);
  residual = whitened_tangent * u;
  if (!d_r_d_observer && !d_r_d_target) return true;

  const Eigen::Matrix<double, 2, 3> d_r_d_in_observer =
      (whitened_tangent - residual * u.transpose()) * camera_from_robot_rotation / n;
  // d r / d q_xy = d r / d in_observer * R_o^T.
  const Eigen::Vector2d d_r_d_qx = co * d_r_d_in_observer.col(0) - so * d_r_d_in_observer.col(1);
  const Eigen::Vector2d d_r_d_qy = so * d_r_d_in_observer.col(0) + co * d_r_d_in_observer.col(1);
  if (d_r_d_observer) {
    d_r_d_observer->col(0) = -d_r_d_qx;
    d_r_d_observer->col(1) = -d_r_d_qy;
    d_r_d_observer->col(2) =
        in_observer.y() * d_r_d_in_observer.col(0) - in_observer.x() * d_r_d_in_observer.col(1);
  }
  if (d_r_d_target) {
    d_r_d_target->col(0) = d_r_d_qx;
    d_r_d_target->col(1) = d_r_d_qy;
    d_r_d_target->col(2) = (t[1] - qy) * d_r_d_qx + (qx - t[0]) * d_r_d_qy;
  }
  return true;
}

// With c the camera centre in robot i's frame and g = weight (t - c)_xy / d:
// d r / d target = (g, 0), d r / d observer = -g^T [I | (-(c_y - o_y), c_x - o_x)].
bool RangeModel::Evaluate(const double* robot_i_from_observer, const double* robot_i_from_target,
                          double* r, Jacobian* d_r_d_observer, Jacobian* d_r_d_target) const {
  const double* o = robot_i_from_observer;
  const double* t = robot_i_from_target;
  const double co = std::cos(o[2]), so = std::sin(o[2]);
  const double cx = co * camera_in_robot.x() - so * camera_in_robot.y() + o[0];
  const double cy = so * camera_in_robot.x() + co * camera_in_robot.y() + o[1];
  const double dx = t[0] - cx, dy = t[1] - cy;
  const double d2 = dx * dx + dy * dy;
  if (!(d2 > 1e-12)) return false;
  const double d = std::sqrt(d2);
  r[0] = (d - range) * weight;
  const double gx = weight * dx / d, gy = weight * dy / d;
  if (d_r_d_observer) *d_r_d_observer << -gx, -gy, gx * (cy - o[1]) - gy * (cx - o[0]);
  if (d_r_d_target) *d_r_d_target << gx, gy, 0;
  return true;
}

// out_xy = pose_xy + R(pose_theta) V(th) u, out_theta = pose_theta + th, with
// th = -dt omega, u = -dt (vx, vy) and V = [a -b; b a], a = sin(th) / th,
// b = (1 - cos(th)) / th (their series near th = 0, differentiated as such).
void Earlier(const double* pose, const double* velocity, double dt, double* out,
             Eigen::Matrix3d* d_out_d_pose, Eigen::Matrix3d* d_out_d_velocity) {
  const double th = -dt * velocity[2];
  double a, b, d_a, d_b;  // and their derivatives by th
  if (std::abs(th) < 1e-4) {
    a = 1 - th * th / 6;
    b = th / 2 - th * th * th / 24;
    d_a = -th / 3;
    d_b = 0.5 - th * th / 8;
  } else {
    const double c = std::cos(th), s = std::sin(th);
    a = s / th;
    b = (1 - c) / th;
    d_a = (c - a) / th;
    d_b = (s - b) / th;
  }
  const double ux = -dt * velocity[0], uy = -dt * velocity[1];
  const double dx = a * ux - b * uy, dy = b * ux + a * uy;
  const double c = std::cos(pose[2]), s = std::sin(pose[2]);
  out[0] = pose[0] + c * dx - s * dy;
  out[1] = pose[1] + s * dx + c * dy;
  out[2] = pose[2] + th;
  if (d_out_d_pose) *d_out_d_pose << 1, 0, -(s * dx + c * dy), 0, 1, c * dx - s * dy, 0, 0, 1;
  if (d_out_d_velocity) {
    // d (dx, dy) / d velocity, then rotated by R(pose_theta).
    Eigen::Matrix<double, 2, 3> d_d_d_v;
    d_d_d_v << a, -b, d_a * ux - d_b * uy, b, a, d_b * ux + d_a * uy;
    d_d_d_v *= -dt;
    d_out_d_velocity->row(0) = c * d_d_d_v.row(0) - s * d_d_d_v.row(1);
    d_out_d_velocity->row(1) = s * d_d_d_v.row(0) + c * d_d_d_v.row(1);
    d_out_d_velocity->row(2) << 0, 0, -dt;
  }
}

namespace {

// MakeCost's cost function: the chain rule through Earlier when moving.
template <class Model>
class EndsCost final : public ceres::CostFunction {
 public:
  EndsCost(const Model& model, bool observer_pose, bool target_pose, double dt,
           std::shared_ptr<EarlierMemo> observer_memo, std::shared_ptr<EarlierMemo> target_memo)
      : model_(model),
        observer_pose_(observer_pose),
        target_pose_(target_pose),
        dt_(dt),
        observer_memo_(std::move(observer_memo)),
        target_memo_(std::move(target_memo)) {
    set_num_residuals(Model::kResiduals);
    mutable_parameter_block_sizes()->assign(observer_pose + target_pose + (dt > 0 ? 2 : 0), 3);
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    using Jacobian = typename Model::Jacobian;
    const bool moving = dt_ > 0, derivatives = jacobians != nullptr;
    // One end's pose at the observation and where it came from: its blocks
    // (-1: none) and, when moving, Earlier's Jacobians.
    struct End {
      int pose = -1, velocity = -1;
      double at[3] = {0, 0, 0};  // the pose at the observation; robot i: the identity
      Eigen::Matrix3d d_pose, d_velocity;
    };
    int next = 0;
    auto fill = [&](bool has_pose, EarlierMemo* memo, End* e) {
      if (has_pose) e->pose = next++;
      static constexpr double kIdentity[3] = {0, 0, 0};
      const double* pose = has_pose ? parameters[e->pose] : kIdentity;
      if (!moving) {
        if (has_pose) std::copy(pose, pose + 3, e->at);
        return;
      }
      e->velocity = next++;
      const double* velocity = parameters[e->velocity];
      if (memo && memo->valid && (memo->derivatives || !derivatives) &&
          std::memcmp(memo->pose, pose, sizeof(memo->pose)) == 0 &&
          std::memcmp(memo->velocity, velocity, sizeof(memo->velocity)) == 0) {
        std::copy(memo->at, memo->at + 3, e->at);
        if (derivatives) {
          e->d_pose = memo->d_pose;
          e->d_velocity = memo->d_velocity;
        }
        return;
      }
      Earlier(pose, velocity, dt_, e->at, derivatives ? &e->d_pose : nullptr,
              derivatives ? &e->d_velocity : nullptr);
      if (!memo) return;
      memo->valid = true;
      memo->derivatives = derivatives;
      std::copy(pose, pose + 3, memo->pose);
      std::copy(velocity, velocity + 3, memo->velocity);
      std::copy(e->at, e->at + 3, memo->at);
      if (derivatives) {
        memo->d_pose = e->d_pose;
        memo->d_velocity = e->d_velocity;
      }
    };
    End observer, target;
    fill(observer_pose_, observer_memo_.get(), &observer);
    fill(target_pose_, target_memo_.get(), &target);
    Jacobian d_r_d_observer, d_r_d_target;
    if (!model_.Evaluate(observer.at, target.at, residuals, derivatives ? &d_r_d_observer : nullptr,
                         derivatives ? &d_r_d_target : nullptr)) {
      return false;
    }
    if (!derivatives) return true;
    auto chain = [&](const End& e, const Jacobian& d_r_d_at) {
      if (e.pose >= 0 && jacobians[e.pose]) {
        Eigen::Map<Jacobian> j(jacobians[e.pose]);
        if (moving) {
          j = d_r_d_at * e.d_pose;
        } else {
          j = d_r_d_at;
        }
      }
      if (e.velocity >= 0 && jacobians[e.velocity]) {
        Eigen::Map<Jacobian> j(jacobians[e.velocity]);
        j = d_r_d_at * e.d_velocity;
      }
    };
    chain(observer, d_r_d_observer);
    chain(target, d_r_d_target);
    return true;
  }

 private:
  Model model_;
  bool observer_pose_, target_pose_;
  double dt_;  // [s]
  std::shared_ptr<EarlierMemo> observer_memo_, target_memo_;
};

template <class Model>
std::unique_ptr<ceres::CostFunction> MakeEnds(const Model& model, bool observer_is_self,
                                              bool target_is_self, double dt,
                                              std::shared_ptr<EarlierMemo> observer_memo,
                                              std::shared_ptr<EarlierMemo> target_memo) {
  CHECK(!(observer_is_self && target_is_self)) << "MakeCost: robot i at both ends";
  return std::make_unique<EndsCost<Model>>(model, !observer_is_self, !target_is_self, dt,
                                           std::move(observer_memo), std::move(target_memo));
}

}  // namespace

std::unique_ptr<ceres::CostFunction> MakeCost(const BearingModel& model, bool observer_is_self,
                                              bool target_is_self, double dt,
                                              std::shared_ptr<EarlierMemo> observer_memo,
                                              std::shared_ptr<EarlierMemo> target_memo) {
  return MakeEnds(model, observer_is_self, target_is_self, dt, std::move(observer_memo),
                  std::move(target_memo));
}

std::unique_ptr<ceres::CostFunction> MakeCost(const RangeModel& model, bool observer_is_self,
                                              bool target_is_self, double dt,
                                              std::shared_ptr<EarlierMemo> observer_memo,
                                              std::shared_ptr<EarlierMemo> target_memo) {
  return MakeEnds(model, observer_is_self, target_is_self, dt, std::move(observer_memo),
                  std::move(target_memo));
}

}  // namespace corral::estimation_internal
