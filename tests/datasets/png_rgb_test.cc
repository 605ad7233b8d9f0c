// Tests of the frame reader's own PNG decoder (datasets/src/png_rgb.h): on
// 8-bit RGB PNGs it gives cv::imread's pixels (noisy and smooth images, so
// every row filter occurs, and every zlib strategy OpenCV writes; and files
// from a small encoder here that picks each row's filter, for every filter on
// odd widths); any other PNG, and broken data, it declines (false) for
// cv::imread to handle. Its two inflaters, libdeflate whole and zlib in
// bands, give the same verdicts and pixels on all of these and on every
// frame of the shipped sample. Its two unfilters, SSE2 and scalar, give the
// same bytes on random rows of every filter and width, and cv::imread's
// pixels on files libpng wrote with each filter forced.
#include <gtest/gtest.h>
#include <png.h>
#include <zlib.h>

#include <algorithm>
#include <csetjmp>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "../datasets/src/png_rgb.h"
#include "corral/base/cpu_features.h"

namespace corral::internal {
namespace {

// Every unfilter (kSimd's Paeth is SSE4.1's on a CPU that has it, SSE2's on
// others).
constexpr PngUnfilter kUnfilters[] = {PngUnfilter::kSimd, PngUnfilter::kSse2, PngUnfilter::kScalar};

std::string Name(PngUnfilter unfilter) {
  switch (unfilter) {
    case PngUnfilter::kSimd:
      return HasSse41() ? "SIMD, SSE4.1's Paeth" : "SIMD, without SSE4.1";
    case PngUnfilter::kSse2:
      return "SSE2";
    case PngUnfilter::kScalar:
      return "scalar";
  }
  return "?";
}

// A gradient with noise and flat patches: the writer's adaptive filtering
// picks every filter type (None, Sub, Up, Average, Paeth) for some rows.
cv::Mat TestImage(int width, int height, int seed) {
  cv::Mat m(height, width, CV_8UC3);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      m.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uint8_t>(x + y), static_cast<uint8_t>(3 * x),
                                        static_cast<uint8_t>(y * y / 7));
    }
  }
  cv::Mat noise(height, width, CV_8UC3);
  cv::RNG(seed).fill(noise, cv::RNG::NORMAL, 0, 6);
  cv::Mat noisy = m + noise;
  noisy(cv::Rect(0, 0, width / 2, height / 3)).setTo(cv::Scalar(10, 200, 30));
  return noisy;
}

std::vector<uint8_t> Encode(const cv::Mat& image, std::vector<int> params = {}) {
  std::vector<uint8_t> png;
  EXPECT_TRUE(cv::imencode(".png", image, png, params));
  return png;
}

bool Same(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0;
}

void PutBe32(uint32_t v, std::vector<uint8_t>* out) {
  for (int shift : {24, 16, 8, 0}) out->push_back(static_cast<uint8_t>(v >> shift));
}

// Appends one chunk: length, type, data and the CRC of type and data.
void PutChunk(const char* type, const std::vector<uint8_t>& data, std::vector<uint8_t>* out) {
  PutBe32(static_cast<uint32_t>(data.size()), out);
  const size_t at = out->size();
  out->insert(out->end(), type, type + 4);
  out->insert(out->end(), data.begin(), data.end());
  PutBe32(static_cast<uint32_t>(crc32(0, out->data() + at, static_cast<uInt>(out->size() - at))),
          out);
}

