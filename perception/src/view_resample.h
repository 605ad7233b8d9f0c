// One row of a tag view resampled from the grey image, bilinearly as
// cv::remap does with its fixed-point maps (TagDetector's tables): the scalar
// reference and its AVX2 and AVX-512 forms, which give the same bytes.
#pragma once

#include <cstdint>
#include <cstring>

#include "corral/base/cpu_features.h"

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#endif

namespace corral::internal {

// View pixels u = 0 .. n - 1 of a row from a continuous grey image of width
// `stride`: offset[u] is the grey image's index of the pixel's 2 x 2
// neighbourhood (-1: unseen, black) and weight[u] = fx | fy << 8 the lower
// right neighbour's weights [1/32]. The neighbourhood's rows are read 4 bytes
// each (the table leaves pixels whose 4 bytes would leave the image to its
// edge list).
inline void ResampleRowScalar(const uint8_t* gray, int stride, const int32_t* offset,
                              const uint16_t* weight, int n, uint8_t* out) {
  for (int u = 0; u < n; ++u) {
    const int32_t o = offset[u];
    if (o < 0) {
      out[u] = 0;
      continue;
    }
    const int fx = weight[u] & 0xff, fy = weight[u] >> 8;
    const uint8_t* p = gray + o;
    // (sum of neighbour * (32 - fx or fx) * (32 - fy or fy) + 512) >> 10,
    // cv::remap's sum with its weights of 1/32768.
    const int top = (p[0] << 5) + (p[1] - p[0]) * fx;
    const int bottom = (p[stride] << 5) + (p[stride + 1] - p[stride]) * fx;
    out[u] = static_cast<uint8_t>(((top << 5) + (bottom - top) * fy + 512) >> 10);
  }
}

#if defined(__x86_64__) && defined(__GNUC__)
constexpr bool kResampleVectorized = true;

// The same, 8 pixels at a time with AVX2 gathers of 4 bytes a row.
__attribute__((target("avx2"))) inline void ResampleRowAvx2(const uint8_t* gray, int stride,
                                                            const int32_t* offset,
                                                            const uint16_t* weight, int n,
                                                            uint8_t* out) {
  const __m256i bytes = _mm256_set1_epi32(0xff), zero = _mm256_setzero_si256();
  const __m256i round = _mm256_set1_epi32(512);
  int u = 0;
  for (; u + 8 <= n; u += 8) {
    const __m256i o = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(offset + u));
    const __m256i seen = _mm256_cmpgt_epi32(o, _mm256_set1_epi32(-1));
    const __m256i safe = _mm256_and_si256(o, seen);  // unseen pixels read pixel 0
    const __m256i top_row = _mm256_i32gather_epi32(reinterpret_cast<const int*>(gray), safe, 1);
    const __m256i bottom_row =
        _mm256_i32gather_epi32(reinterpret_cast<const int*>(gray + stride), safe, 1);
    const __m256i w =
        _mm256_cvtepu16_epi32(_mm_loadu_si128(reinterpret_cast<const __m128i*>(weight + u)));
    const __m256i fx = _mm256_and_si256(w, bytes), fy = _mm256_srli_epi32(w, 8);
    const __m256i p00 = _mm256_and_si256(top_row, bytes);
    const __m256i p01 = _mm256_and_si256(_mm256_srli_epi32(top_row, 8), bytes);
    const __m256i p10 = _mm256_and_si256(bottom_row, bytes);
    const __m256i p11 = _mm256_and_si256(_mm256_srli_epi32(bottom_row, 8), bytes);
    const __m256i top = _mm256_add_epi32(_mm256_slli_epi32(p00, 5),
                                         _mm256_mullo_epi32(_mm256_sub_epi32(p01, p00), fx));
    const __m256i bottom = _mm256_add_epi32(_mm256_slli_epi32(p10, 5),
                                            _mm256_mullo_epi32(_mm256_sub_epi32(p11, p10), fx));
    __m256i v = _mm256_add_epi32(_mm256_slli_epi32(top, 5),
                                 _mm256_mullo_epi32(_mm256_sub_epi32(bottom, top), fy));
    v = _mm256_srli_epi32(_mm256_add_epi32(v, round), 10);
    v = _mm256_and_si256(v, seen);
    // 8 x int32 (0..255) -> 8 bytes.
    const __m256i words = _mm256_packus_epi32(v, zero);     // per 128-bit lane
    const __m256i grey = _mm256_packus_epi16(words, zero);  // 4 bytes per lane
    const uint32_t lo = static_cast<uint32_t>(_mm256_extract_epi32(grey, 0));
    const uint32_t hi = static_cast<uint32_t>(_mm256_extract_epi32(grey, 4));
    std::memcpy(out + u, &lo, 4);
    std::memcpy(out + u + 4, &hi, 4);
  }
  // GCC (12) tail-calls the scalar rest without a vzeroupper, and with the
  // ymm upper halves left dirty the SSE code that runs after it is slowed
  // (the AVX-SSE transition penalty).
  _mm256_zeroupper();
  ResampleRowScalar(gray, stride, offset + u, weight + u, n - u, out + u);
}

