// A PNG decoder for the frames datasets hold (8-bit RGB, not interlaced:
// what DatasetWriter and cv::imwrite write for BGR images), each row
// unfiltered straight into the frame's BGR row. The zlib stream is inflated
// whole by libdeflate (the common case: decoding is the largest cost of a
// one-core replay at 1024 x 768 without it), or by zlib a band of rows at a
// time, for frames too large to inflate whole and as the peer the two are
// checked and measured against.
#pragma once

#include <cstdint>
#include <vector>

#include <opencv2/core/mat.hpp>

namespace corral::internal {

// Who inflates the zlib stream of the IDAT chunks.
enum class PngInflater {
  // libdeflate, the whole stream in one call (filtered images up to 32 MiB;
  // larger ones through zlib's bands); chunk CRCs with libdeflate_crc32.
  kLibdeflate,
  // zlib's inflate(), a band of rows (256 KiB) per call; CRCs with zlib's crc32.
  kZlib,
};

// Who reverses the rows' filters (spec section 9.2): all give the same bytes.
enum class PngUnfilter {
  // kSse2 with Paeth's rows in SSE4.1 where the CPU has it (pblendvb for its
  // choice: a shorter chain from pixel to pixel).
  kSimd,
  // SSE2 on x86-64, 5 pixels a step (Sub, Average and Paeth a pixel at a
  // time, its 3 channels at once, and two such rows in a row side by side);
  // the last pixels of a row, and other machines, as kScalar.
  kSse2,
  // Byte by byte, the three channels of a pixel interleaved.
  kScalar,
};

// Reverses the filter of one row of an 8-bit RGB image `width` pixels wide
// and swaps RGB to BGR: `filter` the row's filter byte (0 None, 1 Sub, 2 Up,
// 3 Average, 4 Paeth), `in` its 3 * width filtered bytes, `prior` the row
// above as BGR (zeros above the first row), `out` the row's BGR pixels (not
// overlapping in or prior). false, out unspecified, for a filter above 4.
bool UnfilterRowToBgr(int filter, const uint8_t* in, const uint8_t* prior, uint8_t* out,
                      size_t width, PngUnfilter unfilter = PngUnfilter::kSimd);

// Decodes the bytes of a PNG file into *bgr, CV_8UC3, the pixels cv::imread
// gives with IMREAD_COLOR (*bgr is reallocated only when its size or type
// differ); both inflaters and both unfilters give the same pixels and the
// same verdicts.
// Every chunk's CRC and the zlib stream's Adler-32 are checked. Besides
// IHDR, IDAT and IEND only metadata that cannot change a pixel (tEXt, zTXt,
// iTXt, tIME, pHYs) is allowed. false for any other PNG (other depths or
// colour types, interlacing, a palette, transparency, colour management),
// for anything but a PNG, and for broken data: the caller then decodes the
// file with a full decoder, which says what is wrong. Keeps its buffers (the
// IDAT data joined, the filtered image: about 2.4 MB for 1024 x 768 with
// libdeflate, a band of 256 KiB with zlib) per thread from one call to the
// next.
bool DecodePngRgb(const std::vector<uint8_t>& bytes, cv::Mat* bgr,
                  PngInflater inflater = PngInflater::kLibdeflate,
                  PngUnfilter unfilter = PngUnfilter::kSimd);

}  // namespace corral::internal
