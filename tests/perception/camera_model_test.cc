// One battery for every camera model (round trips, Jacobians against central
// differences, invalid inputs); the unified and pinhole models against
// OpenCV's projectPoints and Kannala-Brandt against cv::fisheye as
// independent oracles; and the published TUM-VI double sphere and EUCM
// calibrations of one lens against each other.
#include <gtest/gtest.h>

#include <yaml-cpp/yaml.h>

#include <Eigen/Geometry>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <numbers>
#include <opencv2/calib3d.hpp>
#include <opencv2/ccalib/omnidir.hpp>
#include <random>
#include <string>
#include <vector>

#include "corral/perception/camera_model.h"
#include "shared_data.h"

namespace corral {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// A parameter set of a model and the image it covers.
template <typename Model>
struct Case {
  std::string name;
  typename Model::Params params;
  int width, height;
  double min_valid_fraction;  // of the image grid that must unproject
};

template <typename Model>
std::vector<Case<Model>> Cases();

template <>
std::vector<Case<UnifiedCamera<double>>> Cases() {
  using P = UnifiedCamera<double>::Params;
  P catadioptric, fisheye, plain;
  // omnidir-catadioptric-checkerboard/SOURCE.md: the cv::omnidir author's fixture.
  catadioptric << 1.05343, 408.9113574019831, 410.4878218607378, 630.2804046001243,
      431.9173219995887, -0.008287863437777166, 0.01177892568193207, 0.02282460697780795,
      -0.004184916118489851;
  // ocamcalib-urban-fisheye/SOURCE.md: Fisheye2 (180°+), Mei fit.
  fisheye << 1.4391, 510.29, 509.91, 383.60, 239.15, -0.43490, 0.10666, 0.00262, 0.00038;
  plain << 0.5, 300, 310, 320, 240, 0, 0, 0, 0;
  return {{"catadioptric", catadioptric, 1280, 960, 0.99},
          {"fisheye180", fisheye, 748, 480, 0.5},
          {"xi_half", plain, 640, 480, 0.99}};
}

template <>
std::vector<Case<DoubleSphereCamera<double>>> Cases() {
  using P = DoubleSphereCamera<double>::Params;
  P tumvi, euroc, low_alpha;
  // basalt-camera-calib/SOURCE.md: TUM-VI and EuRoC cam0.
  tumvi << -0.17213, 0.59312, 158.286, 158.274, 254.961, 256.889;
  euroc << -0.24096, 0.56700, 349.756, 348.725, 365.894, 249.330;
  low_alpha << 0.3, 0.4, 250, 255, 320, 240;
  return {{"tumvi", tumvi, 512, 512, 0.6},
          {"euroc", euroc, 752, 480, 0.99},
          {"alpha_0.4", low_alpha, 640, 480, 0.99}};
}

template <>
std::vector<Case<PinholeRadtanCamera<double>>> Cases() {
  using P = PinholeRadtanCamera<double>::Params;
  P euroc;
  // EuRoC MAV cam0 as calibrated with Kalibr (pinhole-radtan).
  euroc << 458.654, 457.296, 367.215, 248.375, -0.28340811, 0.07395907, 0.00019359, 1.76187114e-05;
  P none, barrel;
  none << 500, 505, 320, 240, 0, 0, 0, 0;
  barrel << 400, 400, 320, 240, -0.3, 0, 0, 0;  // folds at |m|^2 = 1/0.9
  return {{"euroc", euroc, 752, 480, 0.99},
          {"no_distortion", none, 640, 480, 0.99},
          {"barrel", barrel, 640, 480, 0.7}};
}

template <>
std::vector<Case<KannalaBrandtCamera<double>>> Cases() {
  using P = KannalaBrandtCamera<double>::Params;
  P t265, equidistant, fold;
  // basalt-camera-calib/SOURCE.md: RealSense T265 cam0 (kb4).
  t265 << 286.60144163375526, 286.4617087423328, 422.2765876951761, 395.2246466040553,
      -0.006762412326815424, 0.045170283325720005, -0.043515167278210636, 0.008374959821591333;
  equidistant << 200, 205, 320, 240, 0, 0, 0, 0;  // theta up to pi: the whole sphere but -z
  // d' = 1 - 0.3 theta^2 vanishes at theta = 1/sqrt(0.3) = 1.826 rad: a fold inside the image.
  fold << 300, 300, 320, 240, -0.1, 0, 0, 0;
  return {{"t265", t265, 848, 800, 0.99},
          {"equidistant", equidistant, 640, 480, 0.99},
          {"fold", fold, 640, 480, 0.5}};
}

template <>
std::vector<Case<EucmCamera<double>>> Cases() {
  using P = EucmCamera<double>::Params;
  P tumvi, euroc, low_alpha;
  // basalt-camera-calib/SOURCE.md: TUM-VI and EuRoC cam0 (eucm).
  tumvi << 0.6291060881178562, 1.0418067381860868, 191.14799836282189, 191.13150963902818,
      254.9585771534443, 256.88154645599448;
  euroc << 0.5903365915227143, 1.127468196965374, 460.76484651566466, 459.4051018049483,
      365.8937161309615, 249.33499869752444;
  low_alpha << 0.4, 1.5, 250, 255, 320, 240;
  return {{"tumvi", tumvi, 512, 512, 0.9},
          {"euroc", euroc, 752, 480, 0.99},
          {"alpha_0.4", low_alpha, 640, 480, 0.99}};
}

// Within the image grown by its size on every side: where pixel values stay
// small enough for differences and comparisons in double.
bool NearImage(const Eigen::Vector2d& px, int width, int height) {
  return px[0] > -width && px[0] < 2 * width && px[1] > -height && px[1] < 2 * height;
}

// Random unit directions over the whole sphere.
std::vector<Eigen::Vector3d> SphereDirections(int n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g;
  std::vector<Eigen::Vector3d> v;
  while (static_cast<int>(v.size()) < n) {
    const Eigen::Vector3d d(g(rng), g(rng), g(rng));
    if (d.norm() > 1e-3) v.push_back(d.normalized());
  }
  return v;
}

// Round trip of one pixel: the bearing is a unit vector that projects back
// to the pixel within tol [pixel].
template <typename Model>
::testing::AssertionResult PixelRoundTrips(const Model& model, const Eigen::Vector2d& px,
                                           double tol) {
  Eigen::Vector3d b;
  if (!model.Unproject(px, &b)) return ::testing::AssertionFailure() << "unproject failed";
  if (std::abs(b.norm() - 1) > 1e-12) return ::testing::AssertionFailure() << "|b| = " << b.norm();
  Eigen::Vector2d back;
  if (!model.Project(b, &back)) {
    return ::testing::AssertionFailure() << "bearing " << b.transpose() << " does not project";
  }
  const double e = (back - px).norm();
  if (!(e <= tol)) {
    return ::testing::AssertionFailure() << "pixel " << px.transpose() << " comes back as "
                                         << back.transpose() << " (" << e << " px)";
  }
  return ::testing::AssertionSuccess();
}

// The analytic Jacobians of Project at p agree with central differences.
template <typename Model>
::testing::AssertionResult JacobiansMatchNumeric(const Model& model, const Eigen::Vector3d& p) {
  constexpr int N = Model::kNumParams;
  Eigen::Vector2d px;
  Eigen::Matrix<double, 2, 3> d_px_d_p;
  Eigen::Matrix<double, 2, N> d_px_d_params;
  if (!model.Project(p, &px, &d_px_d_p, &d_px_d_params)) {
    return ::testing::AssertionFailure() << "point " << p.transpose() << " does not project";
  }
  // Each Jacobian alone gives the same values.
  Eigen::Matrix<double, 2, 3> only_p;
  Eigen::Matrix<double, 2, N> only_params;
  Eigen::Vector2d px1 = Eigen::Vector2d::Zero(), px2 = Eigen::Vector2d::Zero();
  if (!model.Project(p, &px1, &only_p) || !model.Project(p, &px2, nullptr, &only_params) ||
      only_p != d_px_d_p || only_params != d_px_d_params || px1 != px || px2 != px) {
    return ::testing::AssertionFailure() << "a Jacobian depends on which others are asked for";
  }
  auto check = [&](const Eigen::Vector2d& analytic, const Eigen::Vector2d& numeric,
                   const std::string& what) -> ::testing::AssertionResult {
    const double tol = 1e-6 * (1 + analytic.norm());
    if ((analytic - numeric).norm() > tol) {
      return ::testing::AssertionFailure()
             << what << ": analytic " << analytic.transpose() << " numeric " << numeric.transpose()
             << " at p = " << p.transpose();
    }
    return ::testing::AssertionSuccess();
  };
  for (int i = 0; i < 3; ++i) {
    const double h = 1e-6 * p.norm();
    Eigen::Vector3d plus = p, minus = p;
    plus[i] += h;
    minus[i] -= h;
    Eigen::Vector2d a, b;
    if (!model.Project(plus, &a) || !model.Project(minus, &b)) continue;
    if (auto r = check(d_px_d_p.col(i), (a - b) / (2 * h), "d_px_d_p col " + std::to_string(i));
        !r) {
      return r;
    }
  }
  for (int i = 0; i < N; ++i) {
    const double h = 1e-6 * std::max(1.0, std::abs(model.params()[i]));
    typename Model::Params plus = model.params(), minus = model.params();
    plus[i] += h;
    minus[i] -= h;
    Eigen::Vector2d a, b;
    if (!Model(plus).Project(p, &a) || !Model(minus).Project(p, &b)) continue;
    if (auto r = check(d_px_d_params.col(i), (a - b) / (2 * h),
                       "d_px_d_params col " + std::to_string(i));
        !r) {
      return r;
    }
  }
  return ::testing::AssertionSuccess();
}

#define EXPECT_PIXEL_ROUND_TRIP_HOLDS(model, px, tol) EXPECT_TRUE(PixelRoundTrips(model, px, tol))
#define EXPECT_JACOBIANS_MATCH_NUMERIC(model, p) EXPECT_TRUE(JacobiansMatchNumeric(model, p))

template <typename Model>
class CameraModelTest : public ::testing::Test {};

using Models =
    ::testing::Types<UnifiedCamera<double>, DoubleSphereCamera<double>, PinholeRadtanCamera<double>,
                     KannalaBrandtCamera<double>, EucmCamera<double>>;
TYPED_TEST_SUITE(CameraModelTest, Models);

// project(unproject(px)) = px to 1e-9 px on a 2-px grid over the image,
// wherever the pixel has a valid bearing, and that is most of the image.
TYPED_TEST(CameraModelTest, PixelRoundTripOverTheImage) {
  for (const auto& c : Cases<TypeParam>()) {
    SCOPED_TRACE(c.name);
    const TypeParam model(c.params);
    int valid = 0, total = 0, failures = 0;
    for (double v = 0; v < c.height; v += 2) {
      for (double u = 0; u < c.width; u += 2) {
        ++total;
        const Eigen::Vector2d px(u + 0.25, v + 0.75);
        Eigen::Vector3d b;
        if (!model.Unproject(px, &b)) continue;
        ++valid;
        if (!PixelRoundTrips(model, px, 1e-9) && failures++ < 5) {
          EXPECT_PIXEL_ROUND_TRIP_HOLDS(model, px, 1e-9);
        }
      }
    }
    EXPECT_EQ(failures, 0);
    EXPECT_GE(valid, c.min_valid_fraction * total) << valid << " of " << total << " valid";
  }
}

// unproject(project(p)) = p / |p| for directions over the whole sphere that
// land near the image, and every direction that projects lands on a finite
// pixel.
TYPED_TEST(CameraModelTest, PointRoundTripOverTheSphere) {
  for (const auto& c : Cases<TypeParam>()) {
    SCOPED_TRACE(c.name);
    const TypeParam model(c.params);
    int projected = 0;
    for (const Eigen::Vector3d& d : SphereDirections(20000, 7)) {
      Eigen::Vector2d px;
      if (!model.Project(3.0 * d, &px)) continue;
      ++projected;
      ASSERT_TRUE(px.allFinite());
      if (!NearImage(px, c.width, c.height)) continue;
      Eigen::Vector3d b;
      ASSERT_TRUE(model.Unproject(px, &b)) << d.transpose() << " -> " << px.transpose();
      EXPECT_LT((b - d).norm(), 1e-9) << d.transpose();
    }
    EXPECT_GT(projected, 20000 / 10);
  }
}

TYPED_TEST(CameraModelTest, JacobiansMatchCentralDifferences) {
  for (const auto& c : Cases<TypeParam>()) {
    SCOPED_TRACE(c.name);
    const TypeParam model(c.params);
    int checked = 0;
    for (const Eigen::Vector3d& d : SphereDirections(400, 11)) {
      const Eigen::Vector3d p = 2.0 * d;
      Eigen::Vector2d px;
      // Stay clear of the boundary of the valid region, where differences straddle it.
      if (!model.Project(p + Eigen::Vector3d(0, 0, -0.05), &px) || !model.Project(p, &px) ||
          !NearImage(px, c.width, c.height)) {
        continue;
      }
      EXPECT_JACOBIANS_MATCH_NUMERIC(model, p);
      ++checked;
    }
    EXPECT_GT(checked, 50);
  }
}

TYPED_TEST(CameraModelTest, InvalidInputsAreReportedNotNaN) {
  for (const auto& c : Cases<TypeParam>()) {
    SCOPED_TRACE(c.name);
    const TypeParam model(c.params);
    Eigen::Vector2d px(-1, -1);
    Eigen::Vector3d b(-1, -1, -1);
    for (const Eigen::Vector3d& p : {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(kNaN, 0, 1),
                                     Eigen::Vector3d(0, kInf, 1), Eigen::Vector3d(0, 0, -kInf),
                                     Eigen::Vector3d(0, 0, -1), Eigen::Vector3d(0, 0, -1e-300)}) {
      EXPECT_FALSE(model.Project(p, &px)) << p.transpose();
    }
    for (const Eigen::Vector2d& q :
         {Eigen::Vector2d(kNaN, 10), Eigen::Vector2d(10, kInf), Eigen::Vector2d(-kInf, kNaN)}) {
      EXPECT_FALSE(model.Unproject(q, &b)) << q.transpose();
    }
    // Far outside the image: either reported invalid or a round trip to the
    // precision the model's conditioning there allows (relative 1e-6).
    for (double s : {1e3, 1e5, 1e8, 1e12}) {
      for (const Eigen::Vector2d& q : {Eigen::Vector2d(s, 0), Eigen::Vector2d(-s, s)}) {
        if (model.Unproject(q, &b)) {
          EXPECT_TRUE(b.allFinite());
          EXPECT_PIXEL_ROUND_TRIP_HOLDS(model, q, 1e-6 * s);
        }
      }
    }
    EXPECT_TRUE(px.allFinite());
  }
}

// Pixels beyond each bounded model's image circle are invalid.
TEST(CameraModelBounds, ModelsWithABoundedImageRefuseFarPixels) {
  Eigen::Vector3d b;
  const auto fisheye = Cases<UnifiedCamera<double>>()[1];  // xi > 1: |m|^2 < 1/(xi^2 - 1)
  EXPECT_FALSE(UnifiedCamera<double>(fisheye.params).Unproject({383.6 + 2000, 239.15}, &b));
  const auto tumvi = Cases<DoubleSphereCamera<double>>()[0];  // alpha > 1/2
  EXPECT_FALSE(DoubleSphereCamera<double>(tumvi.params).Unproject({254.961 + 2000, 256.0}, &b));
  const auto barrel = Cases<PinholeRadtanCamera<double>>()[2];  // k1 < 0: the radtan fold
  EXPECT_FALSE(PinholeRadtanCamera<double>(barrel.params).Unproject({320 + 5000, 240}, &b));
  Eigen::Vector2d px;
  EXPECT_FALSE(PinholeRadtanCamera<double>(barrel.params).Project({1.2, 0, 1}, &px));
  // alpha > 1/2: r^2 <= 1 / (beta (2 alpha - 1)), here 1.928 (368.5 px).
  const auto eucm = Cases<EucmCamera<double>>()[0];
  const EucmCamera<double> tumvi_eucm(eucm.params);
  EXPECT_TRUE(tumvi_eucm.Unproject({254.959 + 360, 256.882}, &b));
  EXPECT_FALSE(tumvi_eucm.Unproject({254.959 + 375, 256.882}, &b));
  // alpha <= 1/2: points with z <= -alpha / (1 - alpha) d do not project.
  const EucmCamera<double> low(Cases<EucmCamera<double>>()[2].params);
  const double w = 0.4 / 0.6, beta = 1.5;
  const double z_edge = -w * std::sqrt(beta / (1 - w * w));  // z = -w d at x = 1, y = 0
  EXPECT_TRUE(low.Project({1, 0, z_edge + 1e-6}, &px));
  EXPECT_FALSE(low.Project({1, 0, z_edge - 1e-6}, &px));
  // Kannala-Brandt: the fold of d at theta = 1 / sqrt(0.3); the equidistant
  // lens takes every direction but the -z axis.
  const KannalaBrandtCamera<double> fold(Cases<KannalaBrandtCamera<double>>()[2].params);
  const double theta_fold = 1 / std::sqrt(0.3);
  EXPECT_NEAR(fold.MaxTheta(), theta_fold, 1e-12);
  EXPECT_TRUE(fold.Project({std::sin(theta_fold - 1e-6), 0, std::cos(theta_fold - 1e-6)}, &px));
  EXPECT_FALSE(fold.Project({std::sin(theta_fold + 1e-6), 0, std::cos(theta_fold + 1e-6)}, &px));
  const double edge_px = 300 * theta_fold * (1 - 0.1 * theta_fold * theta_fold);  // d(fold) f
  EXPECT_TRUE(fold.Unproject({320 + edge_px - 1e-3, 240}, &b));
  EXPECT_FALSE(fold.Unproject({320 + edge_px + 1e-3, 240}, &b));
  const KannalaBrandtCamera<double> equi(Cases<KannalaBrandtCamera<double>>()[1].params);
  EXPECT_EQ(equi.MaxTheta(), std::numbers::pi);
  EXPECT_TRUE(equi.Project({1e-3, 0, -1}, &px));
  EXPECT_NEAR(px[0], 320 + 200 * (std::numbers::pi - 1e-3), 1e-6);
  EXPECT_FALSE(equi.Unproject({320 + 200 * std::numbers::pi + 1e-3, 240}, &b));
}

TEST(CameraModelBounds, RadtanFoldIsWhereTheRadialDerivativeVanishes) {
  const double k1 = -0.5, k2 = 0.05;
  const double s = camera_internal::RadtanMaxR2(k1, k2);
  ASSERT_TRUE(std::isfinite(s));
  EXPECT_NEAR(1 + 3 * k1 * s + 5 * k2 * s * s, 0, 1e-12);
  EXPECT_EQ(camera_internal::RadtanMaxR2(0, 0), kInf);
  EXPECT_EQ(camera_internal::RadtanMaxR2(0.1, 0.01), kInf);
  EXPECT_NEAR(camera_internal::RadtanMaxR2(-0.3, 0), 1 / 0.9, 1e-15);
}

// Undistort's fast Newton start changes neither which normalized points
// invert nor where to: over each radtan case's image grown by its size on
// every side (8-px grid), it accepts exactly what the safeguarded inversion
// accepts, at the same point to 1e-12.
TEST(CameraModelBounds, FastUndistortAgreesWithTheSafeguardedOne) {
  struct Radtan {
    std::string name;
    Eigen::Vector4d k;
    double fu, fv, pu, pv, max_r2;
    int width, height;
  };
  std::vector<Radtan> cases;
  for (const auto& c : Cases<UnifiedCamera<double>>()) {
    const auto& p = c.params;
    double max_r2 = camera_internal::RadtanMaxR2(p[5], p[6]);
    if (p[0] > 1) max_r2 = std::min(max_r2, 1 / (p[0] * p[0] - 1));
    cases.push_back({c.name, p.tail<4>(), p[1], p[2], p[3], p[4], max_r2, c.width, c.height});
  }
  for (const auto& c : Cases<PinholeRadtanCamera<double>>()) {
    const auto& p = c.params;
    cases.push_back({c.name, p.tail<4>(), p[0], p[1], p[2], p[3],
                     camera_internal::RadtanMaxR2(p[4], p[5]), c.width, c.height});
  }
  for (const Radtan& c : cases) {
    SCOPED_TRACE(c.name);
    int accepted = 0, differ = 0;
    for (double v = -c.height; v < 2 * c.height; v += 8) {
      for (double u = -c.width; u < 2 * c.width; u += 8) {
        const Eigen::Vector2d md((u + 0.25 - c.pu) / c.fu, (v + 0.75 - c.pv) / c.fv);
        Eigen::Vector2d fast, safe;
        const bool f = camera_internal::Undistort(c.k.data(), md, c.max_r2, &fast);
        const bool s = camera_internal::UndistortSafeguarded(c.k.data(), md, c.max_r2, &safe);
        if (f != s || (f && !((fast - safe).norm() <= 1e-12))) {
          if (differ++ < 5)
            ADD_FAILURE() << "md " << md.transpose() << ": fast " << f << ", safeguarded " << s;
        }
        accepted += f;
      }
    }
    EXPECT_EQ(differ, 0);
    EXPECT_GT(accepted, 0);
  }
}

// The unified model agrees with cv::omnidir::projectPoints (no skew) and the
// pinhole model with cv::projectPoints, on the same points.
TEST(CameraModelOracle, UnifiedMatchesOpencvOmnidir) {
  for (const auto& c : Cases<UnifiedCamera<double>>()) {
    SCOPED_TRACE(c.name);
    const UnifiedCamera<double> model(c.params);
    const auto& q = c.params;
    std::vector<cv::Vec3d> points;
    for (const Eigen::Vector3d& d : SphereDirections(2000, 3)) {
      Eigen::Vector2d px;
      if (model.Project(d, &px) && NearImage(px, c.width, c.height)) {
        points.emplace_back(d[0], d[1], d[2]);
      }
    }
    const cv::Matx33d K(q[1], 0, q[3], 0, q[2], q[4], 0, 0, 1);
    const cv::Vec4d D(q[5], q[6], q[7], q[8]);
    std::vector<cv::Vec2d> expected;
    cv::omnidir::projectPoints(points, expected, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, q[0],
                               D);
    double worst = 0;
    for (size_t i = 0; i < points.size(); ++i) {
      Eigen::Vector2d px;
      ASSERT_TRUE(model.Project({points[i][0], points[i][1], points[i][2]}, &px));
      worst = std::max(worst, (px - Eigen::Vector2d(expected[i][0], expected[i][1])).norm());
    }
    EXPECT_LT(worst, 1e-9);
    EXPECT_GT(points.size(), 500u);
  }
}

TEST(CameraModelOracle, PinholeMatchesOpencvProjectPoints) {
  const auto c = Cases<PinholeRadtanCamera<double>>()[0];
  const PinholeRadtanCamera<double> model(c.params);
  const auto& q = c.params;
  std::vector<cv::Point3d> points;
  for (const Eigen::Vector3d& d : SphereDirections(2000, 5)) {
    Eigen::Vector2d px;
    if (model.Project(d, &px) && NearImage(px, c.width, c.height)) {
      points.emplace_back(d[0], d[1], d[2]);
    }
  }
  const cv::Matx33d K(q[0], 0, q[2], 0, q[1], q[3], 0, 0, 1);
  std::vector<cv::Point2d> expected;
  cv::projectPoints(points, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K,
                    std::vector<double>{q[4], q[5], q[6], q[7]}, expected);
  double worst = 0;
  for (size_t i = 0; i < points.size(); ++i) {
    Eigen::Vector2d px;
    ASSERT_TRUE(model.Project({points[i].x, points[i].y, points[i].z}, &px));
    worst = std::max(worst, (px - Eigen::Vector2d(expected[i].x, expected[i].y)).norm());
  }
  EXPECT_LT(worst, 1e-9);
}

// Kannala-Brandt against cv::fisheye (the same model, OpenCV's own code):
// projectPoints on directions in front of the camera (cv::fisheye takes z >
// 0), undistortPoints on pixels over the image.
TEST(CameraModelOracle, KannalaBrandtMatchesOpencvFisheye) {
  for (const auto& c : Cases<KannalaBrandtCamera<double>>()) {
    SCOPED_TRACE(c.name);
    const KannalaBrandtCamera<double> model(c.params);
    const auto& q = c.params;
    const cv::Matx33d K(q[0], 0, q[2], 0, q[1], q[3], 0, 0, 1);
    const cv::Vec4d D(q[4], q[5], q[6], q[7]);
    std::vector<cv::Vec3d> points;
    for (const Eigen::Vector3d& d : SphereDirections(2000, 13)) {
      Eigen::Vector2d px;
      if (d[2] > 0.05 && model.Project(d, &px) && NearImage(px, c.width, c.height)) {
        points.emplace_back(d[0], d[1], d[2]);
      }
    }
    ASSERT_GT(points.size(), 500u);
    std::vector<cv::Vec2d> expected;
    cv::fisheye::projectPoints(points, expected, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, D);
    double worst = 0;
    for (size_t i = 0; i < points.size(); ++i) {
      Eigen::Vector2d px;
      ASSERT_TRUE(model.Project({points[i][0], points[i][1], points[i][2]}, &px));
      worst = std::max(worst, (px - Eigen::Vector2d(expected[i][0], expected[i][1])).norm());
    }
    EXPECT_LT(worst, 1e-9);
    // Unprojection: pixels on a 16-px grid whose bearing lies in front of
    // the camera (z > 0.05), compared as normalized points (x / z, y / z).
    std::vector<cv::Vec2d> pixels;
    std::vector<Eigen::Vector3d> bearings;
    for (double v = 0; v < c.height; v += 16) {
      for (double u = 0; u < c.width; u += 16) {
        Eigen::Vector3d b;
        if (model.Unproject({u + 0.5, v + 0.5}, &b) && b[2] > 0.05) {
          pixels.emplace_back(u + 0.5, v + 0.5);
          bearings.push_back(b);
        }
      }
    }
    ASSERT_GT(pixels.size(), 200u);
    std::vector<cv::Vec2d> normalized;
    cv::fisheye::undistortPoints(
        pixels, normalized, K, D, cv::noArray(), cv::noArray(),
        cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-14));
    double worst_angle = 0;
    for (size_t i = 0; i < pixels.size(); ++i) {
      const Eigen::Vector3d theirs =
          Eigen::Vector3d(normalized[i][0], normalized[i][1], 1).normalized();
      worst_angle = std::max(worst_angle, std::acos(std::min(1.0, theirs.dot(bearings[i]))));
    }
    EXPECT_LT(worst_angle, 1e-7) << "rad";
  }
}