// The PNG of a CV_8UC3 (BGR) image with row y filtered by filters[y % size]
// (0 None, 1 Sub, 2 Up, 3 Average, 4 Paeth, as written in the spec's section
// 9.2, not as the decoder does it), deflated at `level` and split into IDAT
// chunks of at most idat_size bytes. A filter byte above 4 is written as is
// over unfiltered bytes.
std::vector<uint8_t> EncodeWithFilters(const cv::Mat& bgr, const std::vector<int>& filters,
                                       int level = 6, size_t idat_size = 1 << 16) {
  const size_t n = 3 * static_cast<size_t>(bgr.cols);
  std::vector<uint8_t> raw, prior(n, 0), row(n);
  for (int y = 0; y < bgr.rows; ++y) {
    const uint8_t* px = bgr.ptr<uint8_t>(y);
    for (size_t i = 0; i < n; i += 3) {
      row[i] = px[i + 2];
      row[i + 1] = px[i + 1];
      row[i + 2] = px[i];
    }
    const int filter = filters[static_cast<size_t>(y) % filters.size()];
    raw.push_back(static_cast<uint8_t>(filter));
    for (size_t i = 0; i < n; ++i) {
      const int a = i >= 3 ? row[i - 3] : 0, b = prior[i], c = i >= 3 ? prior[i - 3] : 0;
      const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
      const int paeth = pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
      const int predictor = filter == 1   ? a
                            : filter == 2 ? b
                            : filter == 3 ? (a + b) / 2
                            : filter == 4 ? paeth
                                          : 0;
      raw.push_back(static_cast<uint8_t>(row[i] - predictor));
    }
    prior = row;
  }
  std::vector<uint8_t> deflated(compressBound(static_cast<uLong>(raw.size())));
  uLongf size = static_cast<uLongf>(deflated.size());
  EXPECT_EQ(compress2(deflated.data(), &size, raw.data(), static_cast<uLong>(raw.size()), level),
            Z_OK);
  deflated.resize(size);

  std::vector<uint8_t> png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  std::vector<uint8_t> ihdr;
  PutBe32(static_cast<uint32_t>(bgr.cols), &ihdr);
  PutBe32(static_cast<uint32_t>(bgr.rows), &ihdr);
  ihdr.insert(ihdr.end(), {8, 2, 0, 0, 0});  // 8-bit RGB, deflate, filter method 0, progressive
  PutChunk("IHDR", ihdr, &png);
  for (size_t at = 0; at < deflated.size(); at += idat_size) {
    const size_t end = std::min(deflated.size(), at + idat_size);
    PutChunk("IDAT", std::vector<uint8_t>(deflated.begin() + at, deflated.begin() + end), &png);
  }
  PutChunk("IEND", {}, &png);
  return png;
}

cv::Mat RandomImage(int width, int height, int seed) {
  cv::Mat m(height, width, CV_8UC3);
  cv::RNG(seed).fill(m, cv::RNG::UNIFORM, 0, 256);
  return m;
}

// One row unfiltered as the spec's section 9.2 writes it, byte by byte on
// RGB (a, b, c the bytes one pixel left, above, above left), then swapped to
// BGR: the oracle for both unfilters. prior is BGR, as the decoder keeps it.
std::vector<uint8_t> SpecUnfilter(int filter, const std::vector<uint8_t>& in,
                                  const std::vector<uint8_t>& prior_bgr) {
  const size_t n = in.size();
  std::vector<uint8_t> prior(n), row(n), bgr(n);
  for (size_t i = 0; i < n; i += 3) {
    prior[i] = prior_bgr[i + 2];
    prior[i + 1] = prior_bgr[i + 1];
    prior[i + 2] = prior_bgr[i];
  }
  for (size_t i = 0; i < n; ++i) {
    const int a = i >= 3 ? row[i - 3] : 0, b = prior[i], c = i >= 3 ? prior[i - 3] : 0;
    const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
    const int predictor = filter == 1   ? a
                          : filter == 2 ? b
                          : filter == 3 ? (a + b) / 2
                          : filter == 4 ? (pa <= pb && pa <= pc ? a
                                           : pb <= pc           ? b
                                                                : c)
                                        : 0;
    row[i] = static_cast<uint8_t>(in[i] + predictor);
  }
  for (size_t i = 0; i < n; i += 3) {
    bgr[i] = row[i + 2];
    bgr[i + 1] = row[i + 1];
    bgr[i + 2] = row[i];
  }
  return bgr;
}

