// The collar detector's colour test of a pixel: the label of the colour
// target whose hue range, saturation and value hold the pixel and whose hue
// centre lies nearest its hue (-1: none; of equals, the first), as the
// scalar reference and an AVX2 form that gives the same labels (the same
// float hue and double hue differences, 8 pixels at a time).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#include "corral/base/cpu_features.h"
#include "corral/perception/collar_detector.h"
#include "saturation_value.h"

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#endif

namespace corral::internal {

// Signed hue difference a - b wrapped into (-180, 180] [deg]. fmod leaves a
// difference below 360 as it is, so only a larger one needs it.
inline double HueDiff(double a, double b) {
  double d = a - b;
  if (!(std::abs(d) < 360.0)) d = std::fmod(d, 360.0);
  if (d > 180) d -= 360;
  if (d <= -180) d += 360;
  return d;
}

// Hue [deg, 0..360] of 8-bit channels with max mx, min mn, mx > mn.
inline float Hue(int r, int g, int b, int mx, int mn) {
  const float d = static_cast<float>(mx - mn);
  float h;
  if (mx == r) {
    h = 60.f * static_cast<float>(g - b) / d;
    if (h < 0) h += 360.f;
  } else if (mx == g) {
    h = 120.f + 60.f * static_cast<float>(b - r) / d;
  } else {
    h = 240.f + 60.f * static_cast<float>(r - g) / d;
  }
  return h;
}

// One colour target: its label, HSV bounds and hue centre [deg, 0..360).
struct HueTarget {
  int label = 0;
  HsvBounds bounds;
  double centre = 0;
  SaturationValueTable saturation_value;
  // For the AVX2 form: ContainsHue's bounds as floats, the least float at or
  // above h_min and the greatest at or below h_max (a float hue passes the
  // float tests exactly when its double passes the double ones).
  float h_lo = 0, h_hi = 0;

  HueTarget(int label_, const HsvBounds& b, double centre_)
      : label(label_), bounds(b), centre(centre_), saturation_value(b) {
    h_lo = static_cast<float>(b.h_min);
    if (static_cast<double>(h_lo) < b.h_min) h_lo = std::nextafter(h_lo, 1e30f);
    h_hi = static_cast<float>(b.h_max);
    if (static_cast<double>(h_hi) > b.h_max) h_hi = std::nextafter(h_hi, -1e30f);
  }
};

// The pre-test every target's pixel passes: value max / 255 at least
// v_floor_255 / 255, saturation (max - min) / max at least s_floor, and
// max > min (the float tests of the collar detector's floors).
class ColourClassifier {
 public:
  ColourClassifier() = default;
  ColourClassifier(std::vector<HueTarget> targets, float s_floor, float v_floor_255)
      : targets_(std::move(targets)), s_floor_(s_floor), v_floor_255_(v_floor_255) {}

  int Label(int b, int g, int r) const {
    const int mx = std::max({r, g, b}), mn = std::min({r, g, b});
    if (!(static_cast<float>(mx) >= v_floor_255_ &&
          static_cast<float>(mx - mn) >= s_floor_ * static_cast<float>(mx) && mx > mn)) {
      return -1;
    }
    const float hue = Hue(r, g, b, mx, mn);
    double best = 1e9;
    int label = -1;
    for (const HueTarget& t : targets_) {
      if (!t.saturation_value.Passes(mx, mn) || !t.bounds.ContainsHue(hue)) continue;
      const double d = std::abs(HueDiff(hue, t.centre));
      if (d < best) {
        best = d;
        label = t.label;
      }
    }
    return label;
  }

  // labels[i] of the n BGR pixels at bgr (3 n bytes).
  void ClassifyScalar(const uint8_t* bgr, int n, int8_t* labels) const {
    for (int i = 0; i < n; ++i) {
      labels[i] = static_cast<int8_t>(Label(bgr[3 * i], bgr[3 * i + 1], bgr[3 * i + 2]));
    }
  }

#if defined(__x86_64__) && defined(__GNUC__)
  // |HueDiff(h, centre)| of 4 hues in [0, 360] from a centre in [0, 360]:
  // their difference lies within +-360, where the wrap alone gives what
  // fmod and the wrap give (+-360 to 0).
  __attribute__((target("avx2"))) static __m256d HueDistanceAvx2(__m256d h, __m256d centre) {
    const __m256d sign = _mm256_set1_pd(-0.0), d360 = _mm256_set1_pd(360.0);
    __m256d d = _mm256_sub_pd(h, centre);
    d = _mm256_sub_pd(d, _mm256_and_pd(_mm256_cmp_pd(d, _mm256_set1_pd(180.0), _CMP_GT_OQ), d360));
    d = _mm256_add_pd(d, _mm256_and_pd(_mm256_cmp_pd(d, _mm256_set1_pd(-180.0), _CMP_LE_OQ), d360));
    return _mm256_andnot_pd(sign, d);
  }