// The published TUM-VI calibrations of basalt-camera-calib describe the same
// lens in two models, each in its own camera frame (T_imu_cam differs by the
// fits' small rotation): a point in the IMU frame, seen by both, lands on
// the same pixel to within about a pixel over the whole image, and to half a
// pixel within the lens's 195 degrees. Cereal JSON, which yaml-cpp reads as
// YAML.
TEST(CameraModelPublished, TumviDoubleSphereAndEucmAgree) {
  const std::filesystem::path dir = std::filesystem::path(CORRAL_DATA_DIR) / "basalt-camera-calib";
  const std::filesystem::path ds_file = dir / "tumvi_512_ds_calib.json";
  const std::filesystem::path eucm_file = dir / "tumvi_512_eucm_calib.json";
  CORRAL_SKIP_WITHOUT_DATA(std::filesystem::exists(ds_file) && std::filesystem::exists(eucm_file),
                           dir);
  const YAML::Node ds_root = YAML::LoadFile(ds_file.string())["value0"];
  const YAML::Node eucm_root = YAML::LoadFile(eucm_file.string())["value0"];
  for (int cam = 0; cam < 2; ++cam) {
    SCOPED_TRACE("cam" + std::to_string(cam));
    const YAML::Node di = ds_root["intrinsics"][cam];
    const YAML::Node ei = eucm_root["intrinsics"][cam];
    ASSERT_EQ(di["camera_type"].as<std::string>(), "ds");
    ASSERT_EQ(ei["camera_type"].as<std::string>(), "eucm");
    const YAML::Node d = di["intrinsics"], e = ei["intrinsics"];
    DoubleSphereCamera<double>::Params dp;
    dp << d["xi"].as<double>(), d["alpha"].as<double>(), d["fx"].as<double>(), d["fy"].as<double>(),
        d["cx"].as<double>(), d["cy"].as<double>();
    EucmCamera<double>::Params ep;
    ep << e["alpha"].as<double>(), e["beta"].as<double>(), e["fx"].as<double>(),
        e["fy"].as<double>(), e["cx"].as<double>(), e["cy"].as<double>();
    const DoubleSphereCamera<double> ds(dp);
    const EucmCamera<double> eucm(ep);
    std::string error;
    ASSERT_TRUE(ParamsValid(ds, &error)) << error;
    ASSERT_TRUE(ParamsValid(eucm, &error)) << error;
    const auto rotation = [](const YAML::Node& t) {
      return Eigen::Quaterniond(t["qw"].as<double>(), t["qx"].as<double>(), t["qy"].as<double>(),
                                t["qz"].as<double>())
          .normalized()
          .toRotationMatrix();
    };
    // Directions only (the lens is central): R_eucm_ds = R_imu_eucm^T R_imu_ds.
    const Eigen::Matrix3d eucm_from_ds =
        rotation(eucm_root["T_imu_cam"][cam]).transpose() * rotation(ds_root["T_imu_cam"][cam]);
    // Every pixel of a 4-px grid inside the image circle both cover: its DS
    // bearing, carried into the EUCM frame, projected by EUCM.
    const int size = 512;
    // SOURCE.md: a ~195 degree lens; the image's corners lie beyond its
    // circle, where both models only extrapolate.
    constexpr double kHalfFovDeg = 97.5;
    double max_px = 0, ss = 0, max_angle_deg = 0, fov_deg = 0;
    double max_in_fov_px = 0, ss_in_fov = 0;
    int n = 0, n_in_fov = 0;
    for (int v = 0; v < size; v += 4) {
      for (int u = 0; u < size; u += 4) {
        const Eigen::Vector2d px(u + 0.5, v + 0.5);
        Eigen::Vector3d b, check;
        Eigen::Vector2d back;
        if (!ds.Unproject(px, &b) || !eucm.Unproject(px, &check)) continue;
        ASSERT_TRUE(eucm.Project(eucm_from_ds * b, &back)) << px.transpose();
        const double e2 = (back - px).squaredNorm();
        ss += e2;
        ++n;
        max_px = std::max(max_px, std::sqrt(e2));
        const double off_axis_deg = std::acos(b[2]) * 180 / std::numbers::pi;
        fov_deg = std::max(fov_deg, off_axis_deg);
        if (off_axis_deg <= kHalfFovDeg) {
          max_in_fov_px = std::max(max_in_fov_px, std::sqrt(e2));
          ss_in_fov += e2;
          ++n_in_fov;
        }
        max_angle_deg = std::max(max_angle_deg,
                                 std::acos(std::min(1.0, (b.dot(check)))) * 180 / std::numbers::pi);
      }
    }
    const double rms = std::sqrt(ss / n);
    const double frames_deg = Eigen::AngleAxisd(eucm_from_ds).angle() * 180 / std::numbers::pi;
    const double rms_in_fov = std::sqrt(ss_in_fov / n_in_fov);
    std::printf(
        "cam%d: %d pixels up to %.1f deg from the axis: DS -> EUCM max %.3f px, RMS %.3f px "
        "(frames %.4f deg apart, aligned by T_imu_cam); bearings of one pixel up to %.4f deg "
        "apart; the %d pixels within %.1f deg: max %.3f px, "
        "RMS %.3f px\n",
        cam, n, fov_deg, max_px, rms, frames_deg, max_angle_deg, n_in_fov, kHalfFovDeg,
        max_in_fov_px, rms_in_fov);
    EXPECT_GT(n, 0.6 * (size / 4) * (size / 4));
    EXPECT_GT(fov_deg, 90);
    EXPECT_GT(n_in_fov, 0.9 * n);
    EXPECT_LT(max_in_fov_px, 0.5);
    EXPECT_LT(rms_in_fov, 0.1);
    EXPECT_LT(max_px, 1.5);  // the image's corners too
    EXPECT_LT(rms, 0.2);
  }
}

