// The collar detector's appearance model: the solid-angle moments of a
// target's visible surface (a collar band's cylinder side, the goal's disc
// on the floor) from samples of it, as the scalar reference and an AVX2 form
// that gives the same bits (each sample's terms with the same roundings, four
// samples at a time, each into the same one of four partial sums).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include "corral/base/cpu_features.h"

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#endif

namespace corral::internal {

// Moments of a set of unit bearings b_k of solid angles w_k.
struct SurfaceMoments {
  double weight = 0;                                  // sum of w [sr]
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();      // sum of w b
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();  // sum of w b b^T
};

// The band's samples: 40 azimuths phi x 8 heights over the visible half.
constexpr int kBandPhi = 40, kBandZ = 8;
// The disc's samples: 16 radii x 48 angles.
constexpr int kDiscRho = 16, kDiscAlpha = 48;

// The disc's sample angles (j + 1/2) 2 pi / kDiscAlpha: their cosines and
// sines, the same at every range and radius.
struct DiscAngles {
  alignas(32) std::array<double, kDiscAlpha> cos, sin;
};
inline const DiscAngles& DiscSampleAngles() {
  static const DiscAngles angles = [] {
    DiscAngles a;
    constexpr double dalpha = 2 * std::numbers::pi / kDiscAlpha;
    for (int j = 0; j < kDiscAlpha; ++j) {
      const double al = (j + 0.5) * dalpha;
      a.cos[j] = std::cos(al);
      a.sin[j] = std::sin(al);
    }
    return a;
  }();
  return angles;
}

// The band's sample azimuths (i + 1/2 - kBandPhi / 2) dphi, symmetric
// about 0: their cosines and sines, from one sincos of dphi / 2 and
// rotations through dphi (the angle sums), the negative half mirroring the
// positive.
struct BandAngles {
  std::array<double, kBandPhi> cos, sin;
};
inline BandAngles BandSampleAngles(double dphi) {
  static_assert(kBandPhi % 2 == 0);
  constexpr int kHalf = kBandPhi / 2;
  BandAngles a;
  const double c1 = std::cos(0.5 * dphi), s1 = std::sin(0.5 * dphi);
  const double cd = c1 * c1 - s1 * s1, sd = 2 * c1 * s1;
  double c = c1, s = s1;
  for (int k = 0; k < kHalf; ++k) {
    a.cos[kHalf + k] = a.cos[kHalf - 1 - k] = c;
    a.sin[kHalf + k] = s;
    a.sin[kHalf - 1 - k] = -s;
    const double next_c = c * cd - s * sd;
    s = s * cd + c * sd;
    c = next_c;
  }
  return a;
}

// A sample at p (relative to the camera, levelled frame), n = |p|, of
// weight w.
template <bool kScatter>
void AddSample(const Eigen::Vector3d& p, double n, double w, SurfaceMoments* m) {
  const Eigen::Vector3d b = p / n;
  m->weight += w;
  m->sum += w * b;
  if constexpr (kScatter) m->scatter += w * b * b.transpose();
}

// The samples' sums in four parts, sample j of each row of samples (j the
// inner index) in part j mod 4, added up as (p0 + p1) + (p2 + p3): four
// chains of additions a quarter as long as one, which the AVX2 form keeps in
// the lanes of one register.
struct PartialMoments {
  SurfaceMoments part[4];

