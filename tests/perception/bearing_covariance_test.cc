// The bearing covariance that carries the calibration (detector noise, the
// calibration's RMS residual, the intrinsics' covariance through d px /
// d params) against an independent Monte Carlo oracle, for every camera
// model: intrinsics drawn from their covariance and pixel noise drawn from
// the rest, the pixel unprojected with the nominal intrinsics, the sample
// covariance of the bearings compared with the linearized one.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <random>
#include <string>
#include <vector>

#include "corral/perception/camera_model.h"
#include "corral/perception/tag_detector.h"

namespace corral {
namespace {

struct Case {
  std::string name;
  Camera camera;
  Eigen::VectorXd stddev;  // per parameter, of the covariance drawn from
};

// Every model with published values (camchain_test's cameras) and standard
// deviations of the size real calibrations report: fractions of a pixel for
// the focal lengths and principal point, 1e-3 for xi / alpha / beta, 1e-4
// for distortion coefficients.
std::vector<Case> Cases() {
  std::vector<Case> out;
  UnifiedCamera<double>::Params omni;
  omni << 1.05343, 408.91, 410.49, 630.28, 431.92, -0.00829, 0.01178, 0.00228, -0.00418;
  Eigen::VectorXd s_omni(9);
  s_omni << 2e-3, 0.8, 0.8, 0.4, 0.4, 1e-4, 1e-4, 5e-5, 5e-5;
  out.push_back({"omni", Camera(UnifiedCamera<double>(omni), 1280, 960), s_omni});
  DoubleSphereCamera<double>::Params ds;
  ds << -0.17213, 0.59312, 158.286, 158.274, 254.961, 256.889;
  Eigen::VectorXd s_ds(6);
  s_ds << 2e-3, 1e-3, 0.3, 0.3, 0.3, 0.3;
  out.push_back({"ds", Camera(DoubleSphereCamera<double>(ds), 512, 512), s_ds});
  PinholeRadtanCamera<double>::Params pin;
  pin << 458.654, 457.296, 367.215, 248.375, -0.28340811, 0.07395907, 0.00019359, 1.76187114e-05;
  Eigen::VectorXd s_pin(8);
  s_pin << 0.5, 0.5, 0.4, 0.4, 2e-4, 2e-4, 5e-5, 5e-5;
  out.push_back({"pinhole", Camera(PinholeRadtanCamera<double>(pin), 752, 480), s_pin});
  KannalaBrandtCamera<double>::Params kb;
  kb << 286.60144, 286.46171, 422.27659, 395.22465, -0.0067624, 0.0451703, -0.0435152, 0.0083750;
  Eigen::VectorXd s_kb(8);
  s_kb << 0.3, 0.3, 0.3, 0.3, 2e-4, 2e-4, 1e-4, 5e-5;
  out.push_back({"kb", Camera(KannalaBrandtCamera<double>(kb), 848, 800), s_kb});
  EucmCamera<double>::Params eucm;
  eucm << 0.62911, 1.04181, 191.148, 191.132, 254.959, 256.882;
  Eigen::VectorXd s_eucm(6);
  s_eucm << 1e-3, 2e-3, 0.3, 0.3, 0.3, 0.3;
  out.push_back({"eucm", Camera(EucmCamera<double>(eucm), 512, 512), s_eucm});
  return out;
}

// A covariance with these standard deviations and random correlations.
Eigen::MatrixXd CorrelatedCovariance(const Eigen::VectorXd& stddev, std::mt19937* rng) {
  const int n = static_cast<int>(stddev.size());
  std::normal_distribution<double> g;
  Eigen::MatrixXd a(n, n);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) a(i, j) = g(*rng);
  }
  Eigen::MatrixXd c = a * a.transpose() + n * Eigen::MatrixXd::Identity(n, n);
  const Eigen::VectorXd d = c.diagonal().cwiseSqrt().cwiseInverse();
  c = d.asDiagonal() * c * d.asDiagonal();  // a correlation matrix
  return stddev.asDiagonal() * c * stddev.asDiagonal();
}

