// The colour collar detector's pre-test, vectorized: which pixels of a BGR
// row certainly fail the saturation and value floors of every colour range,
// so that Detect classifies only the others one by one; the spans of a row it
// classifies; and the box filter it classifies after, for those spans only.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "corral/base/cpu_features.h"

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#endif

namespace corral::internal {

// Necessary conditions for an 8-bit pixel to pass CollarDetector::Detect's
// pre-test (value >= v_floor [grey levels] and spread = max - min >=
// s_floor * max, both in float, and spread > 0): max >= PassFloor::max,
// spread >= PassFloor::spread and 256 spread >= PassFloor::saturation_256 *
// max, the last with s_floor rounded down by more than float's error.
struct PassFloor {
  int max = 256;           // 256: no pixel passes
  int spread = 256;        // [1, 255] when some pixel passes
  int saturation_256 = 0;  // [0, 255]
};
inline PassFloor LeastPassing(float s_floor, float v_floor) {
  PassFloor f;
  for (int mx = 1; mx < 256; ++mx) {
    if (!(static_cast<float>(mx) >= v_floor)) continue;
    f.max = std::min(f.max, mx);
    for (int d = 1; d <= mx; ++d) {
      if (static_cast<float>(d) >= s_floor * static_cast<float>(mx)) {
        f.spread = std::min(f.spread, d);
        break;
      }
    }
  }
  f.saturation_256 = std::clamp(static_cast<int>(std::floor(s_floor * 256.0)) - 1, 0, 255);
  return f;
}

// The number of pixels from the start of a BGR row that certainly fail the
// pre-test (PassFloor's conditions), checked kSkipBlock at a time, up to `n`
// pixels; reads at most the row's 3 n bytes.
#if defined(__x86_64__) && defined(__GNUC__)
constexpr bool kSkipVectorized = true;
constexpr int kSkipBlock = 5;  // pixels per 16-byte SSE2 window
inline int SkipFailing(const uint8_t* bgr, int n, const PassFloor& f) {
  if (f.max > 255 || f.spread > 255) return n;
  const __m128i floor_max = _mm_set1_epi8(static_cast<char>(f.max));
  const __m128i floor_spread = _mm_set1_epi8(static_cast<char>(f.spread));
  const __m128i saturation = _mm_set1_epi16(static_cast<int16_t>(f.saturation_256));
  const __m128i zero = _mm_setzero_si128();
  constexpr int kPixelStarts = 0x1249;  // bytes 0, 3, 6, 9, 12
  int x = 0;
  // Bytes 3 x .. 3 x + 17 of the loads lie in the row.
  for (; x + kSkipBlock + 1 <= n; x += kSkipBlock) {
    const uint8_t* p = bgr + 3 * x;
    const __m128i a = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p));
    const __m128i b = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 1));
    const __m128i c = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 2));
    // At byte k: the max, min and spread of bytes k..k+2 (a pixel at k = 3 i).
    const __m128i mx = _mm_max_epu8(_mm_max_epu8(a, b), c);
    const __m128i mn = _mm_min_epu8(_mm_min_epu8(a, b), c);
    const __m128i spread = _mm_subs_epu8(mx, mn);
    // x >= t as max(x, t) == x, unsigned.
    const __m128i bright = _mm_cmpeq_epi8(_mm_max_epu8(mx, floor_max), mx);
    const __m128i spread_ok = _mm_cmpeq_epi8(_mm_max_epu8(spread, floor_spread), spread);
    // 256 spread >= saturation_256 max in 16 bits (both < 2^16), a >= b as
    // subs(b, a) == 0.
    const __m128i lo =
        _mm_cmpeq_epi16(_mm_subs_epu16(_mm_mullo_epi16(_mm_unpacklo_epi8(mx, zero), saturation),
                                       _mm_slli_epi16(_mm_unpacklo_epi8(spread, zero), 8)),
                        zero);
    const __m128i hi =
        _mm_cmpeq_epi16(_mm_subs_epu16(_mm_mullo_epi16(_mm_unpackhi_epi8(mx, zero), saturation),
                                       _mm_slli_epi16(_mm_unpackhi_epi8(spread, zero), 8)),
                        zero);
    const __m128i saturated = _mm_packs_epi16(lo, hi);
    const __m128i pass = _mm_and_si128(_mm_and_si128(bright, spread_ok), saturated);
    if (_mm_movemask_epi8(pass) & kPixelStarts) break;
  }
  return x;
}