  SurfaceMoments Total() const {
    SurfaceMoments m;
    m.weight = (part[0].weight + part[1].weight) + (part[2].weight + part[3].weight);
    m.sum = (part[0].sum + part[1].sum) + (part[2].sum + part[3].sum);
    m.scatter = (part[0].scatter + part[1].scatter) + (part[2].scatter + part[3].scatter);
    return m;
  }
};

// The side of a vertical cylinder of `radius` whose axis stands at `range`
// along +x of a camera `height` above the floor, between heights z0 and z1
// [m]: P = (R - r cos phi, r sin phi, z - h), visible for cos phi > r / R;
// dOmega = r (R cos phi - r) / |P|^3 dphi dz. Without kScatter the scatter
// stays zero (the rest comes out the same).
template <bool kScatter>
SurfaceMoments BandMomentsScalar(double range, double radius, double z0, double z1, double height) {
  PartialMoments m;
  const double phi_max = std::acos(std::clamp(radius / range, -1.0, 1.0));
  const double dphi = 2 * phi_max / kBandPhi, dz = (z1 - z0) / kBandZ;
  const BandAngles angles = BandSampleAngles(dphi);
  for (int i = 0; i < kBandPhi; ++i) {
    const double c = angles.cos[i], s = angles.sin[i];
    for (int j = 0; j < kBandZ; ++j) {
      const Eigen::Vector3d p(range - radius * c, radius * s, z0 + (j + 0.5) * dz - height);
      const double n = p.norm();
      AddSample<kScatter>(p, n, radius * (range * c - radius) / (n * n * n) * dphi * dz,
                          &m.part[j % 4]);
    }
  }
  return m.Total();
}

// A disc of `radius` on the floor centred at `range` along +x of a camera
// `height` above it: dOmega = h / |P|^3 dA, dA = rho drho dalpha.
template <bool kScatter>
SurfaceMoments DiscMomentsScalar(double range, double radius, double height) {
  PartialMoments m;
  constexpr double dalpha = 2 * std::numbers::pi / kDiscAlpha;
  const DiscAngles& angles = DiscSampleAngles();
  const double drho = radius / kDiscRho;
  for (int i = 0; i < kDiscRho; ++i) {
    const double rho = (i + 0.5) * drho;
    for (int j = 0; j < kDiscAlpha; ++j) {
      const Eigen::Vector3d p(range + rho * angles.cos[j], rho * angles.sin[j], -height);
      const double n = p.norm();
      AddSample<kScatter>(p, n, height / (n * n * n) * rho * drho * dalpha, &m.part[j % 4]);
    }
  }
  return m.Total();
}

#if defined(__x86_64__) && defined(__GNUC__)
constexpr bool kMomentsVectorized = true;

// PartialMoments in registers: lane k of each sum is part k's.
struct PartialMomentsAvx2 {
  __m256d weight, sum[3], scatter[9];  // scatter column-major, as Eigen's

  __attribute__((target("avx2"))) PartialMomentsAvx2() {
    weight = _mm256_setzero_pd();
    for (__m256d& v : sum) v = _mm256_setzero_pd();
    for (__m256d& v : scatter) v = _mm256_setzero_pd();
  }

  // Four samples at (x, y, z) of norm n and weight w, lane k to part k. No
  // FMA (the target is avx2 alone): every product and sum rounds as in
  // AddSample, which Eigen evaluates b = p / n, w b, and (w b_r) b_c.
  template <bool kScatter>
  __attribute__((target("avx2"))) void Add(__m256d x, __m256d y, __m256d z, __m256d n, __m256d w) {
    const __m256d b[3] = {_mm256_div_pd(x, n), _mm256_div_pd(y, n), _mm256_div_pd(z, n)};
    weight = _mm256_add_pd(weight, w);
    for (int r = 0; r < 3; ++r) {
      const __m256d wb = _mm256_mul_pd(w, b[r]);
      sum[r] = _mm256_add_pd(sum[r], wb);
      if constexpr (kScatter) {
        for (int c = 0; c < 3; ++c) {
          scatter[3 * c + r] = _mm256_add_pd(scatter[3 * c + r], _mm256_mul_pd(wb, b[c]));
        }
      }
    }
  }

  // PartialMoments::Total of the lanes.
  __attribute__((target("avx2"))) SurfaceMoments Total() const {
    SurfaceMoments m;
    m.weight = Lanes(weight);
    for (int r = 0; r < 3; ++r) m.sum[r] = Lanes(sum[r]);
    for (int e = 0; e < 9; ++e) m.scatter.data()[e] = Lanes(scatter[e]);
    return m;
  }

  // (lane 0 + lane 1) + (lane 2 + lane 3).
  __attribute__((target("avx2"))) static double Lanes(__m256d v) {
    alignas(32) double lane[4];
    _mm256_store_pd(lane, v);
    return (lane[0] + lane[1]) + (lane[2] + lane[3]);
  }
};

// sqrt(x^2 + y^2 + z^2) as Eigen's norm() sums it: (x^2 + y^2) + z^2.
__attribute__((target("avx2"))) inline __m256d NormAvx2(__m256d x, __m256d y, __m256d z) {
  return _mm256_sqrt_pd(
      _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(x, x), _mm256_mul_pd(y, y)), _mm256_mul_pd(z, z)));
}

