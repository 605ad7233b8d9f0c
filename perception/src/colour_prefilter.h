// The colour collar detector's per-pixel stage, made cheap: the box
// smoothing of the pixels it classifies only (cv::blur's grey levels), and a
// vectorized pre-test of which pixels of a BGR row certainly fail the
// saturation and value floors of every colour range, so that Detect
// classifies only the others one by one.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include <opencv2/core/mat.hpp>

#if defined(__x86_64__) && defined(__GNUC__)
#include <emmintrin.h>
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
#else
constexpr bool kSkipVectorized = false;
constexpr int kSkipBlock = 1;
inline int SkipFailing(const uint8_t*, int, const PassFloor&) { return 0; }
#endif

// A run of pixels [x0, x1] of one image row.
struct Span {
  int x0 = 0, x1 = 0;  // x1 inclusive [pixel]
};

// The mean of the (2 radius + 1)^2 box around each pixel of `spans` of a
// CV_8UC3 image, the image's edge pixels repeated beyond it: cv::blur with
// BORDER_REPLICATE on the whole image, its grey levels (the sum over the box
// count, rounded to nearest) but only at those pixels. spans[y] are the
// spans of image row y0 + y, their x in [0, image.cols); row y of *out
// (image.cols wide, CV_8UC3, allocated) holds them, its other pixels
// undefined. Precondition: 1 <= radius <= 8, rows y0 .. y0 + spans.size() - 1
// in the image.
inline void BoxBlurSpans(const cv::Mat& image, int y0, const std::vector<std::vector<Span>>& spans,
                         int radius, cv::Mat* out) {
  if (!(image.type() == CV_8UC3 && radius >= 1 && radius <= 8 && y0 >= 0 &&
        y0 + static_cast<int>(spans.size()) <= image.rows)) {
    std::fprintf(stderr,
                 "BoxBlurSpans: needs a CV_8UC3 image, radius in 1..8 and rows inside it\n");
    std::abort();
  }
  out->create(static_cast<int>(spans.size()), image.cols, CV_8UC3);
  const int k = 2 * radius + 1;
  const float inverse = 1.0f / static_cast<float>(k * k);
  std::vector<uint16_t> column;  // per byte: the sum over k rows (< 2^16)
  std::vector<uint32_t> box;
  std::vector<const uint8_t*> rows(k);
  for (int y = 0; y < static_cast<int>(spans.size()); ++y) {
    for (int d = 0; d < k; ++d)
      rows[d] = image.ptr<uint8_t>(std::clamp(y0 + y + d - radius, 0, image.rows - 1));
    uint8_t* dst = out->ptr<uint8_t>(y);
    for (const Span& span : spans[y]) {
      // Columns span.x0 - radius .. span.x1 + radius, clamped to the image.
      const int a = std::max(0, span.x0 - radius), b = std::min(image.cols - 1, span.x1 + radius);
      const int left = a - (span.x0 - radius), n = span.x1 - span.x0 + 1 + 2 * radius;
      column.assign(3 * static_cast<size_t>(n), 0);
      uint16_t* c = column.data() + 3 * left;
      const int bytes = 3 * (b - a + 1);
      for (int d = 0; d < k; ++d) {
        const uint8_t* r = rows[d] + 3 * a;
        for (int i = 0; i < bytes; ++i) c[i] = static_cast<uint16_t>(c[i] + r[i]);
      }
      for (int i = 0; i < 3 * left; ++i) column[i] = c[i % 3];
      for (int i = 3 * left + bytes; i < 3 * n; ++i)
        column[i] = column[3 * left + bytes - 3 + i % 3];
      const int out_bytes = 3 * (span.x1 - span.x0 + 1);
      uint8_t* o = dst + 3 * span.x0;
      if (radius == 1) {
        // The default, in 16 bits: round(s / 9) = (s + 4) 7282 >> 16 for
        // every s <= 9 * 255 (checked exhaustively by the tests).
        const uint16_t* s = column.data();
        for (int i = 0; i < out_bytes; ++i) {
          const uint32_t sum = static_cast<uint32_t>(s[i] + s[i + 3] + s[i + 6]) + 4;
          o[i] = static_cast<uint8_t>((sum * 7282u) >> 16);
        }
        continue;
      }
      box.assign(out_bytes, 0);
      for (int d = 0; d < k; ++d) {
        const uint16_t* s = column.data() + 3 * d;
        for (int i = 0; i < out_bytes; ++i) box[i] += s[i];
      }
      // Rounded to nearest in float: a sum over an odd count is never half
      // way, and float's error stays far below the 1 / (2 area) between.
      for (int i = 0; i < out_bytes; ++i) {
        o[i] = static_cast<uint8_t>(static_cast<int>(static_cast<float>(box[i]) * inverse + 0.5f));
      }
    }
  }
}

}  // namespace corral::internal