// The same with AVX2, kSkipBlockAvx2 pixels per 32-byte window (pixels
// starting at bytes 0, 3, .., 30; the loads read 34 bytes from 3 x).
constexpr int kSkipBlockAvx2 = 11;
__attribute__((target("avx2"))) inline int SkipFailingAvx2(const uint8_t* bgr, int n,
                                                           const PassFloor& f) {
  if (f.max > 255 || f.spread > 255) return n;
  const __m256i floor_max = _mm256_set1_epi8(static_cast<char>(f.max));
  const __m256i floor_spread = _mm256_set1_epi8(static_cast<char>(f.spread));
  const __m256i saturation = _mm256_set1_epi16(static_cast<int16_t>(f.saturation_256));
  const __m256i zero = _mm256_setzero_si256();
  constexpr uint32_t kPixelStarts = 0x49249249;  // bytes 0, 3, .., 30
  int x = 0;
  for (; x + kSkipBlockAvx2 + 1 <= n; x += kSkipBlockAvx2) {
    const uint8_t* p = bgr + 3 * x;
    const __m256i a = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p));
    const __m256i b = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p + 1));
    const __m256i c = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p + 2));
    const __m256i mx = _mm256_max_epu8(_mm256_max_epu8(a, b), c);
    const __m256i mn = _mm256_min_epu8(_mm256_min_epu8(a, b), c);
    const __m256i spread = _mm256_subs_epu8(mx, mn);
    const __m256i bright = _mm256_cmpeq_epi8(_mm256_max_epu8(mx, floor_max), mx);
    const __m256i spread_ok = _mm256_cmpeq_epi8(_mm256_max_epu8(spread, floor_spread), spread);
    // Unpacks and packs both work per 128-bit lane: the bytes keep their order.
    const __m256i lo = _mm256_cmpeq_epi16(
        _mm256_subs_epu16(_mm256_mullo_epi16(_mm256_unpacklo_epi8(mx, zero), saturation),
                          _mm256_slli_epi16(_mm256_unpacklo_epi8(spread, zero), 8)),
        zero);
    const __m256i hi = _mm256_cmpeq_epi16(
        _mm256_subs_epu16(_mm256_mullo_epi16(_mm256_unpackhi_epi8(mx, zero), saturation),
                          _mm256_slli_epi16(_mm256_unpackhi_epi8(spread, zero), 8)),
        zero);
    const __m256i saturated = _mm256_packs_epi16(lo, hi);
    const __m256i pass = _mm256_and_si256(_mm256_and_si256(bright, spread_ok), saturated);
    if (static_cast<uint32_t>(_mm256_movemask_epi8(pass)) & kPixelStarts) break;
  }
  return x;
}

#else
constexpr bool kSkipVectorized = false;
constexpr int kSkipBlock = 1;
inline int SkipFailing(const uint8_t*, int, const PassFloor&) { return 0; }
constexpr int kSkipBlockAvx2 = 1;
inline int SkipFailingAvx2(const uint8_t*, int, const PassFloor&) { return 0; }
#endif

// A run of pixels [x0, x1] of one image row.
struct Span {
  int x0 = 0, x1 = 0;  // x1 inclusive [pixel]
};