// n^3 as (n n) n.
__attribute__((target("avx2"))) inline __m256d CubeAvx2(__m256d n) {
  return _mm256_mul_pd(_mm256_mul_pd(n, n), n);
}

// BandMomentsScalar's bits, the 8 heights of an azimuth as two vectors.
template <bool kScatter>
__attribute__((target("avx2"))) SurfaceMoments BandMomentsAvx2(double range, double radius,
                                                               double z0, double z1,
                                                               double height) {
  static_assert(kBandZ % 4 == 0);
  PartialMomentsAvx2 m;
  const double phi_max = std::acos(std::clamp(radius / range, -1.0, 1.0));
  const double dphi = 2 * phi_max / kBandPhi, dz = (z1 - z0) / kBandZ;
  alignas(32) double heights[kBandZ];
  for (int j = 0; j < kBandZ; ++j) heights[j] = z0 + (j + 0.5) * dz - height;
  const __m256d v_dphi = _mm256_set1_pd(dphi), v_dz = _mm256_set1_pd(dz);
  const BandAngles angles = BandSampleAngles(dphi);
  for (int i = 0; i < kBandPhi; ++i) {
    const double c = angles.cos[i], s = angles.sin[i];
    const __m256d x = _mm256_set1_pd(range - radius * c), y = _mm256_set1_pd(radius * s);
    const __m256d a = _mm256_set1_pd(radius * (range * c - radius));
    for (int j = 0; j < kBandZ; j += 4) {
      const __m256d z = _mm256_load_pd(heights + j);
      const __m256d n = NormAvx2(x, y, z);
      const __m256d w = _mm256_mul_pd(_mm256_mul_pd(_mm256_div_pd(a, CubeAvx2(n)), v_dphi), v_dz);
      m.Add<kScatter>(x, y, z, n, w);
    }
  }
  return m.Total();
}

// DiscMomentsScalar's bits, 4 angles of a radius at a time.
template <bool kScatter>
__attribute__((target("avx2"))) SurfaceMoments DiscMomentsAvx2(double range, double radius,
                                                               double height) {
  static_assert(kDiscAlpha % 4 == 0);
  PartialMomentsAvx2 m;
  constexpr double dalpha = 2 * std::numbers::pi / kDiscAlpha;
  const DiscAngles& angles = DiscSampleAngles();
  const double drho = radius / kDiscRho;
  const __m256d v_range = _mm256_set1_pd(range), z = _mm256_set1_pd(-height);
  const __m256d v_height = _mm256_set1_pd(height), v_drho = _mm256_set1_pd(drho),
                v_dalpha = _mm256_set1_pd(dalpha);
  for (int i = 0; i < kDiscRho; ++i) {
    const __m256d rho = _mm256_set1_pd((i + 0.5) * drho);
    for (int j = 0; j < kDiscAlpha; j += 4) {
      const __m256d x =
          _mm256_add_pd(v_range, _mm256_mul_pd(rho, _mm256_load_pd(angles.cos.data() + j)));
      const __m256d y = _mm256_mul_pd(rho, _mm256_load_pd(angles.sin.data() + j));
      const __m256d n = NormAvx2(x, y, z);
      const __m256d w = _mm256_mul_pd(
          _mm256_mul_pd(_mm256_mul_pd(_mm256_div_pd(v_height, CubeAvx2(n)), rho), v_drho),
          v_dalpha);
      m.Add<kScatter>(x, y, z, n, w);
    }
  }
  return m.Total();
}

#else
constexpr bool kMomentsVectorized = false;
#endif

// The fastest form the CPU runs.
template <bool kScatter>
SurfaceMoments BandMoments(double range, double radius, double z0, double z1, double height) {
#if defined(__x86_64__) && defined(__GNUC__)
  if (HasAvx2()) return BandMomentsAvx2<kScatter>(range, radius, z0, z1, height);
#endif
  return BandMomentsScalar<kScatter>(range, radius, z0, z1, height);
}

template <bool kScatter>
SurfaceMoments DiscMoments(double range, double radius, double height) {
#if defined(__x86_64__) && defined(__GNUC__)
  if (HasAvx2()) return DiscMomentsAvx2<kScatter>(range, radius, height);
#endif
  return DiscMomentsScalar<kScatter>(range, radius, height);
}

}  // namespace corral::internal