// The camera with `params` in place of its own.
Camera WithParams(const Camera& camera, const Eigen::VectorXd& params) {
  Camera out = camera;
  std::visit(
      [&](const auto& m) {
        using M = std::decay_t<decltype(m)>;
        out.model = M(typename M::Params(params));
      },
      camera.model);
  return out;
}

// The pixels where the oracle is run: the principal point's neighbourhood,
// and points toward the edge of the image along both axes and a diagonal.
std::vector<Eigen::Vector2d> Pixels(const Camera& camera) {
  const double w = camera.width, h = camera.height;
  return {{0.5 * w + 3, 0.5 * h - 2},
          {0.85 * w, 0.5 * h},
          {0.5 * w, 0.15 * h},
          {0.2 * w, 0.8 * h},
          {0.7 * w, 0.3 * h}};
}

constexpr double kDetectorSigmaPx = 0.5;
constexpr double kRmsPx = 0.15;

// Camera::ProjectWithJacobians dispatches to the model's analytic d px /
// d params, here checked against central differences through the same
// dispatch.
TEST(BearingCovariance, ParamsJacobianMatchesCentralDifferences) {
  for (const Case& c : Cases()) {
    const Eigen::VectorXd p0 = c.camera.Params();
    for (const Eigen::Vector2d& px0 : Pixels(c.camera)) {
      Eigen::Vector3d b;
      ASSERT_TRUE(c.camera.Unproject(px0, &b)) << c.name;
      Eigen::Vector2d px;
      Eigen::MatrixXd d_px_d_params;
      ASSERT_TRUE(c.camera.ProjectWithJacobians(b, &px, nullptr, &d_px_d_params)) << c.name;
      ASSERT_EQ(d_px_d_params.cols(), p0.size());
      for (int i = 0; i < p0.size(); ++i) {
        const double h = 1e-6 * std::max(1.0, std::abs(p0[i]));
        Eigen::VectorXd plus = p0, minus = p0;
        plus[i] += h;
        minus[i] -= h;
        Eigen::Vector2d a, m;
        ASSERT_TRUE(WithParams(c.camera, plus).Project(b, &a));
        ASSERT_TRUE(WithParams(c.camera, minus).Project(b, &m));
        const Eigen::Vector2d numeric = (a - m) / (2 * h);
        EXPECT_LT((d_px_d_params.col(i) - numeric).norm(), 1e-6 * std::max(1.0, numeric.norm()))
            << c.name << " param " << i << " at " << px0.transpose();
      }
    }
  }
}

