// One row of a tag view resampled from the grey image, bilinearly as
// cv::remap does with its fixed-point maps (TagDetector's tables): the scalar
// reference and its AVX2 and AVX-512 forms, which give the same bytes. They
// read the image's pairs (MakePairRow), in which a pixel's 2 x 2
// neighbourhood is one 4-byte word: one gather a pixel instead of two.
#pragma once

#include <cstdint>
#include <cstring>

#include "corral/base/cpu_features.h"

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#endif

namespace corral::internal {

// Row y's pairs of a grey image: pairs[x] = row[x] | below[x] << 8, each
// pixel with the one under it (below null: the last row, 0 under it), so
// that the 4 bytes at pairs + o hold the 2 x 2 neighbourhood at o.
inline void MakePairRowScalar(const uint8_t* row, const uint8_t* below, int n, uint16_t* pairs) {
  if (!below) {
    for (int x = 0; x < n; ++x) pairs[x] = row[x];
    return;
  }
  for (int x = 0; x < n; ++x) pairs[x] = static_cast<uint16_t>(row[x] | below[x] << 8);
}

#if defined(__x86_64__) && defined(__GNUC__)
// The same loops, which GCC vectorizes 32 pixels at a time with AVX2.
__attribute__((target("avx2"))) inline void MakePairRowAvx2(const uint8_t* row,
                                                            const uint8_t* below, int n,
                                                            uint16_t* pairs) {
  if (!below) {
    for (int x = 0; x < n; ++x) pairs[x] = row[x];
    return;
  }
  for (int x = 0; x < n; ++x) pairs[x] = static_cast<uint16_t>(row[x] | below[x] << 8);
}
#endif

inline void MakePairRow(const uint8_t* row, const uint8_t* below, int n, uint16_t* pairs) {
#if defined(__x86_64__) && defined(__GNUC__)
  if (HasAvx2()) return MakePairRowAvx2(row, below, n, pairs);
#endif
  MakePairRowScalar(row, below, n, pairs);
}

// View pixels u = 0 .. n - 1 of a row from the pair image of a continuous
// grey image: offset[u] is the image's index of the pixel's 2 x 2
// neighbourhood (-1: unseen, black), whose pairs o and o + 1 lie in the
// image, and weight[u] = fx | fy << 8 the lower right neighbour's weights
// [1/32].
inline void ResampleRowScalar(const uint16_t* pairs, const int32_t* offset, const uint16_t* weight,
                              int n, uint8_t* out) {
  for (int u = 0; u < n; ++u) {
    const int32_t o = offset[u];
    if (o < 0) {
      out[u] = 0;
      continue;
    }
    const int fx = weight[u] & 0xff, fy = weight[u] >> 8;
    const int p00 = pairs[o] & 0xff, p10 = pairs[o] >> 8;
    const int p01 = pairs[o + 1] & 0xff, p11 = pairs[o + 1] >> 8;
    // (sum of neighbour * (32 - fx or fx) * (32 - fy or fy) + 512) >> 10,
    // cv::remap's sum with its weights of 1/32768.
    const int top = (p00 << 5) + (p01 - p00) * fx;
    const int bottom = (p10 << 5) + (p11 - p10) * fx;
    out[u] = static_cast<uint8_t>(((top << 5) + (bottom - top) * fy + 512) >> 10);
  }
}

#if defined(__x86_64__) && defined(__GNUC__)
constexpr bool kResampleVectorized = true;

// The same, 8 pixels at a time: one AVX2 gather of each neighbourhood's 4
// bytes (p00 p10 p01 p11), then the sum as two exact multiply-adds, the
// columns p0 (32 - fy) + p1 fy as words and left (32 - fx) + right fx as an
// int32 (at most 255 32 32): the scalar sum's integers in another order.
__attribute__((target("avx2"))) inline void ResampleRowAvx2(const uint16_t* pairs,
                                                            const int32_t* offset,
                                                            const uint16_t* weight, int n,
                                                            uint8_t* out) {
  const __m256i k32 = _mm256_set1_epi32(32), zero = _mm256_setzero_si256();
  int u = 0;
  for (; u + 8 <= n; u += 8) {
    const __m256i o = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(offset + u));
    const __m256i seen = _mm256_cmpgt_epi32(o, _mm256_set1_epi32(-1));
    const __m256i safe = _mm256_and_si256(o, seen);  // unseen pixels read pixel 0
    const __m256i quad = _mm256_i32gather_epi32(reinterpret_cast<const int*>(pairs), safe, 2);
    const __m256i w =
        _mm256_cvtepu16_epi32(_mm_loadu_si128(reinterpret_cast<const __m128i*>(weight + u)));
    const __m256i fx = _mm256_and_si256(w, _mm256_set1_epi32(0xff)), fy = _mm256_srli_epi32(w, 8);
    // Bytes (32 - fy, fy) twice; words (32 - fx, fx).
    const __m256i wy_word = _mm256_add_epi32(_mm256_slli_epi32(fy, 8), _mm256_sub_epi32(k32, fy));
    const __m256i wy = _mm256_or_si256(wy_word, _mm256_slli_epi32(wy_word, 16));
    const __m256i wx = _mm256_add_epi32(_mm256_slli_epi32(fx, 16), _mm256_sub_epi32(k32, fx));
    __m256i v = _mm256_madd_epi16(_mm256_maddubs_epi16(quad, wy), wx);
    v = _mm256_srli_epi32(_mm256_add_epi32(v, _mm256_set1_epi32(512)), 10);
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
  ResampleRowScalar(pairs, offset + u, weight + u, n - u, out + u);
}

// 16 pixels of a row (`lanes` of them: bit i for pixel i) with AVX-512's
// masked gather, which reads nothing for unseen pixels; the masked loads and
// stores touch only the lanes' elements. The shifts and widenings are the
// maskz forms: GCC 12 warns of the undefined source of the plain ones.
__attribute__((target("avx512f,avx512bw,avx512vl"))) inline void Resample16Avx512(
    const uint16_t* pairs, const int32_t* offset, const uint16_t* weight, __mmask16 lanes,
    uint8_t* out) {
  constexpr __mmask16 kAll = 0xffff;
  const __m512i k32 = _mm512_set1_epi32(32);
  const __m512i o = _mm512_maskz_loadu_epi32(lanes, offset);
  const __mmask16 seen = _mm512_mask_cmpgt_epi32_mask(lanes, o, _mm512_set1_epi32(-1));
  const __m512i quad = _mm512_mask_i32gather_epi32(_mm512_setzero_si512(), seen, o, pairs, 2);
  const __m512i w = _mm512_maskz_cvtepu16_epi32(kAll, _mm256_maskz_loadu_epi16(lanes, weight));
  const __m512i fx = _mm512_and_si512(w, _mm512_set1_epi32(0xff));
  const __m512i fy = _mm512_maskz_srli_epi32(kAll, w, 8);
  // Bytes (32 - fy, fy) twice; words (32 - fx, fx).
  const __m512i wy_word =
      _mm512_add_epi32(_mm512_maskz_slli_epi32(kAll, fy, 8), _mm512_sub_epi32(k32, fy));
  const __m512i wy = _mm512_or_si512(wy_word, _mm512_maskz_slli_epi32(kAll, wy_word, 16));
  const __m512i wx =
      _mm512_add_epi32(_mm512_maskz_slli_epi32(kAll, fx, 16), _mm512_sub_epi32(k32, fx));
  __m512i v = _mm512_madd_epi16(_mm512_maddubs_epi16(quad, wy), wx);
  v = _mm512_maskz_srli_epi32(kAll, _mm512_add_epi32(v, _mm512_set1_epi32(512)), 10);
  // Unseen lanes come out 0; lanes outside `lanes` are not written.
  _mm_mask_storeu_epi8(out, lanes, _mm512_maskz_cvtepi32_epi8(seen, v));
}

// The row 16 pixels at a time, the rest in one masked step.
__attribute__((target("avx512f,avx512bw,avx512vl"))) inline void ResampleRowAvx512(
    const uint16_t* pairs, const int32_t* offset, const uint16_t* weight, int n, uint8_t* out) {
  int u = 0;
  for (; u + 16 <= n; u += 16) {
    Resample16Avx512(pairs, offset + u, weight + u, 0xffff, out + u);
  }
  if (u < n) {
    Resample16Avx512(pairs, offset + u, weight + u, static_cast<__mmask16>((1u << (n - u)) - 1),
                     out + u);
  }
  _mm256_zeroupper();  // as in ResampleRowAvx2
}

#else
constexpr bool kResampleVectorized = false;
#endif

// The fastest form the CPU runs.
inline void ResampleRow(const uint16_t* pairs, const int32_t* offset, const uint16_t* weight, int n,
                        uint8_t* out) {
#if defined(__x86_64__) && defined(__GNUC__)
  if (HasAvx512()) return ResampleRowAvx512(pairs, offset, weight, n, out);
  if (HasAvx2()) return ResampleRowAvx2(pairs, offset, weight, n, out);
#endif
  ResampleRowScalar(pairs, offset, weight, n, out);
}

}  // namespace corral::internal
