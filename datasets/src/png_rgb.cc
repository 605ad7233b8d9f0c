// 8-bit RGB PNG -> BGR cv::Mat (PNG spec, ISO/IEC 15948): the zlib stream
// inflated whole by libdeflate, or by zlib a band of rows at a time.
#include "png_rgb.h"

#include <libdeflate.h>
#include <zlib.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <memory>
#include <type_traits>

#include "corral/base/cpu_features.h"

#if defined(__x86_64__) && defined(__GNUC__)
#include <smmintrin.h>
#endif

namespace corral::internal {
namespace {

uint32_t Be32(const uint8_t* p) {
  return uint32_t{p[0]} << 24 | uint32_t{p[1]} << 16 | uint32_t{p[2]} << 8 | uint32_t{p[3]};
}

// One chunk: its type and data within the file's bytes.
struct Chunk {
  uint32_t type = 0;
  const uint8_t* data = nullptr;
  uint32_t size = 0;
};

constexpr uint32_t Tag(const char (&s)[5]) {
  return uint32_t{static_cast<uint8_t>(s[0])} << 24 | uint32_t{static_cast<uint8_t>(s[1])} << 16 |
         uint32_t{static_cast<uint8_t>(s[2])} << 8 | uint32_t{static_cast<uint8_t>(s[3])};
}

// The filtered rows inflated per inflate() call, at most [bytes]: whole
// rows, at least one. 32 KiB up to a whole 1024 x 768 frame decode alike;
// this much stays in L2 while its rows are unfiltered.
constexpr size_t kBandBytes = 256 * 1024;

// Reverses one row's filter (spec section 9.2) from byte i0 on (a pixel
// boundary; the pixels before it already in `out`) and swaps RGB to BGR in
// the same pass: `in` is the filtered RGB row (n = 3 * width bytes), `prior`
// the previous row's reconstructed BGR pixels (zeros above the first), `out`
// this row's BGR pixels. The filters work byte by byte with one pixel (3
// bytes) between a byte and its left neighbour a, so they commute with
// swapping the channels within each pixel. Sub, Average and Paeth depend on
// the pixel just written: each keeps it in registers (a0..a2, BGR) rather
// than reloading it.
bool UnfilterScalar(int filter, const uint8_t* in, const uint8_t* prior, uint8_t* out, size_t i0,
                    size_t n) {
  // The left pixel a (BGR) of byte i0, and its prior c (Paeth).
  const auto left = [&](const uint8_t* row, int k) { return i0 >= 3 ? row[i0 - 3 + k] : 0; };
  switch (filter) {
    case 0:  // None: x
      for (size_t i = i0; i < n; i += 3) {
        out[i] = in[i + 2];
        out[i + 1] = in[i + 1];
        out[i + 2] = in[i];
      }
      return true;
    case 1: {  // Sub: x + a
      uint8_t a0 = left(out, 0), a1 = left(out, 1), a2 = left(out, 2);
      for (size_t i = i0; i < n; i += 3) {
        out[i] = a0 = static_cast<uint8_t>(in[i + 2] + a0);
        out[i + 1] = a1 = static_cast<uint8_t>(in[i + 1] + a1);
        out[i + 2] = a2 = static_cast<uint8_t>(in[i] + a2);
      }
      return true;
    }
    case 2:  // Up: x + b
      for (size_t i = i0; i < n; i += 3) {
        out[i] = static_cast<uint8_t>(in[i + 2] + prior[i]);
        out[i + 1] = static_cast<uint8_t>(in[i + 1] + prior[i + 1]);
        out[i + 2] = static_cast<uint8_t>(in[i] + prior[i + 2]);
      }
      return true;
    case 3: {  // Average: x + floor((a + b) / 2)
      unsigned a0 = left(out, 0), a1 = left(out, 1), a2 = left(out, 2);
      for (size_t i = i0; i < n; i += 3) {
        out[i] = static_cast<uint8_t>(a0 = (in[i + 2] + ((a0 + prior[i]) >> 1)) & 0xff);
        out[i + 1] = static_cast<uint8_t>(a1 = (in[i + 1] + ((a1 + prior[i + 1]) >> 1)) & 0xff);
        out[i + 2] = static_cast<uint8_t>(a2 = (in[i] + ((a2 + prior[i + 2]) >> 1)) & 0xff);
      }
      return true;
    }
    case 4: {  // Paeth: x + whichever of a, b, c is nearest a + b - c
      // The spec's choice (pa = |p - a| <= pb, pc: a; else pb <= pc: b; else
      // c) without the three distances: lo, hi = min, max(a, b); p lies
      // nearer c than both when hi <= 3c - a - b, nearer hi when 3c - a - b
      // <= lo (equal to the spec's for all 2^24 inputs; stb_image's form).
      // Branch-free (conditional moves): the choice is data dependent and
      // unpredictable on noisy images.
      const auto paeth = [](int a, int b, int c) {
        const int thresh = 3 * c - (a + b);
        const int lo = std::min(a, b), hi = std::max(a, b);
        const int t0 = hi <= thresh ? lo : c;
        return thresh <= lo ? hi : t0;
      };
      int a0 = left(out, 0), a1 = left(out, 1), a2 = left(out, 2);
      int c0 = left(prior, 0), c1 = left(prior, 1), c2 = left(prior, 2);
      for (size_t i = i0; i < n; i += 3) {
        const int b0 = prior[i], b1 = prior[i + 1], b2 = prior[i + 2];
        out[i] = static_cast<uint8_t>(a0 = (in[i + 2] + paeth(a0, b0, c0)) & 0xff);
        out[i + 1] = static_cast<uint8_t>(a1 = (in[i + 1] + paeth(a1, b1, c1)) & 0xff);
        out[i + 2] = static_cast<uint8_t>(a2 = (in[i] + paeth(a2, b2, c2)) & 0xff);
        c0 = b0;
        c1 = b1;
        c2 = b2;
      }
      return true;
    }
    default:
      return false;
  }
}

#if defined(__x86_64__) && defined(__GNUC__)
// SSE2 (x86-64's baseline) on blocks of 5 pixels: 16 bytes loaded, the first
// 15 used; a block starts at byte i only while i + 16 <= n, so no load or
// store leaves the rows, and the scalar code takes the last pixels. Returns
// the byte the scalar code goes on from.

__m128i Load16(const uint8_t* p) { return _mm_loadu_si128(reinterpret_cast<const __m128i*>(p)); }

// Bytes 0..14 of v, five RGB pixels, as BGR (byte 15: 0).
__m128i SwapRedBlue(__m128i v) {
  const __m128i green = _mm_setr_epi8(0, -1, 0, 0, -1, 0, 0, -1, 0, 0, -1, 0, 0, -1, 0, 0);
  const __m128i blue = _mm_setr_epi8(-1, 0, 0, -1, 0, 0, -1, 0, 0, -1, 0, 0, -1, 0, 0, 0);
  const __m128i red = _mm_setr_epi8(0, 0, -1, 0, 0, -1, 0, 0, -1, 0, 0, -1, 0, 0, -1, 0);
  return _mm_or_si128(_mm_and_si128(v, green),
                      _mm_or_si128(_mm_and_si128(_mm_srli_si128(v, 2), blue),
                                   _mm_and_si128(_mm_slli_si128(v, 2), red)));
}

// None and Up: 5 pixels a step, each independent of the others.
size_t UnfilterNoneUpSse2(bool up, const uint8_t* in, const uint8_t* prior, uint8_t* out,
                          size_t n) {
  size_t i = 0;
  for (; i + 16 <= n; i += 15) {
    __m128i x = SwapRedBlue(Load16(in + i));
    if (up) x = _mm_add_epi8(x, Load16(prior + i));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(out + i), x);
  }
  return i;
}

// Pixel k of a block: `step` makes the new left pixel a from x (this pixel,
// filtered, BGR) and b (its prior), both in the low 3 bytes (the bytes above
// are don't-cares, lane by lane); `put` gives the pixel to store from a, 4
// bytes at out, the fourth overwritten by the next pixel.
template <int k, typename Step, typename Put>
void BlockPixel(__m128i x, __m128i b, uint8_t* out, __m128i* a, Step step, Put put) {
  *a = step(*a, _mm_srli_si128(x, 3 * k), _mm_srli_si128(b, 3 * k));
  const int v = _mm_cvtsi128_si32(put(*a));
  std::memcpy(out + 3 * k, &v, 4);
}

// The filters that chain through the left pixel a (Sub, Average, Paeth), a
// row of each as blocks of 5 pixels: Block(i) reverses bytes i .. i + 14
// (16 read, 15 used; only while i + 16 <= n), the state carried from the
// block before; the row's last pixels are the scalar code's.

// Sub (a + x) and Average, a pixel at a time, the three channels in one
// register. Average on complements: floor((a + b) / 2) = ~pavgb(~a, ~b), as
// pavgb rounds up; so with a and b kept as ~a and ~b the new left pixel ~(x +
// floor((a + b) / 2)) is pavgb(~a, ~b) - x, two steps per pixel in the chain
// through a.
template <bool kAverage>
struct LeftRow {
  const uint8_t* in;
  const uint8_t* prior;
  uint8_t* out;
  __m128i a = kAverage ? _mm_set1_epi8(-1) : _mm_setzero_si128();  // ~a for Average

