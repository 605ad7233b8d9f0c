// The calibration's residual and its analytic Jacobians (ReprojectionResidual)
// against Ceres' automatic differentiation of the same residual written
// independently (ceres::AngleAxisRotatePoint, the models' Project on Jets),
// for every camera model at random parameters, poses and target points,
// including rotations near and at zero, where the rotation's coefficients
// switch to their series.
#include <ceres/autodiff_cost_function.h>
#include <ceres/rotation.h>
#include <gtest/gtest.h>

#include <array>
#include <numbers>
#include <random>
#include <string>

#include "corral/calib/calibrate.h"

namespace corral {
namespace {

// Project(R(w) point + t) - corner, w = pose[0..2], t = pose[3..5].
template <template <typename> class Model>
struct AutodiffResidual {
  template <typename T>
  bool operator()(const T* intrinsics, const T* pose, T* residual) const {
    const T point[3] = {T(point_in_target[0]), T(point_in_target[1]), T(point_in_target[2])};
    T p[3];
    ceres::AngleAxisRotatePoint(pose, point, p);
    const Eigen::Matrix<T, 3, 1> point_in_cam(p[0] + pose[3], p[1] + pose[4], p[2] + pose[5]);
    const Model<T> model{
        typename Model<T>::Params(Eigen::Map<const typename Model<T>::Params>(intrinsics))};
    Eigen::Matrix<T, 2, 1> px;
    if (!model.Project(point_in_cam, &px)) return false;
    residual[0] = px[0] - T(corner_px[0]);
    residual[1] = px[1] - T(corner_px[1]);
    return true;
  }