// Random rows (uniform bytes, so every sum wraps somewhere; and bytes near 0
// and 255 only, the extremes of every average) of every filter on every
// width from 1 to 40 pixels and a frame's: every unfilter and the spec agree
// to the byte, and none writes a byte outside the row. A filter byte above 4
// is refused by all.
TEST(PngRgbTest, EveryUnfilterGivesTheSpecsBytesOnRandomRows) {
  cv::RNG rng(42);
  std::vector<int> widths;
  for (int w = 1; w <= 40; ++w) widths.push_back(w);
  widths.insert(widths.end(), {1023, 1024});
  int rows = 0;
  for (int width : widths) {
    const size_t n = 3 * static_cast<size_t>(width);
    for (int trial = 0; trial < 6; ++trial) {
      std::vector<uint8_t> in(n), prior(n);
      for (size_t i = 0; i < n; ++i) {
        const auto byte = [&] {
          const int v = rng.uniform(0, 256);
          return static_cast<uint8_t>(trial % 2 ? (v < 128 ? v % 3 : 255 - v % 3) : v);
        };
        in[i] = byte();
        prior[i] = trial == 0 ? 0 : byte();
      }
      for (int filter = 0; filter <= 4; ++filter) {
        const std::string what = "width " + std::to_string(width) + " trial " +
                                 std::to_string(trial) + " filter " + std::to_string(filter);
        const std::vector<uint8_t> expected = SpecUnfilter(filter, in, prior);
        for (PngUnfilter unfilter : kUnfilters) {
          // The row inside a guard of 16 bytes each side, which must stay as set.
          std::vector<uint8_t> out(n + 32, 0xa5);
          ASSERT_TRUE(
              UnfilterRowToBgr(filter, in.data(), prior.data(), out.data() + 16, width, unfilter))
              << what;
          EXPECT_TRUE(std::equal(expected.begin(), expected.end(), out.begin() + 16))
              << what << " (" << Name(unfilter) << ")";
          EXPECT_TRUE(
              std::all_of(out.begin(), out.begin() + 16, [](uint8_t v) { return v == 0xa5; }) &&
              std::all_of(out.end() - 16, out.end(), [](uint8_t v) { return v == 0xa5; }))
              << what;
        }
        ++rows;
      }
      for (int filter : {5, 128, 255}) {
        std::vector<uint8_t> out(n);
        for (PngUnfilter unfilter : kUnfilters) {
          EXPECT_FALSE(
              UnfilterRowToBgr(filter, in.data(), prior.data(), out.data(), width, unfilter))
              << Name(unfilter);
        }
      }
    }
  }
  EXPECT_EQ(rows, 42 * 6 * 5);
}

// The PNG libpng writes of a BGR image with every row's filter forced to
// `filter` (PNG_FILTER_NONE .. PNG_FILTER_PAETH: one of them, or all for its
// own choice per row).
std::vector<uint8_t> LibpngEncode(const cv::Mat& bgr, int filters) {
  std::vector<uint8_t> out;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!info || setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    ADD_FAILURE() << "libpng could not write the image";
    return {};
  }
  png_set_write_fn(
      png, &out,
      [](png_structp p, png_bytep data, png_size_t size) {
        auto* bytes = static_cast<std::vector<uint8_t>*>(png_get_io_ptr(p));
        bytes->insert(bytes->end(), data, data + size);
      },
      nullptr);
  png_set_IHDR(png, info, static_cast<png_uint_32>(bgr.cols), static_cast<png_uint_32>(bgr.rows), 8,
               PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
               PNG_FILTER_TYPE_DEFAULT);
  png_set_filter(png, PNG_FILTER_TYPE_BASE, filters);
  png_write_info(png, info);
  png_set_bgr(png);
  for (int y = 0; y < bgr.rows; ++y) png_write_row(png, bgr.ptr<uint8_t>(y));
  png_write_end(png, info);
  png_destroy_write_struct(&png, &info);
  return out;
}

// Files libpng wrote with each filter forced, and with its own choice, on
// noisy and smooth images of odd widths: every unfilter gives cv::imread's
// pixels, and the image written.
TEST(PngRgbTest, EveryUnfilterGivesImreadsPixelsOnLibpngsForcedFilters) {
  const std::vector<std::pair<const char*, int>> filters = {
      {"None", PNG_FILTER_NONE},   {"Sub", PNG_FILTER_SUB},     {"Up", PNG_FILTER_UP},
      {"Average", PNG_FILTER_AVG}, {"Paeth", PNG_FILTER_PAETH}, {"all", PNG_ALL_FILTERS}};
  for (const cv::Mat& image : {RandomImage(1, 4, 1), RandomImage(5, 7, 2), RandomImage(97, 31, 3),
                               TestImage(203, 77, 4), TestImage(1024, 40, 5)}) {
    for (const auto& [name, filter] : filters) {
      const std::string what = std::string(name) + " on " + std::to_string(image.cols) + " x " +
                               std::to_string(image.rows);
      const std::vector<uint8_t> png = LibpngEncode(image, filter);
      const cv::Mat reference = cv::imdecode(png, cv::IMREAD_COLOR);
      ASSERT_TRUE(Same(reference, image)) << what;
      for (PngUnfilter unfilter : kUnfilters) {
        cv::Mat decoded;
        ASSERT_TRUE(DecodePngRgb(png, &decoded, PngInflater::kLibdeflate, unfilter)) << what;
        EXPECT_TRUE(Same(decoded, reference)) << what << " " << static_cast<int>(unfilter);
      }
    }
  }
}