TEST(CameraTest, DispatchesToTheModelAndChecksParameters) {
  Camera camera;
  camera.model = DoubleSphereCamera<double>(Cases<DoubleSphereCamera<double>>()[0].params);
  EXPECT_EQ(camera.ModelName(), "ds");
  EXPECT_EQ(camera.Params().size(), 6);
  Eigen::Vector2d px;
  Eigen::Vector3d b;
  ASSERT_TRUE(camera.Project({0.1, 0.2, 1}, &px));
  ASSERT_TRUE(camera.Unproject(px, &b));
  EXPECT_LT((b - Eigen::Vector3d(0.1, 0.2, 1).normalized()).norm(), 1e-12);
  std::string error;
  EXPECT_TRUE(ParamsValid(camera.model, &error));
  DoubleSphereCamera<double>::Params bad = Cases<DoubleSphereCamera<double>>()[0].params;
  bad[1] = 1.5;
  EXPECT_FALSE(ParamsValid(DoubleSphereCamera<double>(bad), &error));
  EXPECT_NE(error.find("alpha"), std::string::npos) << error;
  UnifiedCamera<double>::Params neg = Cases<UnifiedCamera<double>>()[0].params;
  neg[2] = -1;
  EXPECT_FALSE(ParamsValid(UnifiedCamera<double>(neg), &error));
  EXPECT_NE(error.find("fv"), std::string::npos) << error;
  EucmCamera<double>::Params eucm = Cases<EucmCamera<double>>()[0].params;
  EXPECT_TRUE(ParamsValid(EucmCamera<double>(eucm), &error));
  eucm[1] = 0;
  EXPECT_FALSE(ParamsValid(EucmCamera<double>(eucm), &error));
  EXPECT_NE(error.find("beta"), std::string::npos) << error;
  eucm[1] = 1;
  eucm[0] = -0.1;
  EXPECT_FALSE(ParamsValid(EucmCamera<double>(eucm), &error));
  EXPECT_NE(error.find("alpha"), std::string::npos) << error;
  KannalaBrandtCamera<double>::Params kb = Cases<KannalaBrandtCamera<double>>()[0].params;
  camera.model = KannalaBrandtCamera<double>(kb);
  EXPECT_EQ(camera.ModelName(), "kb");
  EXPECT_EQ(camera.Params().size(), 8);
  EXPECT_TRUE(ParamsValid(camera.model, &error));
  kb[0] = 0;
  EXPECT_FALSE(ParamsValid(KannalaBrandtCamera<double>(kb), &error));
  EXPECT_NE(error.find("fu"), std::string::npos) << error;
  kb[0] = 300;
  kb[6] = kNaN;
  EXPECT_FALSE(ParamsValid(KannalaBrandtCamera<double>(kb), &error));
  EXPECT_NE(error.find("finite"), std::string::npos) << error;
}

}  // namespace
}  // namespace corral