  Eigen::Vector3d point_in_target;
  Eigen::Vector2d corner_px;
};

// Random parameters of each model around a real lens's (the catadioptric
// and fisheye sets' fits), distortion included.
template <template <typename> class Model>
typename Model<double>::Params RandomParams(std::mt19937& rng);

double Uniform(std::mt19937& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

template <>
UnifiedCamera<double>::Params RandomParams<UnifiedCamera>(std::mt19937& rng) {
  UnifiedCamera<double>::Params p;
  p << Uniform(rng, 0.3, 1.6), Uniform(rng, 300, 500), Uniform(rng, 300, 500),
      Uniform(rng, 600, 680), Uniform(rng, 400, 460), Uniform(rng, -0.2, 0.1),
      Uniform(rng, -0.02, 0.05), Uniform(rng, -0.02, 0.02), Uniform(rng, -0.02, 0.02);
  return p;
}

template <>
DoubleSphereCamera<double>::Params RandomParams<DoubleSphereCamera>(std::mt19937& rng) {
  DoubleSphereCamera<double>::Params p;
  p << Uniform(rng, -0.3, 0.6), Uniform(rng, 0.4, 0.7), Uniform(rng, 150, 300),
      Uniform(rng, 150, 300), Uniform(rng, 600, 680), Uniform(rng, 400, 460);
  return p;
}

template <>
KannalaBrandtCamera<double>::Params RandomParams<KannalaBrandtCamera>(std::mt19937& rng) {
  KannalaBrandtCamera<double>::Params p;
  p << Uniform(rng, 150, 300), Uniform(rng, 150, 300), Uniform(rng, 600, 680),
      Uniform(rng, 400, 460), Uniform(rng, -0.05, 0.05), Uniform(rng, -0.02, 0.02),
      Uniform(rng, -0.01, 0.01), Uniform(rng, -0.005, 0.005);
  return p;
}

template <>
EucmCamera<double>::Params RandomParams<EucmCamera>(std::mt19937& rng) {
  EucmCamera<double>::Params p;
  p << Uniform(rng, 0.3, 0.8), Uniform(rng, 0.8, 1.3), Uniform(rng, 150, 300),
      Uniform(rng, 150, 300), Uniform(rng, 600, 680), Uniform(rng, 400, 460);
  return p;
}

template <>
PinholeRadtanCamera<double>::Params RandomParams<PinholeRadtanCamera>(std::mt19937& rng) {
  PinholeRadtanCamera<double>::Params p;
  p << Uniform(rng, 400, 700), Uniform(rng, 400, 700), Uniform(rng, 600, 680),
      Uniform(rng, 400, 460), Uniform(rng, -0.2, 0.1), Uniform(rng, -0.02, 0.05),
      Uniform(rng, -0.005, 0.005), Uniform(rng, -0.005, 0.005);
  return p;
}

// A pose whose rotation angle is `angle` [rad] about a random axis, the
// target 0.3-2 m ahead of the camera and off its axis by up to 1 m.
std::array<double, 6> RandomPose(std::mt19937& rng, double angle) {
  Eigen::Vector3d axis(Uniform(rng, -1, 1), Uniform(rng, -1, 1), Uniform(rng, -1, 1));
  axis.normalize();
  const Eigen::Vector3d w = angle * axis;
  return {w[0], w[1], w[2], Uniform(rng, -1, 1), Uniform(rng, -1, 1), Uniform(rng, 0.3, 2)};
}

// Checks ReprojectionResidual against the autodiff residual at `trials`
// random parameters, poses and points; returns the number of points that
// projected.
template <template <typename> class Model>
int CheckModel(uint32_t seed, int trials) {
  constexpr int N = Model<double>::kNumParams;
  std::mt19937 rng(seed);
  // Angles at zero, below the series' switch (1e-3 rad), at it, and beyond.
  const double angles[] = {0.0, 1e-9, 1e-5, 9.99e-4, 1.001e-3, 0.3, 1.5, 3.0};
  int projected = 0;
  for (int trial = 0; trial < trials; ++trial) {
    const typename Model<double>::Params params = RandomParams<Model>(rng);
    const Camera camera{Model<double>(params), 1280, 960};
    const std::array<double, 6> pose =
        RandomPose(rng, angles[trial % std::size(angles)] * (trial % 16 < 8 ? 1 : -1));
    const Eigen::Vector3d point(Uniform(rng, -0.5, 0.5), Uniform(rng, -0.5, 0.5),
                                trial % 3 ? 0.0 : Uniform(rng, -0.2, 0.2));
    const Eigen::Vector2d corner(Uniform(rng, 0, 1280), Uniform(rng, 0, 960));

    auto* functor = new AutodiffResidual<Model>{point, corner};
    const ceres::AutoDiffCostFunction<AutodiffResidual<Model>, 2, N, 6> autodiff(functor);
    const double* parameters[] = {params.data(), pose.data()};
    double expected[2];
    Eigen::Matrix<double, 2, N, Eigen::RowMajor> expected_d_params;
    Eigen::Matrix<double, 2, 6, Eigen::RowMajor> expected_d_pose;
    double* jacobians[] = {expected_d_params.data(), expected_d_pose.data()};
    const bool expected_ok = autodiff.Evaluate(parameters, expected, jacobians);

    Eigen::Vector2d residual;
    Eigen::MatrixXd d_params;
    Eigen::Matrix<double, 2, 6> d_pose;
    const bool ok =
        ReprojectionResidual(camera, pose, point, corner, &residual, &d_params, &d_pose);
    const std::string where = std::string(Model<double>::kName) + " trial " +
                              std::to_string(trial) + ", angle " + std::to_string(pose[0]);
    EXPECT_EQ(ok, expected_ok) << where;
    if (!ok || !expected_ok) continue;
    ++projected;
    // Values and Jacobians agree to round-off, relative to their size.
    const Eigen::Vector2d want(expected[0], expected[1]);
    EXPECT_LT((residual - want).norm(), 1e-9 * (1 + corner.norm())) << where;
    if (d_params.rows() != 2 || d_params.cols() != N) {
      ADD_FAILURE() << where << ": d_r_d_params is " << d_params.rows() << " x " << d_params.cols();
      continue;
    }
    EXPECT_LT((d_params - expected_d_params).norm(), 1e-9 * (1 + expected_d_params.norm()))
        << where << "\nanalytic\n"
        << d_params << "\nautodiff\n"
        << expected_d_params;
    EXPECT_LT((d_pose - expected_d_pose).norm(), 1e-9 * (1 + expected_d_pose.norm()))
        << where << "\nanalytic\n"
        << d_pose << "\nautodiff\n"
        << expected_d_pose;

    // Without the Jacobians: the same residual.
    Eigen::Vector2d alone;
    EXPECT_TRUE(ReprojectionResidual(camera, pose, point, corner, &alone)) << where;
    EXPECT_EQ(alone, residual) << where;
  }
  return projected;
}

TEST(ReprojectionResidual, UnifiedJacobiansAreAutodiffs) {
  EXPECT_GT(CheckModel<UnifiedCamera>(1, 400), 300);
}

TEST(ReprojectionResidual, DoubleSphereJacobiansAreAutodiffs) {
  EXPECT_GT(CheckModel<DoubleSphereCamera>(2, 400), 300);
}

TEST(ReprojectionResidual, KannalaBrandtJacobiansAreAutodiffs) {
  EXPECT_GT(CheckModel<KannalaBrandtCamera>(3, 400), 300);
}

TEST(ReprojectionResidual, EucmJacobiansAreAutodiffs) {
  EXPECT_GT(CheckModel<EucmCamera>(4, 400), 300);
}

TEST(ReprojectionResidual, PinholeJacobiansAreAutodiffs) {
  EXPECT_GT(CheckModel<PinholeRadtanCamera>(5, 400), 300);
}

// A point behind a pinhole does not project, and nothing is claimed for it.
TEST(ReprojectionResidual, APointThatDoesNotProjectIsRefused) {
  PinholeRadtanCamera<double>::Params p;
  p << 500, 500, 640, 480, 0, 0, 0, 0;
  const Camera camera{PinholeRadtanCamera<double>(p), 1280, 960};
  Eigen::Vector2d residual;
  EXPECT_FALSE(ReprojectionResidual(camera, {0, 0, 0, 0, 0, -1}, Eigen::Vector3d::Zero(),
                                    Eigen::Vector2d(640, 480), &residual));
  // Turned half a turn about x, the same point lies ahead.
  EXPECT_TRUE(ReprojectionResidual(camera, {std::numbers::pi, 0, 0, 0, 0, 1},
                                   Eigen::Vector3d::Zero(), Eigen::Vector2d(640, 480), &residual));
  EXPECT_LT(residual.norm(), 1e-9);
}

}  // namespace
}  // namespace corral