// Every filter on its own, then all five in turn, on odd widths (one pixel,
// fewer pixels than a filter's reach, a few) and random bytes, so every
// predictor meets wrap-around sums and every tie in Paeth.
TEST(PngRgbTest, GivesImdecodesPixelsForEveryFilterOnOddWidths) {
  const std::vector<std::vector<int>> filter_sets = {{0}, {1}, {2}, {3}, {4}, {0, 1, 2, 3, 4}};
  for (int width : {1, 2, 3, 7, 33}) {
    for (size_t f = 0; f < filter_sets.size(); ++f) {
      const std::string what =
          "width " + std::to_string(width) + ", filter set " + std::to_string(f);
      const cv::Mat image = RandomImage(width, 11, width + 100 * static_cast<int>(f));
      const std::vector<uint8_t> png = EncodeWithFilters(image, filter_sets[f]);
      const cv::Mat reference = cv::imdecode(png, cv::IMREAD_COLOR);
      ASSERT_TRUE(Same(reference, image)) << what;  // the encoder, checked by OpenCV's decoder
      cv::Mat decoded;
      ASSERT_TRUE(DecodePngRgb(png, &decoded)) << what;
      EXPECT_TRUE(Same(decoded, reference)) << what;
    }
  }
}

// Every ordered pair of filters in consecutive rows (the SIMD unfilter runs
// two rows of Sub, Average or Paeth side by side, the second a few blocks
// behind), on widths from too narrow to pair (25 pixels or fewer) to a
// frame's, each pair followed by more chained rows: every unfilter gives the
// image back (the encoder here filters as the spec says).
TEST(PngRgbTest, GivesTheSpecsPixelsForEveryPairOfRowFilters) {
  for (int width : {7, 24, 25, 26, 30, 31, 64, 101, 1024}) {
    for (int f0 = 0; f0 <= 4; ++f0) {
      for (int f1 = 0; f1 <= 4; ++f1) {
        const std::string what = "width " + std::to_string(width) + ", filters " +
                                 std::to_string(f0) + " " + std::to_string(f1);
        const cv::Mat image = RandomImage(width, 7, width + 10 * f0 + f1);
        const std::vector<uint8_t> png = EncodeWithFilters(image, {f0, f1, f1, 4, 3});
        for (PngUnfilter unfilter : kUnfilters) {
          cv::Mat decoded;
          ASSERT_TRUE(DecodePngRgb(png, &decoded, PngInflater::kLibdeflate, unfilter)) << what;
          EXPECT_TRUE(Same(decoded, image)) << what << " (" << Name(unfilter) << ")";
        }
      }
    }
  }
  const cv::Mat smooth = TestImage(640, 9, 3);  // small sums: Paeth's ties
  for (int f = 1; f <= 4; ++f) {
    cv::Mat decoded;
    ASSERT_TRUE(DecodePngRgb(EncodeWithFilters(smooth, {f, 4, 3, f}), &decoded)) << f;
    EXPECT_TRUE(Same(decoded, smooth)) << f;
  }
}