  void Block(size_t i) {
    const __m128i ones = _mm_set1_epi8(-1);
    const __m128i x = SwapRedBlue(Load16(in + i));
    const __m128i b = kAverage ? _mm_xor_si128(Load16(prior + i), ones) : _mm_setzero_si128();
    const auto step = [](__m128i a, __m128i x, __m128i b) {
      return kAverage ? _mm_sub_epi8(_mm_avg_epu8(a, b), x) : _mm_add_epi8(a, x);
    };
    const auto put = [ones](__m128i a) { return kAverage ? _mm_xor_si128(a, ones) : a; };
    BlockPixel<0>(x, b, out + i, &a, step, put);
    BlockPixel<1>(x, b, out + i, &a, step, put);
    BlockPixel<2>(x, b, out + i, &a, step, put);
    BlockPixel<3>(x, b, out + i, &a, step, put);
    BlockPixel<4>(x, b, out + i, &a, step, put);
  }
};

// Paeth's pixel k of a block, in 16-bit lanes (3c - a - b needs 11 bits):
// a and c (the left pixel and the one above it) carried from the pixel
// before; the choice as the scalar code makes it, with masks for its two
// conditional moves.
template <int k>
void PaethPixel(__m128i x8, __m128i b8, uint8_t* out, __m128i* a, __m128i* c) {
  const __m128i zero = _mm_setzero_si128();
  const __m128i x = _mm_unpacklo_epi8(_mm_srli_si128(x8, 3 * k), zero);
  const __m128i b = _mm_unpacklo_epi8(_mm_srli_si128(b8, 3 * k), zero);
  const __m128i thresh =
      _mm_sub_epi16(_mm_sub_epi16(_mm_add_epi16(*c, _mm_add_epi16(*c, *c)), b), *a);
  const __m128i lo = _mm_min_epi16(*a, b), hi = _mm_max_epi16(*a, b);
  const __m128i above = _mm_cmpgt_epi16(hi, thresh);  // hi > 3c - a - b: c, else lo
  const __m128i t0 = _mm_or_si128(_mm_and_si128(above, *c), _mm_andnot_si128(above, lo));
  const __m128i below = _mm_cmpgt_epi16(thresh, lo);  // 3c - a - b > lo: t0, else hi
  const __m128i predictor = _mm_or_si128(_mm_and_si128(below, t0), _mm_andnot_si128(below, hi));
  *a = _mm_and_si128(_mm_add_epi16(x, predictor), _mm_set1_epi16(0xff));
  *c = b;
  const int v = _mm_cvtsi128_si32(_mm_packus_epi16(*a, *a));
  std::memcpy(out + 3 * k, &v, 4);
}

struct PaethRow {
  const uint8_t* in;
  const uint8_t* prior;
  uint8_t* out;
  __m128i a = _mm_setzero_si128(), c = _mm_setzero_si128();

