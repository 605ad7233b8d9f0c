// Tests of the estimator's private residuals (estimation/src/residuals.h):
// every cost shape's analytic Jacobians against automatic differentiation of
// the same equations (B1, B2, M1), written as the templated functor the
// library used before, at random poses and velocities.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <ceres/ceres.h>
#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "residuals.h"

namespace corral {
namespace {

namespace ei = estimation_internal;

template <typename T>
using Vec3T = Eigen::Matrix<T, 3, 1>;

// frame_from_body * p for a planar pose (x, y, theta) lifted to 3D.
template <typename T>
Vec3T<T> InFrame(const T* frame_from_body, const Eigen::Vector3d& p) {
  const T c = ceres::cos(frame_from_body[2]), s = ceres::sin(frame_from_body[2]);
  return Vec3T<T>(c * p.x() - s * p.y() + frame_from_body[0],
                  s * p.x() + c * p.y() + frame_from_body[1], T(p.z()));
}

// frame_from_body^-1 * q.
template <typename T>
Vec3T<T> ToBody(const T* frame_from_body, const Vec3T<T>& q) {
  const T c = ceres::cos(frame_from_body[2]), s = ceres::sin(frame_from_body[2]);
  const T dx = q.x() - frame_from_body[0], dy = q.y() - frame_from_body[1];
  return Vec3T<T>(c * dx + s * dy, -s * dx + c * dy, q.z());
}

// Eq. (B1).
template <typename T>
bool Residual(const ei::BearingModel& m, const T* observer, const T* target, T* r) {
  const Vec3T<T> in_observer = ToBody(observer, InFrame(target, m.point_in_target));
  const Vec3T<T> in_camera = m.camera_from_robot_rotation.cast<T>() * in_observer +
                             m.camera_from_robot_translation.cast<T>();
  const T n = in_camera.norm();
  if (!(n > T(1e-9))) return false;
  Eigen::Map<Eigen::Matrix<T, 2, 1>> residual(r);
  residual = m.whitened_tangent.cast<T>() * (in_camera / n);
  return true;
}

// Eq. (B2).
template <typename T>
bool Residual(const ei::RangeModel& m, const T* observer, const T* target, T* r) {
  const Vec3T<T> c = InFrame(observer, m.camera_in_robot);
  const T dx = target[0] - c.x(), dy = target[1] - c.y();
  const T d2 = dx * dx + dy * dy;
  if (!(d2 > T(1e-12))) return false;
  r[0] = (ceres::sqrt(d2) - T(m.range)) * T(m.weight);
  return true;
}

// Eq. (M1): pose * Exp(-dt * velocity).
template <typename T>
void Earlier(const T* pose, const T* velocity, double dt, T* out) {
  const T th = T(-dt) * velocity[2];
  T a, b;  // sin(th) / th and (1 - cos(th)) / th
  if (ceres::abs(th) < T(1e-4)) {
    a = T(1) - th * th / T(6);
    b = th / T(2) - th * th * th / T(24);
  } else {
    a = ceres::sin(th) / th;
    b = (T(1) - ceres::cos(th)) / th;
  }
  const T ux = T(-dt) * velocity[0], uy = T(-dt) * velocity[1];
  const T dx = a * ux - b * uy, dy = b * ux + a * uy;
  const T c = ceres::cos(pose[2]), s = ceres::sin(pose[2]);
  out[0] = pose[0] + c * dx - s * dy;
  out[1] = pose[1] + s * dx + c * dy;
  out[2] = pose[2] + th;
}

// The oracle: MakeCost's blocks in its order, each end at the observation.
template <class Model>
struct AutoDiffEnds {
  Model model;
  bool observer_pose = true, target_pose = true;
  double dt = 0;