// Smooth images too (small differences, so the filtered bytes are near 0 and
// the sums rarely wrap), and a flat one where Paeth ties everywhere.
TEST(PngRgbTest, GivesImdecodesPixelsForEveryFilterOnSmoothImages) {
  for (const cv::Mat& image : {TestImage(33, 20, 7), TestImage(7, 9, 8),
                               cv::Mat(5, 3, CV_8UC3, cv::Scalar(255, 0, 128))}) {
    for (int filter = 0; filter <= 4; ++filter) {
      const std::vector<uint8_t> png = EncodeWithFilters(image, {filter});
      for (PngUnfilter unfilter : kUnfilters) {
        cv::Mat decoded;
        ASSERT_TRUE(DecodePngRgb(png, &decoded, PngInflater::kLibdeflate, unfilter)) << filter;
        EXPECT_TRUE(Same(decoded, cv::imdecode(png, cv::IMREAD_COLOR)))
            << filter << " (" << Name(unfilter) << ")";
        EXPECT_TRUE(Same(decoded, image)) << filter << " (" << Name(unfilter) << ")";
      }
    }
  }
}

// Frame-sized images whose rows are inflated in several bands, each row's
// predictors reaching into the band before (a white one too: the largest
// sums in the Adler-32); and a deflate stream cut into IDAT chunks of 1 and
// 7 bytes, so a chunk ends inside every kind of code.
TEST(PngRgbTest, GivesImdecodesPixelsAcrossBandsAndTinyIdatChunks) {
  cv::Mat decoded;
  for (const cv::Mat& large :
       {RandomImage(1024, 300, 9), cv::Mat(300, 1024, CV_8UC3, cv::Scalar::all(255))}) {
    const std::vector<uint8_t> png = EncodeWithFilters(large, {3, 4, 1, 2, 0, 4, 0}, 1);
    ASSERT_TRUE(DecodePngRgb(png, &decoded));
    EXPECT_TRUE(Same(decoded, cv::imdecode(png, cv::IMREAD_COLOR)));
    EXPECT_TRUE(Same(decoded, large));
  }
  for (size_t idat_size : {size_t{1}, size_t{7}}) {
    const cv::Mat small = TestImage(33, 17, 10);
    const std::vector<uint8_t> split = EncodeWithFilters(small, {0, 1, 2, 3, 4}, 9, idat_size);
    ASSERT_TRUE(DecodePngRgb(split, &decoded)) << idat_size;
    EXPECT_TRUE(Same(decoded, small)) << idat_size;
  }
}

TEST(PngRgbTest, GivesImreadsPixelsForEveryStrategyAndLevel) {
  for (int level : {0, 1, 9}) {
    for (int strategy : {cv::IMWRITE_PNG_STRATEGY_DEFAULT, cv::IMWRITE_PNG_STRATEGY_FILTERED,
                         cv::IMWRITE_PNG_STRATEGY_HUFFMAN_ONLY, cv::IMWRITE_PNG_STRATEGY_RLE}) {
      const cv::Mat image = TestImage(203, 77, level + 10 * strategy);
      const std::vector<uint8_t> png =
          Encode(image, {cv::IMWRITE_PNG_COMPRESSION, level, cv::IMWRITE_PNG_STRATEGY, strategy});
      cv::Mat decoded;
      ASSERT_TRUE(DecodePngRgb(png, &decoded)) << level << " " << strategy;
      EXPECT_TRUE(Same(decoded, cv::imdecode(png, cv::IMREAD_COLOR))) << level << " " << strategy;
      EXPECT_TRUE(Same(decoded, image));
    }
  }
}

TEST(PngRgbTest, ReusesTheBufferOfTheSameSize) {
  const std::vector<uint8_t> png = Encode(TestImage(64, 48, 1));
  cv::Mat decoded(48, 64, CV_8UC3, cv::Scalar(1, 2, 3));
  const uint8_t* data = decoded.data;
  ASSERT_TRUE(DecodePngRgb(png, &decoded));
  EXPECT_EQ(decoded.data, data);
  EXPECT_TRUE(Same(decoded, TestImage(64, 48, 1)));
}

TEST(PngRgbTest, DeclinesOtherKindsOfPng) {
  cv::Mat out;
  cv::Mat grey;
  cv::cvtColor(TestImage(40, 30, 2), grey, cv::COLOR_BGR2GRAY);
  EXPECT_FALSE(DecodePngRgb(Encode(grey), &out));
  cv::Mat bgra;
  cv::cvtColor(TestImage(40, 30, 3), bgra, cv::COLOR_BGR2BGRA);
  EXPECT_FALSE(DecodePngRgb(Encode(bgra), &out));
  cv::Mat deep;
  TestImage(40, 30, 4).convertTo(deep, CV_16UC3, 250);
  EXPECT_FALSE(DecodePngRgb(Encode(deep), &out));
  EXPECT_FALSE(DecodePngRgb({}, &out));
  const std::vector<uint8_t> jpeg = [] {
    std::vector<uint8_t> b;
    cv::imencode(".jpg", TestImage(40, 30, 5), b);
    return b;
  }();
  EXPECT_FALSE(DecodePngRgb(jpeg, &out));
}