  void Block(size_t i) {
    const __m128i x = SwapRedBlue(Load16(in + i)), b = Load16(prior + i);
    PaethPixel<0>(x, b, out + i, &a, &c);
    PaethPixel<1>(x, b, out + i, &a, &c);
    PaethPixel<2>(x, b, out + i, &a, &c);
    PaethPixel<3>(x, b, out + i, &a, &c);
    PaethPixel<4>(x, b, out + i, &a, &c);
  }
};

// PaethPixel with SSE4.1, where the CPU has it: pblendvb for the two
// conditional moves, x + predictor as a byte add (both below 256, so the
// 16-bit lanes' high bytes stay 0 without a mask), which takes the chain
// through a from 8 steps a pixel to 5; and pshufb takes pixel k's three
// bytes out of the block as 16-bit lanes in one step (x's swapped to BGR on
// the way). The rows of camera images are mostly Paeth's, and its chain was
// most of their decoding.
#define CORRAL_SSE41 __attribute__((target("sse4.1")))
// The loops compiled for SSE4.1 (flatten: the rows' blocks inline into them).
#define CORRAL_SSE41_LOOP __attribute__((target("sse4.1"), flatten))

// x8 the block's filtered bytes (RGB), b8 its prior's (BGR).
template <int k>
CORRAL_SSE41 inline void PaethPixelSse41(__m128i x8, __m128i b8, uint8_t* out, __m128i* a,
                                         __m128i* c) {
  constexpr char p = 3 * k, z = -1;  // pixel k's first byte; -1: a zero
  const __m128i x =
      _mm_shuffle_epi8(x8, _mm_setr_epi8(p + 2, z, p + 1, z, p, z, z, z, z, z, z, z, z, z, z, z));
  const __m128i b =
      _mm_shuffle_epi8(b8, _mm_setr_epi8(p, z, p + 1, z, p + 2, z, z, z, z, z, z, z, z, z, z, z));
  const __m128i thresh =
      _mm_sub_epi16(_mm_sub_epi16(_mm_add_epi16(*c, _mm_add_epi16(*c, *c)), b), *a);
  const __m128i lo = _mm_min_epi16(*a, b), hi = _mm_max_epi16(*a, b);
  const __m128i t0 = _mm_blendv_epi8(lo, *c, _mm_cmpgt_epi16(hi, thresh));
  const __m128i predictor = _mm_blendv_epi8(hi, t0, _mm_cmpgt_epi16(thresh, lo));
  *a = _mm_add_epi8(x, predictor);
  *c = b;
  const int v = _mm_cvtsi128_si32(_mm_packus_epi16(*a, *a));
  std::memcpy(out + 3 * k, &v, 4);
}

struct PaethRowSse41 {
  const uint8_t* in;
  const uint8_t* prior;
  uint8_t* out;
  __m128i a = _mm_setzero_si128(), c = _mm_setzero_si128();