  // ClassifyScalar's labels, 8 pixels (24 bytes) at a time.
  __attribute__((target("avx2"))) void ClassifyAvx2(const uint8_t* bgr, int n,
                                                    int8_t* labels) const {
    // Bytes of pixels 0..3 from the load at 0 and 4..7 from the load at 8:
    // each pixel's channel c into the low byte of its int32.
    const __m256i take_b =
        _mm256_setr_epi8(0, -1, -1, -1, 3, -1, -1, -1, 6, -1, -1, -1, 9, -1, -1, -1, 4, -1, -1, -1,
                         7, -1, -1, -1, 10, -1, -1, -1, 13, -1, -1, -1);
    const __m256i take_g =
        _mm256_setr_epi8(1, -1, -1, -1, 4, -1, -1, -1, 7, -1, -1, -1, 10, -1, -1, -1, 5, -1, -1, -1,
                         8, -1, -1, -1, 11, -1, -1, -1, 14, -1, -1, -1);
    const __m256i take_r =
        _mm256_setr_epi8(2, -1, -1, -1, 5, -1, -1, -1, 8, -1, -1, -1, 11, -1, -1, -1, 6, -1, -1, -1,
                         9, -1, -1, -1, 12, -1, -1, -1, 15, -1, -1, -1);
    const __m256 v_floor = _mm256_set1_ps(v_floor_255_), s_floor = _mm256_set1_ps(s_floor_);
    const __m256i byte = _mm256_set1_epi32(0xff);
    int i = 0;
    for (; i + 8 <= n; i += 8) {
      const uint8_t* p = bgr + 3 * i;
      const __m256i v = _mm256_setr_m128i(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p)),
                                          _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 8)));
      const __m256i b = _mm256_shuffle_epi8(v, take_b), g = _mm256_shuffle_epi8(v, take_g),
                    r = _mm256_shuffle_epi8(v, take_r);
      const __m256i mx = _mm256_max_epi32(_mm256_max_epi32(r, g), b);
      const __m256i mn = _mm256_min_epi32(_mm256_min_epi32(r, g), b);
      const __m256i diff = _mm256_sub_epi32(mx, mn);
      const __m256 f_mx = _mm256_cvtepi32_ps(mx), f_diff = _mm256_cvtepi32_ps(diff);
      const __m256 floor = _mm256_and_ps(
          _mm256_and_ps(_mm256_cmp_ps(f_mx, v_floor, _CMP_GE_OQ),
                        _mm256_cmp_ps(f_diff, _mm256_mul_ps(s_floor, f_mx), _CMP_GE_OQ)),
          _mm256_castsi256_ps(_mm256_cmpgt_epi32(mx, mn)));
      __m256i label = _mm256_set1_epi32(-1);
      if (_mm256_movemask_ps(floor) != 0) {
        // Hue: Hue's three cases, the first that holds.
        const __m256i is_r = _mm256_cmpeq_epi32(mx, r);
        const __m256i is_g = _mm256_andnot_si256(is_r, _mm256_cmpeq_epi32(mx, g));
        const __m256i num = _mm256_blendv_epi8(
            _mm256_blendv_epi8(_mm256_sub_epi32(r, g), _mm256_sub_epi32(b, r), is_g),
            _mm256_sub_epi32(g, b), is_r);
        const __m256 offset =
            _mm256_blendv_ps(_mm256_blendv_ps(_mm256_set1_ps(240.f), _mm256_set1_ps(120.f),
                                              _mm256_castsi256_ps(is_g)),
                             _mm256_setzero_ps(), _mm256_castsi256_ps(is_r));
        __m256 hue = _mm256_add_ps(
            offset,
            _mm256_div_ps(_mm256_mul_ps(_mm256_set1_ps(60.f), _mm256_cvtepi32_ps(num)), f_diff));
        hue = _mm256_add_ps(hue, _mm256_and_ps(_mm256_cmp_ps(hue, _mm256_setzero_ps(), _CMP_LT_OQ),
                                               _mm256_set1_ps(360.f)));
        const __m256d hue_lo = _mm256_cvtps_pd(_mm256_castps256_ps128(hue));
        const __m256d hue_hi = _mm256_cvtps_pd(_mm256_extractf128_ps(hue, 1));
        __m256d best_lo = _mm256_set1_pd(1e9), best_hi = best_lo;
        for (const HueTarget& t : targets_) {
          const __m256 above = _mm256_cmp_ps(hue, _mm256_set1_ps(t.h_lo), _CMP_GE_OQ);
          const __m256 below = _mm256_cmp_ps(hue, _mm256_set1_ps(t.h_hi), _CMP_LE_OQ);
          const __m256 in_hue = t.bounds.h_min <= t.bounds.h_max ? _mm256_and_ps(above, below)
                                                                 : _mm256_or_ps(above, below);
          __m256i pass = _mm256_castps_si256(_mm256_and_ps(in_hue, floor));
          if (_mm256_movemask_ps(_mm256_castsi256_ps(pass)) == 0) continue;
          const __m256i e = _mm256_i32gather_epi32(t.saturation_value.entry.data(), mx, 4);
          const __m256i lo = _mm256_and_si256(e, byte), hi = _mm256_srli_epi32(e, 8);
          pass = _mm256_andnot_si256(
              _mm256_or_si256(_mm256_cmpgt_epi32(lo, diff), _mm256_cmpgt_epi32(diff, hi)), pass);
          if (_mm256_movemask_ps(_mm256_castsi256_ps(pass)) == 0) continue;
          const __m256d centre = _mm256_set1_pd(t.centre);
          const __m256d dist_lo = HueDistanceAvx2(hue_lo, centre);
          const __m256d dist_hi = HueDistanceAvx2(hue_hi, centre);
          const __m256d pass_lo =
              _mm256_castsi256_pd(_mm256_cvtepi32_epi64(_mm256_castsi256_si128(pass)));
          const __m256d pass_hi =
              _mm256_castsi256_pd(_mm256_cvtepi32_epi64(_mm256_extracti128_si256(pass, 1)));
          const __m256d better_lo =
              _mm256_and_pd(pass_lo, _mm256_cmp_pd(dist_lo, best_lo, _CMP_LT_OQ));
          const __m256d better_hi =
              _mm256_and_pd(pass_hi, _mm256_cmp_pd(dist_hi, best_hi, _CMP_LT_OQ));
          best_lo = _mm256_blendv_pd(best_lo, dist_lo, better_lo);
          best_hi = _mm256_blendv_pd(best_hi, dist_hi, better_hi);
          // The two halves' 64-bit masks as one of 8 x 32 bits.
          const __m256i pick = _mm256_setr_epi32(0, 2, 4, 6, 0, 2, 4, 6);
          const __m256i better =
              _mm256_setr_m128i(_mm256_castsi256_si128(_mm256_permutevar8x32_epi32(
                                    _mm256_castpd_si256(better_lo), pick)),
                                _mm256_castsi256_si128(_mm256_permutevar8x32_epi32(
                                    _mm256_castpd_si256(better_hi), pick)));
          label = _mm256_blendv_epi8(label, _mm256_set1_epi32(t.label), better);
        }
      }
      // 8 x int32 (-1 .. 127) -> 8 bytes.
      const __m256i words = _mm256_packs_epi32(label, label);
      const __m256i bytes = _mm256_packs_epi16(words, words);
      const uint32_t lo = static_cast<uint32_t>(_mm256_extract_epi32(bytes, 0));
      const uint32_t hi = static_cast<uint32_t>(_mm256_extract_epi32(bytes, 4));
      std::memcpy(labels + i, &lo, 4);
      std::memcpy(labels + i + 4, &hi, 4);
    }
    _mm256_zeroupper();  // before the SSE code after it (see view_resample.h)
    ClassifyScalar(bgr + 3 * i, n - i, labels + i);
  }
#endif

  // The fastest form the CPU runs.
  void Classify(const uint8_t* bgr, int n, int8_t* labels) const {
#if defined(__x86_64__) && defined(__GNUC__)
    if (HasAvx2()) return ClassifyAvx2(bgr, n, labels);
#endif
    ClassifyScalar(bgr, n, labels);
  }

 private:
  std::vector<HueTarget> targets_;
  float s_floor_ = 1, v_floor_255_ = 256;
};

}  // namespace corral::internal