TEST(PngRgbTest, DeclinesTruncatedOrCorruptData) {
  const std::vector<uint8_t> png = Encode(TestImage(120, 90, 6));
  cv::Mat out;
  for (size_t keep : {size_t{8}, size_t{30}, png.size() / 2, png.size() - 13, png.size() - 1}) {
    EXPECT_FALSE(DecodePngRgb(std::vector<uint8_t>(png.begin(), png.begin() + keep), &out)) << keep;
  }
  // A flipped bit in the image data: its chunk's CRC no longer matches.
  std::vector<uint8_t> flipped = png;
  flipped[png.size() / 2] ^= 0x10;
  EXPECT_FALSE(DecodePngRgb(flipped, &out));
}

// Broken files from the encoder here: every cut, a filter type above 4, and
// flipped bits under a matching CRC, which the zlib stream's own checks (its
// header, its codes, its Adler-32) must catch. A flip zlib never reads (the
// padding after a stored block's header) leaves the image as it was: then
// the decoder may give it, as libpng does, but never other pixels.
TEST(PngRgbTest, DeclinesBrokenStreamsUnderGoodCrcs) {
  const cv::Mat image = RandomImage(7, 5, 11);
  const std::vector<uint8_t> png = EncodeWithFilters(image, {0, 1, 2, 3, 4});
  cv::Mat out;
  for (size_t keep = 0; keep < png.size(); ++keep) {
    EXPECT_FALSE(DecodePngRgb(std::vector<uint8_t>(png.begin(), png.begin() + keep), &out)) << keep;
  }
  EXPECT_FALSE(DecodePngRgb(EncodeWithFilters(image, {0, 1, 5}), &out));

  // The IDAT chunk's data starts after the signature, IHDR (25 bytes) and its
  // own length and type; its CRC is recomputed after each flip.
  constexpr size_t kIdat = 8 + 25 + 8;
  const size_t idat_size = (size_t{png[kIdat - 8]} << 24) | (size_t{png[kIdat - 7]} << 16) |
                           (size_t{png[kIdat - 6]} << 8) | png[kIdat - 5];
  ASSERT_EQ(png.size(), kIdat + idat_size + 4 + 12);
  int accepted = 0;
  for (size_t i = 0; i < idat_size; ++i) {
    for (int bit : {0, 3, 7}) {
      std::vector<uint8_t> broken = png;
      broken[kIdat + i] ^= static_cast<uint8_t>(1 << bit);
      const uint32_t crc = static_cast<uint32_t>(
          crc32(0, broken.data() + kIdat - 4, static_cast<uInt>(idat_size + 4)));
      for (int k = 0; k < 4; ++k) {
        broken[kIdat + idat_size + static_cast<size_t>(k)] =
            static_cast<uint8_t>(crc >> (24 - 8 * k));
      }
      if (DecodePngRgb(broken, &out)) {
        EXPECT_TRUE(Same(out, image)) << "byte " << i << " bit " << bit;
        EXPECT_TRUE(Same(cv::imdecode(broken, cv::IMREAD_COLOR), image)) << i << " " << bit;
        ++accepted;
      }
    }
  }
  EXPECT_LE(accepted, 3) << "of " << 3 * idat_size;
}

// Both inflaters on one file: the same verdict, and where it is true the
// same pixels; false where they differ in anything.
bool InflatersAgree(const std::vector<uint8_t>& png) {
  cv::Mat whole, bands;
  const bool a = DecodePngRgb(png, &whole, PngInflater::kLibdeflate);
  const bool b = DecodePngRgb(png, &bands, PngInflater::kZlib);
  return a == b && (!a || Same(whole, bands));
}