// The oracle: a point at bearing b0 whose true intrinsics are k0 + delta
// (delta ~ N(0, Sigma)) is detected at Project_{k0 + delta}(b0) + n (n ~
// N(0, (sigma_d^2 + rms^2) I)) and unprojected with the calibrated k0. The
// sample covariance of those bearings over 20000 draws matches
// DetectionBearingCovariance to within 5% (Frobenius, relative) for every
// model and pixel, and the detector's term alone misses it by more than
// 15% (the calibration's share is what is tested).
TEST(BearingCovariance, MatchesAMonteCarloOfIntrinsicsAndPixelNoise) {
  std::mt19937 rng(20);
  std::normal_distribution<double> g;
  constexpr int kDraws = 20000;
  for (Case c : Cases()) {
    const Eigen::MatrixXd sigma = CorrelatedCovariance(c.stddev, &rng);
    c.camera.calibration.rms_px = kRmsPx;
    c.camera.calibration.covariance = sigma;
    const Eigen::MatrixXd chol = sigma.llt().matrixL();
    const Eigen::VectorXd p0 = c.camera.Params();
    const double pixel_sd = std::hypot(kDetectorSigmaPx, kRmsPx);
    for (const Eigen::Vector2d& px0 : Pixels(c.camera)) {
      Eigen::Vector3d b0;
      ASSERT_TRUE(c.camera.Unproject(px0, &b0)) << c.name;
      std::vector<Eigen::Vector3d> draws;
      for (int k = 0; k < kDraws; ++k) {
        Eigen::VectorXd z(p0.size());
        for (int i = 0; i < z.size(); ++i) z[i] = g(rng);
        Eigen::Vector2d seen;
        if (!WithParams(c.camera, p0 + chol * z).Project(b0, &seen)) continue;
        seen += pixel_sd * Eigen::Vector2d(g(rng), g(rng));
        Eigen::Vector3d b;
        if (c.camera.Unproject(seen, &b)) draws.push_back(b);
      }
      ASSERT_GT(draws.size(), 0.99 * kDraws) << c.name;
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (const Eigen::Vector3d& b : draws) mean += b;
      mean /= static_cast<double>(draws.size());
      Eigen::Matrix3d sample = Eigen::Matrix3d::Zero();
      for (const Eigen::Vector3d& b : draws) sample += (b - mean) * (b - mean).transpose();
      sample /= static_cast<double>(draws.size() - 1);

      Eigen::Vector2d px;
      Eigen::Matrix<double, 2, 3> d_px_d_p;
      ASSERT_TRUE(c.camera.ProjectWithJacobians(b0, &px, &d_px_d_p, nullptr));
      const Eigen::Matrix3d ours =
          DetectionBearingCovariance(c.camera, b0, d_px_d_p, kDetectorSigmaPx);
      const Eigen::Matrix3d detector_only = BearingCovariance(b0, d_px_d_p, kDetectorSigmaPx);
      const double error = (ours - sample).norm() / sample.norm();
      const double detector_error = (detector_only - sample).norm() / sample.norm();
      EXPECT_LT(error, 0.05) << c.name << " at " << px0.transpose() << "\nours\n"
                             << ours << "\nsample\n"
                             << sample;
      EXPECT_GT(detector_error, 0.15) << c.name << " at " << px0.transpose();
      std::printf(
          "%-8s px (%6.1f, %6.1f): sample sd %.3e rad, ours %.2f%% off, detector alone %.1f%%\n",
          c.name.c_str(), px0.x(), px0.y(), std::sqrt(sample.trace() / 2), 100 * error,
          100 * detector_error);
    }
  }
}

// Without calibration keys the floor applies: kDefaultCalibrationRmsPx
// added in quadrature to the detector's sigma, nothing from intrinsics.
TEST(BearingCovariance, AFileWithoutCalibrationGetsTheFloor) {
  const Camera camera = Cases()[1].camera;
  Eigen::Vector3d b;
  ASSERT_TRUE(camera.Unproject({300, 200}, &b));
  Eigen::Vector2d px;
  Eigen::Matrix<double, 2, 3> d_px_d_p;
  ASSERT_TRUE(camera.ProjectWithJacobians(b, &px, &d_px_d_p, nullptr));
  const Eigen::Matrix3d ours = DetectionBearingCovariance(camera, b, d_px_d_p, kDetectorSigmaPx);
  const Eigen::Matrix3d floor =
      BearingCovariance(b, d_px_d_p, std::hypot(kDetectorSigmaPx, kDefaultCalibrationRmsPx));
  EXPECT_LT((ours - floor).norm(), 1e-12 * floor.norm());
  Eigen::Matrix2d cov;
  ASSERT_TRUE(CalibrationPixelCovariance(camera, b, &cov));
  EXPECT_DOUBLE_EQ(cov(0, 0), kDefaultCalibrationRmsPx * kDefaultCalibrationRmsPx);
  EXPECT_EQ(cov(0, 1), 0.0);
  // A point behind a pinhole does not project: no calibration term.
  const Camera pinhole = Cases()[2].camera;
  EXPECT_FALSE(CalibrationPixelCovariance(pinhole, Eigen::Vector3d(0, 0, -1), &cov));
  EXPECT_EQ(CalibrationBearingCovariance(pinhole, Eigen::Vector3d(0, 0, -1)),
            Eigen::Matrix3d::Zero());
}

}  // namespace
}  // namespace corral