  CORRAL_SSE41 void Block(size_t i) {
    const __m128i x = Load16(in + i), b = Load16(prior + i);
    PaethPixelSse41<0>(x, b, out + i, &a, &c);
    PaethPixelSse41<1>(x, b, out + i, &a, &c);
    PaethPixelSse41<2>(x, b, out + i, &a, &c);
    PaethPixelSse41<3>(x, b, out + i, &a, &c);
    PaethPixelSse41<4>(x, b, out + i, &a, &c);
  }
};

// The blocks of a row of n bytes: (n - 16) / 15 + 1 from n = 16 on.
size_t Blocks(size_t n) { return n < 16 ? 0 : (n - 16) / 15 + 1; }

// Calls f with the row of a chained filter (1, 3, 4; Paeth's as `Paeth`);
// false for others.
template <typename Paeth, typename F>
bool WithChainedRow(int filter, const uint8_t* in, const uint8_t* prior, uint8_t* out, F f) {
  switch (filter) {
    case 1:
      f(LeftRow<false>{in, prior, out});
      return true;
    case 3:
      f(LeftRow<true>{in, prior, out});
      return true;
    case 4:
      f(Paeth{in, prior, out});
      return true;
    default:
      return false;
  }
}

template <typename Row>
void RowBlocks(Row row, size_t blocks) {
  for (size_t j = 0; j < blocks; ++j) row.Block(15 * j);
}

// RowBlocks compiled for SSE4.1, so that PaethRowSse41's blocks inline.
template <typename Row>
CORRAL_SSE41_LOOP void RowBlocksSse41(Row row, size_t blocks) {
  RowBlocks(row, blocks);
}

// With SSE4.1's Paeth when `sse41` (and the CPU has it).
size_t UnfilterSse2(int filter, const uint8_t* in, const uint8_t* prior, uint8_t* out, size_t n,
                    bool sse41) {
  if (filter == 0 || filter == 2) return UnfilterNoneUpSse2(filter == 2, in, prior, out, n);
  const size_t blocks = Blocks(n);
  const bool chained =
      sse41 && HasSse41()
          ? WithChainedRow<PaethRowSse41>(filter, in, prior, out,
                                          [blocks](auto row) { RowBlocksSse41(row, blocks); })
          : WithChainedRow<PaethRow>(filter, in, prior, out,
                                     [blocks](auto row) { RowBlocks(row, blocks); });
  return chained ? 15 * blocks : 0;  // 0 for bad filters
}

// Two rows of chained filters side by side, the second kLag blocks behind:
// each row's chain through a is serial, a vector op's latency per step, and
// the two chains are independent, so the core runs them at once. The second row's prior
// bytes are the first row's output, stored kLag blocks earlier (so each is in
// cache, not in flight in the store buffer, when it is loaded 16 bytes at a
// time); the first row's last pixels (the scalar code's) are done before the
// second row's last blocks read them. Rows of more than kLag blocks.
constexpr size_t kLag = 4;

bool Chains(int filter) { return filter == 1 || filter == 3 || filter == 4; }

template <typename Row0, typename Row1>
void PairBlocks(Row0 row0, Row1 row1, int filter0, const uint8_t* in0, const uint8_t* prior0,
                uint8_t* out0, size_t n) {
  const size_t blocks = Blocks(n);
  for (size_t j = 0; j < blocks + kLag; ++j) {
    if (j < blocks) row0.Block(15 * j);
    if (j + 1 == blocks) UnfilterScalar(filter0, in0, prior0, out0, 15 * blocks, n);
    if (j >= kLag) row1.Block(15 * (j - kLag));
  }
}

template <typename Row0, typename Row1>
CORRAL_SSE41_LOOP void PairBlocksSse41(Row0 row0, Row1 row1, int filter0, const uint8_t* in0,
                                       const uint8_t* prior0, uint8_t* out0, size_t n) {
  PairBlocks(row0, row1, filter0, in0, prior0, out0, n);
}

template <typename Paeth>
void UnfilterPair(int filter0, const uint8_t* in0, const uint8_t* prior0, uint8_t* out0,
                  int filter1, const uint8_t* in1, uint8_t* out1, size_t n) {
  WithChainedRow<Paeth>(filter0, in0, prior0, out0, [&](auto row0) {
    WithChainedRow<Paeth>(filter1, in1, out0, out1, [&](auto row1) {
      if constexpr (std::is_same_v<Paeth, PaethRowSse41>) {
        PairBlocksSse41(row0, row1, filter0, in0, prior0, out0, n);
      } else {
        PairBlocks(row0, row1, filter0, in0, prior0, out0, n);
      }
    });
  });
  UnfilterScalar(filter1, in1, out0, out1, 15 * Blocks(n), n);
}

void UnfilterPairSse2(int filter0, const uint8_t* in0, const uint8_t* prior0, uint8_t* out0,
                      int filter1, const uint8_t* in1, uint8_t* out1, size_t n, bool sse41) {
  (sse41 && HasSse41() ? UnfilterPair<PaethRowSse41>
                       : UnfilterPair<PaethRow>)(filter0, in0, prior0, out0, filter1, in1, out1, n);
}
#endif

bool UnfilterRow(int filter, const uint8_t* in, const uint8_t* prior, uint8_t* out, size_t width,
                 PngUnfilter unfilter) {
  const size_t n = 3 * width;
  size_t i0 = 0;
#if defined(__x86_64__) && defined(__GNUC__)
  if (unfilter != PngUnfilter::kScalar) {
    i0 = UnfilterSse2(filter, in, prior, out, n, unfilter == PngUnfilter::kSimd);
  }
#else
  (void)unfilter;
#endif
  return UnfilterScalar(filter, in, prior, out, i0, n);
}

// The Adler-32 of p[0, n) continued from `adler` (RFC 1950 section 8.2), as
// zlib's adler32() gives it. SSE2 where there is (x86-64's baseline): 16
// bytes a step instead of zlib's one.
uint32_t Adler32(uint32_t adler, const uint8_t* p, size_t n) {
#if defined(__x86_64__) && defined(__GNUC__)
  constexpr uint32_t kMod = 65521;
  // Bytes summed between reductions: every lane stays below 2^32 (zlib's NMAX).
  constexpr size_t kMaxRun = 5552;
  uint32_t s1 = adler & 0xffff, s2 = adler >> 16;
  const __m128i zero = _mm_setzero_si128();
  // A byte's weight in s2 within its 16-byte step: 16 for the first, 1 for the last.
  const __m128i weight_lo = _mm_setr_epi16(16, 15, 14, 13, 12, 11, 10, 9);
  const __m128i weight_hi = _mm_setr_epi16(8, 7, 6, 5, 4, 3, 2, 1);
  while (n >= 16) {
    const size_t steps = std::min(n, kMaxRun) / 16;
    // Per 32-bit lane: the bytes' sum (lanes 0 and 2, from psadbw), the sum
    // of that over the steps before (each counts 16 more in s2), and the
    // weighted sums within each step.
    __m128i sum = zero, sum_before = zero, weighted = zero;
    for (size_t k = 0; k < steps; ++k, p += 16) {
      const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p));
      sum_before = _mm_add_epi32(sum_before, sum);
      sum = _mm_add_epi32(sum, _mm_sad_epu8(v, zero));
      weighted = _mm_add_epi32(weighted, _mm_madd_epi16(_mm_unpacklo_epi8(v, zero), weight_lo));
      weighted = _mm_add_epi32(weighted, _mm_madd_epi16(_mm_unpackhi_epi8(v, zero), weight_hi));
    }
    alignas(16) uint32_t a[4], b[4], c[4];
    _mm_store_si128(reinterpret_cast<__m128i*>(a), sum);
    _mm_store_si128(reinterpret_cast<__m128i*>(b), sum_before);
    _mm_store_si128(reinterpret_cast<__m128i*>(c), weighted);
    const uint64_t len = 16 * steps;
    s2 = static_cast<uint32_t>(
        (s2 + len * s1 + 16 * (uint64_t{b[0]} + b[2]) + uint64_t{c[0]} + c[1] + c[2] + c[3]) %
        kMod);
    s1 = static_cast<uint32_t>((s1 + uint64_t{a[0]} + a[2]) % kMod);
    n -= len;
  }
  for (; n > 0; --n, ++p) {
    s1 += *p;
    s2 += s1;
  }
  return (s2 % kMod) << 16 | (s1 % kMod);