// Odd files for both inflaters: every filter on odd widths, IDAT chunks of
// 1 byte, every deflate level and OpenCV strategy, stored blocks, and the
// kinds the decoder declines (grey, 16-bit, alpha, interlaced) and broken
// data (every cut, flipped bits under good CRCs, a longer or shorter stream
// than the image, bytes after the Adler-32).
TEST(PngRgbTest, InflatersAgreeOnOddFiles) {
  std::vector<std::pair<std::string, std::vector<uint8_t>>> files;
  for (int width : {1, 2, 3, 7, 33}) {
    for (int filter = 0; filter <= 4; ++filter) {
      files.emplace_back("width " + std::to_string(width) + " filter " + std::to_string(filter),
                         EncodeWithFilters(RandomImage(width, 9, width * 5 + filter), {filter}));
    }
  }
  for (int level : {0, 1, 6, 9}) {
    files.emplace_back("level " + std::to_string(level) + ", 1-byte IDATs",
                       EncodeWithFilters(TestImage(33, 17, level), {0, 1, 2, 3, 4}, level, 1));
    for (int strategy : {cv::IMWRITE_PNG_STRATEGY_DEFAULT, cv::IMWRITE_PNG_STRATEGY_HUFFMAN_ONLY,
                         cv::IMWRITE_PNG_STRATEGY_RLE, cv::IMWRITE_PNG_STRATEGY_FIXED}) {
      files.emplace_back(
          "imencode level " + std::to_string(level) + " strategy " + std::to_string(strategy),
          Encode(TestImage(203, 77, level + strategy),
                 {cv::IMWRITE_PNG_COMPRESSION, level, cv::IMWRITE_PNG_STRATEGY, strategy}));
    }
  }
  cv::Mat grey, bgra, deep;
  cv::cvtColor(TestImage(40, 30, 2), grey, cv::COLOR_BGR2GRAY);
  cv::cvtColor(TestImage(40, 30, 3), bgra, cv::COLOR_BGR2BGRA);
  TestImage(40, 30, 4).convertTo(deep, CV_16UC3, 250);
  files.emplace_back("grey", Encode(grey));
  files.emplace_back("alpha", Encode(bgra));
  files.emplace_back("16-bit", Encode(deep));
  // Interlace method 1 (Adam7) in IHDR, its CRC made good again.
  std::vector<uint8_t> interlaced = EncodeWithFilters(TestImage(9, 8, 5), {0});
  interlaced[8 + 8 + 12] = 1;
  const uint32_t ihdr_crc = static_cast<uint32_t>(crc32(0, interlaced.data() + 12, 17));
  for (int k = 0; k < 4; ++k) interlaced[29 + k] = static_cast<uint8_t>(ihdr_crc >> (24 - 8 * k));
  files.emplace_back("interlaced", interlaced);

  const std::vector<uint8_t> small = EncodeWithFilters(RandomImage(7, 5, 11), {0, 1, 2, 3, 4});
  for (size_t keep = 0; keep < small.size(); ++keep) {
    files.emplace_back("cut at " + std::to_string(keep),
                       std::vector<uint8_t>(small.begin(), small.begin() + keep));
  }
  constexpr size_t kIdat = 8 + 25 + 8;
  const size_t idat_size = small.size() - kIdat - 4 - 12;
  // The IDAT chunk with new data, its length and CRC made good.
  const auto with_idat = [&](std::vector<uint8_t> data) {
    std::vector<uint8_t> png(small.begin(), small.begin() + kIdat - 8);
    PutChunk("IDAT", data, &png);
    PutChunk("IEND", {}, &png);
    return png;
  };
  const std::vector<uint8_t> stream(small.begin() + kIdat, small.begin() + kIdat + idat_size);
  for (size_t i = 0; i < idat_size; ++i) {
    for (int bit : {0, 3, 7}) {
      std::vector<uint8_t> broken = stream;
      broken[i] ^= static_cast<uint8_t>(1 << bit);
      files.emplace_back("byte " + std::to_string(i) + " bit " + std::to_string(bit),
                         with_idat(broken));
    }
  }
  std::vector<uint8_t> trailing = stream;
  trailing.insert(trailing.end(), {1, 2, 3});
  files.emplace_back("bytes after the Adler-32", with_idat(trailing));
  // The stream in IDAT chunks of 0, 1 (half the zlib header), 0 and the
  // rest, then 0 bytes.
  std::vector<uint8_t> empties(small.begin(), small.begin() + kIdat - 8);
  PutChunk("IDAT", {}, &empties);
  PutChunk("IDAT", {stream.begin(), stream.begin() + 1}, &empties);
  PutChunk("IDAT", {}, &empties);
  PutChunk("IDAT", {stream.begin() + 1, stream.end()}, &empties);
  PutChunk("IDAT", {}, &empties);
  PutChunk("IEND", {}, &empties);
  files.emplace_back("empty IDAT chunks", empties);
  // The stream of a taller and of a shorter image under this IHDR.
  const std::vector<uint8_t> taller = EncodeWithFilters(RandomImage(7, 6, 11), {0});
  const std::vector<uint8_t> shorter = EncodeWithFilters(RandomImage(7, 4, 11), {0});
  for (const auto* other : {&taller, &shorter}) {
    const size_t size = other->size() - kIdat - 4 - 12;
    files.emplace_back(
        other == &taller ? "longer stream" : "shorter stream",
        with_idat(std::vector<uint8_t>(other->begin() + kIdat, other->begin() + kIdat + size)));
  }

  int decoded = 0;
  for (const auto& [what, png] : files) {
    EXPECT_TRUE(InflatersAgree(png)) << what;
    cv::Mat out;
    decoded += DecodePngRgb(png, &out) ? 1 : 0;
  }
  // Every image written whole (25 filter files, 20 level files), the one
  // with trailing bytes and the one with empty chunks; none of the declined
  // kinds, cuts or wrong lengths, at most 3 flips (those zlib never reads).
  EXPECT_GE(decoded, 25 + 20 + 2);
  EXPECT_LE(decoded, 25 + 20 + 2 + 3);
}