// BoxFilterSpan's body for one radius, inlined into each instruction set's
// copy below (its loops vectorize to that set's width; integer sums, so the
// same bytes).
template <int kRadius>
__attribute__((always_inline)) inline void BoxFilterSpanBody(const uint8_t* image, size_t step,
                                                             int width, int height, int y,
                                                             Span span, uint16_t* sums,
                                                             uint8_t* out) {
  const int c0 = std::max(0, span.x0 - kRadius), c1 = std::min(width - 1, span.x1 + kRadius);
  // sums[3 (c - x0 + kRadius) + channel]: the window's column sums for
  // columns c in [x0 - kRadius, x1 + kRadius], edge columns replicated.
  uint16_t* s = sums + 3 * (c0 - span.x0 + kRadius);
  const int n = 3 * (c1 - c0 + 1);
  // All the window's rows in one pass: the sums are written once.
  const uint8_t* rows[2 * kRadius + 1];
  for (int dy = -kRadius; dy <= kRadius; ++dy) {
    rows[dy + kRadius] =
        image + static_cast<size_t>(std::clamp(y + dy, 0, height - 1)) * step + 3 * c0;
  }
  for (int i = 0; i < n; ++i) {
    uint16_t sum = 0;
    for (int t = 0; t <= 2 * kRadius; ++t) sum = static_cast<uint16_t>(sum + rows[t][i]);
    s[i] = sum;
  }
  for (uint16_t* p = sums; p < s; p += 3) std::copy(s, s + 3, p);
  for (int c = c1 + 1; c <= span.x1 + kRadius; ++c) {
    std::copy(s + n - 3, s + n, sums + 3 * (c - span.x0 + kRadius));
  }
  // The mean rounded to nearest, as OpenCV's 8-bit box filter; in 16 bits
  // (sum + area / 2 <= 121 * 255 + 60), a constant divisor, so it vectorizes.
  constexpr uint16_t kArea = (2 * kRadius + 1) * (2 * kRadius + 1);
  const int m = 3 * (span.x1 - span.x0 + 1);
  for (int j = 0; j < m; ++j) {
    uint16_t sum = kArea / 2;
    for (int t = 0; t <= 2 * kRadius; ++t) sum = static_cast<uint16_t>(sum + sums[j + 3 * t]);
    out[j] = static_cast<uint8_t>(sum / kArea);
  }
}

template <int kRadius>
void BoxFilterSpanOf(const uint8_t* image, size_t step, int width, int height, int y, Span span,
                     uint16_t* sums, uint8_t* out) {
  BoxFilterSpanBody<kRadius>(image, step, width, height, y, span, sums, out);
}

#if defined(__x86_64__) && defined(__GNUC__)
template <int kRadius>
__attribute__((target("avx2"))) void BoxFilterSpanOfAvx2(const uint8_t* image, size_t step,
                                                         int width, int height, int y, Span span,
                                                         uint16_t* sums, uint8_t* out) {
  BoxFilterSpanBody<kRadius>(image, step, width, height, y, span, sums, out);
}

#endif

// Pixels span.x0..span.x1 of row y of a BGR image (width x height pixels,
// rows `step` bytes apart) after a (2 radius + 1)^2 box filter with the
// image's edge replicated, bit for bit what cv::blur(image, out, {k, k},
// {-1, -1}, BORDER_REPLICATE) gives there, into out[3 (x - x0) + channel].
// `sums` holds 3 (x1 - x0 + 1 + 2 radius) values; radius in [1, 5]. With
// avx2 false the baseline copy runs whatever the CPU (the reference the
// AVX2 copy is tested against).
inline void BoxFilterSpan(const uint8_t* image, size_t step, int width, int height, int y,
                          Span span, int radius, uint16_t* sums, uint8_t* out, bool avx2 = true) {
#if defined(__x86_64__) && defined(__GNUC__)
  if (avx2 && HasAvx2()) {
    switch (radius) {
      case 1:
        return BoxFilterSpanOfAvx2<1>(image, step, width, height, y, span, sums, out);
      case 2:
        return BoxFilterSpanOfAvx2<2>(image, step, width, height, y, span, sums, out);
      case 3:
        return BoxFilterSpanOfAvx2<3>(image, step, width, height, y, span, sums, out);
      case 4:
        return BoxFilterSpanOfAvx2<4>(image, step, width, height, y, span, sums, out);
      default:
        return BoxFilterSpanOfAvx2<5>(image, step, width, height, y, span, sums, out);
    }
  }
#endif
  (void)avx2;
  switch (radius) {
    case 1:
      return BoxFilterSpanOf<1>(image, step, width, height, y, span, sums, out);
    case 2:
      return BoxFilterSpanOf<2>(image, step, width, height, y, span, sums, out);
    case 3:
      return BoxFilterSpanOf<3>(image, step, width, height, y, span, sums, out);
    case 4:
      return BoxFilterSpanOf<4>(image, step, width, height, y, span, sums, out);
    default:
      return BoxFilterSpanOf<5>(image, step, width, height, y, span, sums, out);
  }
}

}  // namespace corral::internal