#else
  return static_cast<uint32_t>(adler32(adler, p, static_cast<uInt>(n)));
#endif
}

struct InflateEnd {
  void operator()(z_stream* z) const { inflateEnd(z); }
};

struct FreeDecompressor {
  void operator()(libdeflate_decompressor* d) const { libdeflate_free_decompressor(d); }
};

// The filtered rows (a filter byte and 3 * width bytes each) of a PNG whose
// IHDR and zlib header have been checked.
struct Image {
  const uint8_t* zlib_data = nullptr;  // the zlib stream: header, deflate data, Adler-32
  size_t zlib_size = 0;
  int width = 0, height = 0;
  size_t width_bytes = 0;  // 1 + 3 * width
  PngUnfilter unfilter = PngUnfilter::kSimd;
};

// The largest filtered image inflated whole [bytes]: a 3840 x 2160 frame
// (25 MB) is; larger ones go through zlib's bands, whose buffers stay small.
constexpr size_t kMaxWholeBytes = size_t{32} << 20;

// Unfilters `rows` rows from `filtered` into *bgr from row y0 on.
bool UnfilterRows(const uint8_t* filtered, int y0, int rows, const Image& im,
                  const std::vector<uint8_t>& zeros, cv::Mat* bgr) {
  const size_t width = static_cast<size_t>(im.width);
  for (int i = 0; i < rows; ++i) {
    const int y = y0 + i;
    const uint8_t* in = filtered + static_cast<size_t>(i) * im.width_bytes;
    const uint8_t* prior = y == 0 ? zeros.data() : bgr->ptr<uint8_t>(y - 1);
#if defined(__x86_64__) && defined(__GNUC__)
    // Two chained rows in a row, side by side.
    const uint8_t* next = in + im.width_bytes;
    if (im.unfilter != PngUnfilter::kScalar && i + 1 < rows && Chains(in[0]) && Chains(next[0]) &&
        Blocks(3 * width) > kLag) {
      UnfilterPairSse2(in[0], in + 1, prior, bgr->ptr<uint8_t>(y), next[0], next + 1,
                       bgr->ptr<uint8_t>(y + 1), 3 * width, im.unfilter == PngUnfilter::kSimd);
      ++i;
      continue;
    }
#endif
    if (!UnfilterRow(in[0], in + 1, prior, bgr->ptr<uint8_t>(y), width, im.unfilter)) {
      return false;
    }
  }
  return true;
}