  template <typename T>
  bool operator()(T const* const* block, T* r) const {
    const T identity[3] = {T(0), T(0), T(0)};
    int k = 0;
    auto at_observation = [&](bool has_pose, T* earlier) {
      const T* pose = has_pose ? block[k++] : identity;
      if (!(dt > 0)) return pose;
      Earlier(pose, block[k++], dt, earlier);
      return static_cast<const T*>(earlier);
    };
    T o[3], t[3];
    const T* observer = at_observation(observer_pose, o);
    const T* target = at_observation(target_pose, t);
    return Residual(model, observer, target, r);
  }
};

using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

double Uniform(std::mt19937_64* rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(*rng);
}

ei::BearingModel RandomModel(std::mt19937_64* rng, const ei::BearingModel*) {
  ei::BearingModel m;
  Eigen::Vector4d q;
  for (int k = 0; k < 4; ++k) q(k) = Uniform(rng, -1, 1);
  m.camera_from_robot_rotation = Eigen::Quaterniond(q.normalized()).toRotationMatrix();
  for (int k = 0; k < 3; ++k) m.camera_from_robot_translation(k) = Uniform(rng, -0.5, 0.5);
  m.point_in_target =
      Eigen::Vector3d(Uniform(rng, -0.4, 0.4), Uniform(rng, -0.4, 0.4), Uniform(rng, 0, 0.3));
  // W E^T of a 0.004 rad bearing: entries up to ~250 [1/rad].
  for (int k = 0; k < 6; ++k) m.whitened_tangent(k) = Uniform(rng, -250, 250);
  return m;
}

ei::RangeModel RandomModel(std::mt19937_64* rng, const ei::RangeModel*) {
  ei::RangeModel m;
  m.camera_in_robot =
      Eigen::Vector3d(Uniform(rng, -0.2, 0.2), Uniform(rng, -0.2, 0.2), Uniform(rng, 0.3, 0.5));
  m.range = Uniform(rng, 0.3, 2);
  m.weight = Uniform(rng, 10, 100);
  return m;
}

// For every shape of `Model`'s cost (observer robot i or a pose, target
// robot i or a pose, still or moving) at random blocks: the residuals, and
// each block's analytic Jacobian within 1e-9 (Frobenius, relative) of
// autodiff's, also when Ceres asks for only some blocks' Jacobians.
template <class Model>
void ExpectJacobiansMatchAutoDiff() {
  constexpr int kResiduals = Model::kResiduals;
  std::mt19937_64 rng(7);
  struct Shape {
    bool observer_is_self, target_is_self, moving;
  };
  for (const Shape& shape :
       {Shape{false, false, false}, Shape{true, false, false}, Shape{false, true, false},
        Shape{false, false, true}, Shape{true, false, true}, Shape{false, true, true}}) {
    const std::string name = std::string(shape.observer_is_self ? "self" : "pose") + " -> " +
                             (shape.target_is_self ? "self" : "pose") +
                             (shape.moving ? ", moving" : ", still");
    double worst = 0;
    for (int trial = 0; trial < 200; ++trial) {
      SCOPED_TRACE(name + ", trial " + std::to_string(trial));
      const Model model = RandomModel(&rng, static_cast<const Model*>(nullptr));
      const double dt = shape.moving ? Uniform(&rng, 0.01, 0.5) : 0.0;
      const std::unique_ptr<ceres::CostFunction> analytic =
          ei::MakeCost(model, shape.observer_is_self, shape.target_is_self, dt);
      auto* functor =
          new AutoDiffEnds<Model>{model, !shape.observer_is_self, !shape.target_is_self, dt};
      ceres::DynamicAutoDiffCostFunction<AutoDiffEnds<Model>, 3> oracle(functor);
      const int blocks = !shape.observer_is_self + !shape.target_is_self + (shape.moving ? 2 : 0);
      for (int k = 0; k < blocks; ++k) oracle.AddParameterBlock(3);
      oracle.SetNumResiduals(kResiduals);
      ASSERT_EQ(analytic->num_residuals(), kResiduals);
      ASSERT_EQ(analytic->parameter_block_sizes(), std::vector<int32_t>(blocks, 3));

      // Poses within 2 m, any heading; velocities up to 0.5 m/s and 1 rad/s,
      // a quarter of them turning so slowly that Earlier takes its series.
      std::vector<double> values(3 * blocks);
      const bool slow_turn = trial % 4 == 0;
      int k = 0;
      auto fill = [&](bool pose) {
        double* v = &values[3 * k++];
        if (pose) {
          v[0] = Uniform(&rng, -2, 2), v[1] = Uniform(&rng, -2, 2),
          v[2] = Uniform(&rng, -M_PI, M_PI);
        } else {
          v[0] = Uniform(&rng, -0.5, 0.5), v[1] = Uniform(&rng, -0.5, 0.5);
          v[2] = slow_turn ? Uniform(&rng, -1e-5, 1e-5) : Uniform(&rng, -1, 1);
        }
      };
      if (!shape.observer_is_self) fill(true);
      if (shape.moving) fill(false);
      if (!shape.target_is_self) fill(true);
      if (shape.moving) fill(false);
      std::vector<const double*> parameters;
      for (int b = 0; b < blocks; ++b) parameters.push_back(&values[3 * b]);

      std::vector<double> r_analytic(kResiduals), r_oracle(kResiduals), r_only(kResiduals);
      std::vector<RowMajor> j_analytic(blocks, RowMajor(kResiduals, 3)),
          j_oracle(blocks, RowMajor(kResiduals, 3));
      std::vector<double*> p_analytic, p_oracle;
      for (int b = 0; b < blocks; ++b) {
        p_analytic.push_back(j_analytic[b].data());
        p_oracle.push_back(j_oracle[b].data());
      }
      ASSERT_TRUE(oracle.Evaluate(parameters.data(), r_oracle.data(), p_oracle.data()));
      ASSERT_TRUE(analytic->Evaluate(parameters.data(), r_analytic.data(), p_analytic.data()));
      ASSERT_TRUE(analytic->Evaluate(parameters.data(), r_only.data(), nullptr));
      for (int i = 0; i < kResiduals; ++i) {
        EXPECT_NEAR(r_analytic[i], r_oracle[i], 1e-12 * (1 + std::abs(r_oracle[i])));
        EXPECT_EQ(r_only[i], r_analytic[i]);
      }
      for (int b = 0; b < blocks; ++b) {
        const double error = (j_analytic[b] - j_oracle[b]).norm() / j_oracle[b].norm();
        worst = std::max(worst, error);
        EXPECT_LE(error, 1e-9) << "block " << b << "\nanalytic\n"
                               << j_analytic[b] << "\nautodiff\n"
                               << j_oracle[b];
      }
      // A constant block (Ceres passes no pointer for it) leaves the others.
      const int skipped = trial % blocks;
      std::vector<RowMajor> j_some(blocks, RowMajor::Constant(kResiduals, 3, 1234.5));
      std::vector<double*> p_some;
      for (int b = 0; b < blocks; ++b) p_some.push_back(b == skipped ? nullptr : j_some[b].data());
      ASSERT_TRUE(analytic->Evaluate(parameters.data(), r_only.data(), p_some.data()));
      for (int b = 0; b < blocks; ++b) {
        if (b == skipped) continue;
        EXPECT_EQ(j_some[b], j_analytic[b]) << "block " << b;
      }
    }
    std::printf("[ jacobians ] %s, %s: worst relative error %.2e over 200 trials\n",
                kResiduals == 2 ? "bearing" : "range", name.c_str(), worst);
  }
}

TEST(Residuals, BearingJacobiansMatchAutoDiffForEveryShape) {
  ExpectJacobiansMatchAutoDiff<ei::BearingModel>();
}

TEST(Residuals, RangeJacobiansMatchAutoDiffForEveryShape) {
  ExpectJacobiansMatchAutoDiff<ei::RangeModel>();
}

// The residuals and Jacobians of `cost` at `values` (four blocks of 3).
struct Evaluation {
  std::vector<double> r;
  std::vector<RowMajor> j;
};
Evaluation EvaluateAt(const ceres::CostFunction& cost, const std::vector<double>& values,
                      bool jacobians) {
  Evaluation e{std::vector<double>(cost.num_residuals()),
               std::vector<RowMajor>(4, RowMajor::Zero(cost.num_residuals(), 3))};
  std::vector<const double*> parameters;
  std::vector<double*> p;
  for (int b = 0; b < 4; ++b) {
    parameters.push_back(&values[3 * b]);
    p.push_back(e.j[b].data());
  }
  EXPECT_TRUE(cost.Evaluate(parameters.data(), e.r.data(), jacobians ? p.data() : nullptr));
  return e;
}

// Moving costs that share their ends' memos (a bearing and a range of one
// observer and target at one age) give, bit for bit, what each gives without
// one: whichever of them evaluates first, with or without Jacobians, and when
// a velocity or a pose differs from the memo's in its last bit only.
TEST(Residuals, CostsSharingAnEarlierMemoGiveWhatEachGivesAlone) {
  std::mt19937_64 rng(11);
  const double dt = 0.23;
  for (int trial = 0; trial < 50; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    const ei::BearingModel bearing =
        RandomModel(&rng, static_cast<const ei::BearingModel*>(nullptr));
    const ei::RangeModel range = RandomModel(&rng, static_cast<const ei::RangeModel*>(nullptr));
    auto observer = std::make_shared<ei::EarlierMemo>();
    auto target = std::make_shared<ei::EarlierMemo>();
    const std::unique_ptr<ceres::CostFunction> shared[2] = {
        ei::MakeCost(bearing, false, false, dt, observer, target),
        ei::MakeCost(range, false, false, dt, observer, target)};
    const std::unique_ptr<ceres::CostFunction> alone[2] = {ei::MakeCost(bearing, false, false, dt),
                                                           ei::MakeCost(range, false, false, dt)};
    // Observer pose, its velocity, target pose, its velocity.
    std::vector<double> p(12);
    for (int b = 0; b < 4; ++b) {
      const bool pose = b % 2 == 0;
      p[3 * b] = Uniform(&rng, pose ? -2 : -0.5, pose ? 2 : 0.5);
      p[3 * b + 1] = Uniform(&rng, pose ? -2 : -0.5, pose ? 2 : 0.5);
      p[3 * b + 2] = Uniform(&rng, pose ? -M_PI : -1, pose ? M_PI : 1);
    }
    std::vector<double> q = p;  // one block moved by its last bit
    const int moved = trial % 12;
    q[moved] = std::nextafter(q[moved], 10.0);
    struct Step {
      int cost;
      const std::vector<double>* at;
      bool jacobians;
    };
    for (const Step& step :
         {Step{0, &p, false}, Step{1, &p, true}, Step{0, &p, true}, Step{1, &q, true},
          Step{0, &q, false}, Step{0, &p, true}, Step{1, &p, false}, Step{1, &q, true}}) {
      const Evaluation got = EvaluateAt(*shared[step.cost], *step.at, step.jacobians);
      const Evaluation want = EvaluateAt(*alone[step.cost], *step.at, step.jacobians);
      EXPECT_EQ(got.r, want.r) << "cost " << step.cost << (step.at == &q ? " at q" : " at p");
      for (int b = 0; b < 4; ++b) {
        EXPECT_EQ(got.j[b], want.j[b])
            << "cost " << step.cost << ", block " << b << (step.at == &q ? " at q" : " at p");
      }
    }
  }
}

}  // namespace
}  // namespace corral
