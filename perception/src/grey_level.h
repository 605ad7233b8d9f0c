// The grey level of a BGR pixel as cv::cvtColor's COLOR_BGR2GRAY (and
// COLOR_BGRA2GRAY) computes it for 8-bit images, so that a detector can read
// single pixels of a colour frame without converting it whole; and the
// histogram of the grey levels of chosen pixels, as the scalar reference and
// an AVX-512 form that counts the same.
#pragma once

#include <cstddef>
#include <cstdint>

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#endif

namespace corral::internal {

// cv::cvtColor's fixed-point luma for 8 bits: 0.114 B + 0.587 G + 0.299 R in
// units of 2^-15 (3735, 19235, 9798, summing to 2^15), rounded to nearest.
inline uint8_t GreyLevel(uint8_t b, uint8_t g, uint8_t r) {
  return static_cast<uint8_t>((b * 3735 + g * 19235 + r * 9798 + (1 << 14)) >> 15);
}

// Adds one to histogram[g] for the grey level g of each of the n pixels
// index[0 .. n - 1] of a continuous 8-bit image of `pixels` pixels of
// `channels` channels: 1 (the level itself), 3 (BGR) or 4 (BGRA, alpha
// ignored). Precondition: every index lies in [0, pixels).
inline void GreyHistogramScalar(const uint8_t* image, int channels, const int32_t* index, size_t n,
                                int* histogram) {
  if (channels == 1) {
    for (size_t k = 0; k < n; ++k) ++histogram[image[index[k]]];
    return;
  }
  const size_t step = static_cast<size_t>(channels);
  for (size_t k = 0; k < n; ++k) {
    const uint8_t* p = image + step * static_cast<size_t>(index[k]);
    ++histogram[GreyLevel(p[0], p[1], p[2])];
  }
}

#if defined(__x86_64__) && defined(__GNUC__)
// The same, the grey levels of a colour image 16 pixels at a time: each
// pixel's 4 bytes gathered, B and R weighed in one multiply-add of 16-bit
// pairs and G in another (the weights fit int16), summed in 32 bits as
// GreyLevel sums. A block with a BGR pixel whose 4th byte would lie past the
// image (the last pixel) goes to the scalar loop; grey images too. The
// shifts and narrowing are the maskz forms: GCC 12 warns of the undefined
// source of the plain ones.
__attribute__((target("avx512f,avx512bw"))) inline void GreyHistogramAvx512(
    const uint8_t* image, int channels, size_t pixels, const int32_t* index, size_t n,
    int* histogram) {
  if (channels == 1) return GreyHistogramScalar(image, channels, index, n, histogram);
  // The largest index whose 4 bytes from channels * index lie in the image.
  const int64_t bytes = static_cast<int64_t>(pixels) * channels;
  const int64_t last = bytes >= 4 ? (bytes - 4) / channels : -1;
  const __m512i limit = _mm512_set1_epi32(static_cast<int32_t>(last));
  const __m512i pair_mask = _mm512_set1_epi32(0x00ff00ff);
  const __m512i b_r = _mm512_set1_epi32(3735 | 9798 << 16), g_0 = _mm512_set1_epi32(19235);
  const __m512i round = _mm512_set1_epi32(1 << 14);
  alignas(64) uint8_t grey[16];
  size_t k = 0;
  for (; k + 16 <= n; k += 16) {
    __m512i i = _mm512_loadu_si512(index + k);
    if (_mm512_cmpgt_epi32_mask(i, limit)) {
      GreyHistogramScalar(image, channels, index + k, 16, histogram);
      continue;
    }
    i = channels == 3 ? _mm512_add_epi32(i, _mm512_add_epi32(i, i)) : _mm512_add_epi32(i, i);
    if (channels == 4) i = _mm512_add_epi32(i, i);
    const __m512i q =
        _mm512_mask_i32gather_epi32(_mm512_setzero_si512(), 0xffff, i, image, 1);  // B G R x
    const __m512i br = _mm512_and_si512(q, pair_mask);  // B, R as 16-bit pairs
    const __m512i gx = _mm512_and_si512(_mm512_maskz_srli_epi16(~0u, q, 8), pair_mask);  // G, x
    const __m512i sum = _mm512_add_epi32(
        _mm512_add_epi32(_mm512_madd_epi16(br, b_r), _mm512_madd_epi16(gx, g_0)), round);
    _mm_store_si128(reinterpret_cast<__m128i*>(grey),
                    _mm512_maskz_cvtepi32_epi8(0xffff, _mm512_maskz_srli_epi32(0xffff, sum, 15)));
    for (int j = 0; j < 16; ++j) ++histogram[grey[j]];
  }
  GreyHistogramScalar(image, channels, index + k, n - k, histogram);
}

inline bool GreyHistogramHasAvx512() {
  static const bool has = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw");
  return has;
}
#endif

// The fastest form the CPU runs.
inline void GreyHistogram(const uint8_t* image, int channels, size_t pixels, const int32_t* index,
                          size_t n, int* histogram) {
#if defined(__x86_64__) && defined(__GNUC__)
  if (GreyHistogramHasAvx512()) {
    return GreyHistogramAvx512(image, channels, pixels, index, n, histogram);
  }
#endif
  GreyHistogramScalar(image, channels, index, n, histogram);
}

}  // namespace corral::internal