// The whole stream in one libdeflate call into a buffer of exactly the
// image's filtered size: libdeflate checks the Adler-32, fails when the data
// hold more (INSUFFICIENT_SPACE), and says when they hold less
// (actual_out < size). Bytes after the Adler-32 are ignored, as zlib's path
// ignores them.
bool InflateWhole(const Image& im, const std::vector<uint8_t>& zeros, cv::Mat* bgr) {
  thread_local std::unique_ptr<libdeflate_decompressor, FreeDecompressor> decompressor(
      libdeflate_alloc_decompressor());
  thread_local std::vector<uint8_t> filtered;
  if (!decompressor) return false;
  const size_t size = static_cast<size_t>(im.height) * im.width_bytes;
  if (filtered.size() < size) filtered.resize(size);
  size_t in_used = 0, out_used = 0;
  if (libdeflate_zlib_decompress_ex(decompressor.get(), im.zlib_data, im.zlib_size, filtered.data(),
                                    size, &in_used, &out_used) != LIBDEFLATE_SUCCESS ||
      out_used != size) {
    return false;
  }
  return UnfilterRows(filtered.data(), 0, im.height, im, zeros, bgr);
}

// The stream through zlib's inflate() a band of rows at a time, the Adler-32
// checked here.
bool InflateBands(const Image& im, const std::vector<uint8_t>& zeros, cv::Mat* bgr) {
  if (im.zlib_size > std::numeric_limits<uInt>::max()) return false;
  // The deflate data between header and Adler-32 inflated raw, so that the
  // checksum is ours (Adler32) rather than zlib's.
  std::unique_ptr<z_stream, InflateEnd> z;
  z_stream stream{};
  if (inflateInit2(&stream, -15) != Z_OK) return false;
  z.reset(&stream);
  stream.next_in = const_cast<Bytef*>(im.zlib_data + 2);
  stream.avail_in = static_cast<uInt>(im.zlib_size - 2);

  // Whole bands of rows per inflate() call, not one: zlib's fast loop needs
  // 258 bytes of room, and every call copies its output into the window.
  // The band is this thread's from the frames before, as a new one can come
  // from mmap() and fault in every page.
  thread_local std::vector<uint8_t> band;
  const size_t band_rows =
      std::clamp<size_t>(kBandBytes / im.width_bytes, 1, static_cast<size_t>(im.height));
  if (band.size() < band_rows * im.width_bytes) band.resize(band_rows * im.width_bytes);
  uint32_t adler = 1;
  for (int y0 = 0; y0 < im.height; y0 += static_cast<int>(band_rows)) {
    const int rows = std::min(static_cast<int>(band_rows), im.height - y0);
    const size_t size = static_cast<size_t>(rows) * im.width_bytes;
    stream.next_out = band.data();
    stream.avail_out = static_cast<uInt>(size);
    // Z_OK with room left is progress; Z_BUF_ERROR, none: the data ended.
    while (stream.avail_out > 0) {
      const int r = inflate(&stream, Z_NO_FLUSH);
      if (r == Z_STREAM_END && stream.avail_out > 0) return false;
      if (r != Z_OK && r != Z_STREAM_END) return false;
    }
    adler = Adler32(adler, band.data(), size);
    if (!UnfilterRows(band.data(), y0, rows, im, zeros, bgr)) return false;
  }
  // The deflate data's end, with no byte more, then the Adler-32 (big endian).
  uint8_t spare = 0;
  stream.next_out = &spare;
  stream.avail_out = 1;
  if (inflate(&stream, Z_FINISH) != Z_STREAM_END || stream.avail_out != 1) return false;
  return stream.avail_in >= 4 && Be32(stream.next_in) == adler;
}

}  // namespace