// A frame too large to inflate whole (65536 x 171: 33.6 MB filtered) goes
// through zlib's bands with either inflater, the same pixels.
TEST(PngRgbTest, InflatesFramesTooLargeForOneBufferInBands) {
  const cv::Mat large(171, 65536, CV_8UC3, cv::Scalar(7, 99, 201));
  const std::vector<uint8_t> png = EncodeWithFilters(large, {0, 1, 2}, 1);
  cv::Mat whole, bands;
  ASSERT_TRUE(DecodePngRgb(png, &whole, PngInflater::kLibdeflate));
  ASSERT_TRUE(DecodePngRgb(png, &bands, PngInflater::kZlib));
  EXPECT_TRUE(Same(whole, large));
  EXPECT_TRUE(Same(bands, large));
}

// Every frame of the shipped sample (three robots, 100 frames each): both
// inflaters and the scalar unfilter decode it, to cv::imread's pixels.
TEST(PngRgbTest, InflatersGiveImreadsPixelsOnEverySampleFrame) {
  namespace fs = std::filesystem;
  const fs::path sample = fs::path(CORRAL_SOURCE_DIR) / "datasets" / "sample";
  int frames = 0;
  for (const auto& entry : fs::recursive_directory_iterator(sample)) {
    if (entry.path().extension() != ".png") continue;
    std::ifstream in(entry.path(), std::ios::binary);
    const std::vector<uint8_t> png((std::istreambuf_iterator<char>(in)),
                                   std::istreambuf_iterator<char>());
    const cv::Mat reference = cv::imread(entry.path().string(), cv::IMREAD_COLOR);
    cv::Mat whole, bands, scalar;
    ASSERT_TRUE(DecodePngRgb(png, &whole, PngInflater::kLibdeflate)) << entry.path();
    ASSERT_TRUE(DecodePngRgb(png, &bands, PngInflater::kZlib)) << entry.path();
    ASSERT_TRUE(DecodePngRgb(png, &scalar, PngInflater::kLibdeflate, PngUnfilter::kScalar))
        << entry.path();
    EXPECT_TRUE(Same(whole, reference)) << entry.path();
    EXPECT_TRUE(Same(bands, reference)) << entry.path();
    EXPECT_TRUE(Same(scalar, reference)) << entry.path();
    ++frames;
  }
  EXPECT_EQ(frames, 300);
}

}  // namespace
}  // namespace corral::internal
