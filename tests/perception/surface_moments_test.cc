// The collar detector's appearance model (perception/src/surface_moments.h):
// the scalar moments against closed forms (a band's and a disc's solid angle,
// the disc's mean direction by symmetry), the band's sample azimuths
// against std::cos and std::sin, and the AVX2 form against the scalar
// reference bit for bit at random ranges, radii, bands and heights.
#include "surface_moments.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <numbers>
#include <random>
#include <string>

namespace corral::internal {
namespace {

constexpr double kPi = std::numbers::pi;

bool SameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// Every double of the two, bit for bit.
::testing::AssertionResult SameMoments(const SurfaceMoments& a, const SurfaceMoments& b) {
  if (!SameBits(a.weight, b.weight)) {
    return ::testing::AssertionFailure() << "weight " << a.weight << " vs " << b.weight;
  }
  for (int r = 0; r < 3; ++r) {
    if (!SameBits(a.sum[r], b.sum[r])) {
      return ::testing::AssertionFailure() << "sum[" << r << "] " << a.sum[r] << " vs " << b.sum[r];
    }
  }
  for (int e = 0; e < 9; ++e) {
    if (!SameBits(a.scatter.data()[e], b.scatter.data()[e])) {
      return ::testing::AssertionFailure() << "scatter element " << e;
    }
  }
  return ::testing::AssertionSuccess();
}

// The band's azimuths by rotation are the sines and cosines of
// (i + 1/2 - kBandPhi / 2) dphi to within 5e-15, mirrored exactly.
TEST(SurfaceMoments, BandAnglesAreTheAzimuthsCosinesAndSines) {
  for (const double phi_max : {1e-3, 0.3, 1.2, kPi / 2 - 1e-9}) {
    const double dphi = 2 * phi_max / kBandPhi;
    const BandAngles a = BandSampleAngles(dphi);
    for (int i = 0; i < kBandPhi; ++i) {
      const double phi = (i + 0.5 - kBandPhi / 2) * dphi;
      EXPECT_NEAR(a.cos[i], std::cos(phi), 5e-15) << phi_max << " " << i;
      EXPECT_NEAR(a.sin[i], std::sin(phi), 5e-15) << phi_max << " " << i;
      EXPECT_TRUE(SameBits(a.cos[i], a.cos[kBandPhi - 1 - i]));
      EXPECT_TRUE(SameBits(a.sin[i], -a.sin[kBandPhi - 1 - i]));
    }
  }
}

// The solid angle of a disc of radius a seen on its axis from distance h is
// 2 pi (1 - cos t), tan t = a / h, and the mean of its unit bearings points
// straight down with length (1 + cos t) / 2.
TEST(SurfaceMoments, DiscOnItsAxisHasTheClosedFormSolidAngle) {
  const double a = 0.15, h = 0.45;
  const SurfaceMoments m = DiscMomentsScalar<true>(0, a, h);
  EXPECT_NEAR(m.weight, 2 * kPi * (1 - h / std::hypot(h, a)), 1e-3 * m.weight);
  EXPECT_NEAR(m.sum.x() / m.weight, 0, 1e-12);
  EXPECT_NEAR(m.sum.y() / m.weight, 0, 1e-12);
  const double cos_t = h / std::hypot(h, a);
  EXPECT_NEAR(m.sum.z() / m.weight, -(1 + cos_t) / 2, 1e-4);
  EXPECT_NEAR(m.scatter.trace(), m.weight, 1e-12 * m.weight);  // unit bearings
}

// Far away a band subtends its projected area over the squared distance:
// height (z1 - z0) times width 2 r over R^2 (at the camera's height, R >> r).
TEST(SurfaceMoments, FarBandIsItsProjectedAreaOverRangeSquared) {
  const double r = 0.09, z0 = 0.1, z1 = 0.2, range = 200;
  const SurfaceMoments m = BandMomentsScalar<false>(range, r, z0, z1, 0.15);
  EXPECT_NEAR(m.weight, 2 * r * (z1 - z0) / (range * range), 1e-3 * m.weight);
  EXPECT_NEAR(m.sum.normalized().x(), 1, 1e-6);
  EXPECT_TRUE(m.scatter.isZero(0));  // kScatter false leaves it zero
}

#if defined(__x86_64__) && defined(__GNUC__)
template <bool kScatter>
void ExpectAvx2IsScalar(int cases) {
  std::mt19937 rng(kScatter ? 5 : 7);
  std::uniform_real_distribution<double> log_range(std::log(0.1), std::log(12.0)),
      radius(0.03, 0.3), z(0.0, 0.4), height(0.2, 1.5);
  for (int k = 0; k < cases; ++k) {
    const double h = height(rng), r = radius(rng);
    double z0 = z(rng), z1 = z(rng);
    if (z0 > z1) std::swap(z0, z1);
    // Ranges inside the body too (clamped to phi_max 0) and just outside it.
    const double range = k % 17 == 0 ? r * (1 + 1e-9 * k) : std::exp(log_range(rng));
    ASSERT_TRUE(SameMoments(BandMomentsAvx2<kScatter>(range, r, z0, z1, h),
                            BandMomentsScalar<kScatter>(range, r, z0, z1, h)))
        << "band: range " << range << " radius " << r << " z " << z0 << ".." << z1 << " height "
        << h;
    ASSERT_TRUE(SameMoments(DiscMomentsAvx2<kScatter>(range, r, h),
                            DiscMomentsScalar<kScatter>(range, r, h)))
        << "disc: range " << range << " radius " << r << " height " << h;
  }
}

TEST(SurfaceMoments, Avx2IsScalarBitForBit) {
  if (!HasAvx2()) GTEST_SKIP() << "the CPU has no AVX2";
  ExpectAvx2IsScalar<false>(2000);
  ExpectAvx2IsScalar<true>(2000);
}
#endif

}  // namespace
}  // namespace corral::internal