bool UnfilterRowToBgr(int filter, const uint8_t* in, const uint8_t* prior, uint8_t* out,
                      size_t width, PngUnfilter unfilter) {
  return UnfilterRow(filter, in, prior, out, width, unfilter);
}

bool DecodePngRgb(const std::vector<uint8_t>& bytes, cv::Mat* bgr, PngInflater inflater,
                  PngUnfilter unfilter) {
  static constexpr uint8_t kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (bytes.size() < 8 || !std::equal(kSignature, kSignature + 8, bytes.begin())) {
    return false;
  }
  // The chunks, each CRC checked; IDAT's data is kept in order.
  const bool zlib = inflater == PngInflater::kZlib;
  std::vector<Chunk> idat;
  Image im;
  im.unfilter = unfilter;
  bool ended = false;
  for (size_t at = 8; !ended;) {
    if (bytes.size() - at < 12) return false;
    const uint32_t size = Be32(&bytes[at]);
    if (size > bytes.size() - at - 12) return false;
    Chunk c{Be32(&bytes[at + 4]), &bytes[at + 8], size};
    const uint32_t crc = zlib ? static_cast<uint32_t>(crc32(0, &bytes[at + 4], size + 4))
                              : libdeflate_crc32(0, &bytes[at + 4], size + 4);
    if (crc != Be32(&bytes[at + 8 + size])) return false;
    at += 12 + size;
    const bool first = im.width == 0;
    if (first != (c.type == Tag("IHDR"))) return false;  // IHDR first, once
    if (c.type == Tag("IHDR")) {
      // width, height, bit depth 8, colour type 2 (RGB), compression,
      // filter method and interlace 0.
      if (size != 13 || c.data[8] != 8 || c.data[9] != 2 || c.data[10] || c.data[11] ||
          c.data[12]) {
        return false;
      }
      const uint32_t w = Be32(c.data), h = Be32(c.data + 4);
      if (w == 0 || h == 0 || w > (1u << 16) || h > (1u << 16)) return false;
      im.width = static_cast<int>(w);
      im.height = static_cast<int>(h);
    } else if (c.type == Tag("IDAT")) {
      idat.push_back(c);
    } else if (c.type == Tag("IEND")) {
      ended = true;
    } else if (c.type != Tag("tEXt") && c.type != Tag("zTXt") && c.type != Tag("iTXt") &&
               c.type != Tag("tIME") && c.type != Tag("pHYs")) {
      return false;
    }
  }
  if (idat.empty()) return false;

  // The zlib stream (RFC 1950): the IDAT chunks' data end to end, in one
  // piece (copied together when there are several: libdeflate takes one
  // buffer; zlib's inflate() returns at the end of its input, and after each
  // return it reaches back into the output through its window, 15% slower on
  // cv::imwrite's 8 KiB chunks). The buffer is this thread's from the frames
  // before, as a new one can come from mmap() and fault in every page.
  thread_local std::vector<uint8_t> joined;
  im.zlib_data = idat[0].data;
  im.zlib_size = idat[0].size;
  if (idat.size() > 1) {
    im.zlib_size = 0;
    for (const Chunk& c : idat) im.zlib_size += c.size;
    if (joined.size() < im.zlib_size) joined.resize(im.zlib_size);
    size_t at = 0;
    for (const Chunk& c : idat) {
      std::copy(c.data, c.data + c.size, joined.data() + at);
      at += c.size;
    }
    im.zlib_data = joined.data();
  }
  // CMF and FLG: deflate with a window of at most 32 KiB, no preset
  // dictionary, and the check bits; 4 bytes of Adler-32 at the end.
  if (im.zlib_size < 2 + 4) return false;
  const uint32_t cmf = im.zlib_data[0], flg = im.zlib_data[1];
  if ((cmf & 0x0f) != 8 || (cmf >> 4) > 7 || (flg & 0x20) || (cmf << 8 | flg) % 31 != 0) {
    return false;
  }

  bgr->create(im.height, im.width, CV_8UC3);
  im.width_bytes = 1 + 3 * static_cast<size_t>(im.width);                  // filter byte and RGB
  const std::vector<uint8_t> zeros(3 * static_cast<size_t>(im.width), 0);  // above the first row
  if (!zlib && static_cast<size_t>(im.height) * im.width_bytes <= kMaxWholeBytes) {
    return InflateWhole(im, zeros, bgr);
  }
  return InflateBands(im, zeros, bgr);
}

}  // namespace corral::internal