// 16 pixels of a row (`lanes` of them: bit i for pixel i) with AVX-512's
// masked gathers, which read nothing for unseen pixels; the masked loads and
// stores touch only the lanes' elements. The shifts and widenings are the
// maskz forms: GCC 12 warns of the undefined source of the plain ones.
__attribute__((target("avx512f,avx512bw,avx512vl"))) inline void Resample16Avx512(
    const uint8_t* gray, int stride, const int32_t* offset, const uint16_t* weight, __mmask16 lanes,
    uint8_t* out) {
  constexpr __mmask16 kAll = 0xffff;
  const __m512i bytes = _mm512_set1_epi32(0xff), round = _mm512_set1_epi32(512);
  const __m512i o = _mm512_maskz_loadu_epi32(lanes, offset);
  const __mmask16 seen = _mm512_mask_cmpgt_epi32_mask(lanes, o, _mm512_set1_epi32(-1));
  const __m512i top_row = _mm512_mask_i32gather_epi32(_mm512_setzero_si512(), seen, o, gray, 1);
  const __m512i bottom_row =
      _mm512_mask_i32gather_epi32(_mm512_setzero_si512(), seen, o, gray + stride, 1);
  const __m512i w = _mm512_maskz_cvtepu16_epi32(kAll, _mm256_maskz_loadu_epi16(lanes, weight));
  const __m512i fx = _mm512_and_si512(w, bytes), fy = _mm512_maskz_srli_epi32(kAll, w, 8);
  const __m512i p00 = _mm512_and_si512(top_row, bytes);
  const __m512i p01 = _mm512_and_si512(_mm512_maskz_srli_epi32(kAll, top_row, 8), bytes);
  const __m512i p10 = _mm512_and_si512(bottom_row, bytes);
  const __m512i p11 = _mm512_and_si512(_mm512_maskz_srli_epi32(kAll, bottom_row, 8), bytes);
  const __m512i top = _mm512_add_epi32(_mm512_maskz_slli_epi32(kAll, p00, 5),
                                       _mm512_mullo_epi32(_mm512_sub_epi32(p01, p00), fx));
  const __m512i bottom = _mm512_add_epi32(_mm512_maskz_slli_epi32(kAll, p10, 5),
                                          _mm512_mullo_epi32(_mm512_sub_epi32(p11, p10), fx));
  __m512i v = _mm512_add_epi32(_mm512_maskz_slli_epi32(kAll, top, 5),
                               _mm512_mullo_epi32(_mm512_sub_epi32(bottom, top), fy));
  v = _mm512_maskz_srli_epi32(kAll, _mm512_add_epi32(v, round), 10);
  // Unseen lanes come out 0; lanes outside `lanes` are not written.
  _mm_mask_storeu_epi8(out, lanes, _mm512_maskz_cvtepi32_epi8(seen, v));
}

// The row 16 pixels at a time, the rest in one masked step.
__attribute__((target("avx512f,avx512bw,avx512vl"))) inline void ResampleRowAvx512(
    const uint8_t* gray, int stride, const int32_t* offset, const uint16_t* weight, int n,
    uint8_t* out) {
  int u = 0;
  for (; u + 16 <= n; u += 16) {
    Resample16Avx512(gray, stride, offset + u, weight + u, 0xffff, out + u);
  }
  if (u < n) {
    Resample16Avx512(gray, stride, offset + u, weight + u,
                     static_cast<__mmask16>((1u << (n - u)) - 1), out + u);
  }
  _mm256_zeroupper();  // as in ResampleRowAvx2
}

#else
constexpr bool kResampleVectorized = false;
#endif

// The fastest form the CPU runs.
inline void ResampleRow(const uint8_t* gray, int stride, const int32_t* offset,
                        const uint16_t* weight, int n, uint8_t* out) {
#if defined(__x86_64__) && defined(__GNUC__)
  if (HasAvx512()) return ResampleRowAvx512(gray, stride, offset, weight, n, out);
  if (HasAvx2()) return ResampleRowAvx2(gray, stride, offset, weight, n, out);
#endif
  ResampleRowScalar(gray, stride, offset, weight, n, out);
}

}  // namespace corral::internal
