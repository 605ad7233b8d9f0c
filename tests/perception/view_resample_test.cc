// The tag views' row resampling (perception/src/view_resample.h): the scalar
// reference, from the image's pairs, against cv::remap on the image with the
// same fixed-point maps, and its AVX2 and AVX-512 forms against the
// reference bit for bit, on random images of odd widths, random tables
// (unseen pixels and the last column's and row's neighbourhoods among them)
// and rows of every length from 0 to past two vector widths, none writing
// past its row.
#include "view_resample.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace corral::internal {
namespace {

using RowFunction = void (*)(const uint16_t*, const int32_t*, const uint16_t*, int, uint8_t*);

// A random table row of n pixels for a width x height image, as
// TagDetector's tables are: the 2 x 2 neighbourhood inside the image, about
// one pixel in 8 unseen (-1), one in 8 at the last column or row it may
// start at.
struct TableRow {
  std::vector<int32_t> offset;
  std::vector<uint16_t> weight;
};
TableRow RandomRow(int width, int height, int n, std::mt19937* rng) {
  std::uniform_int_distribution<int> x(0, width - 2), y(0, height - 2), f(0, 31), eighth(0, 7);
  TableRow row;
  while (static_cast<int>(row.offset.size()) < n) {
    int x0 = x(*rng), y0 = y(*rng);
    if (eighth(*rng) == 0) x0 = width - 2;
    if (eighth(*rng) == 0) y0 = height - 2;
    row.offset.push_back(eighth(*rng) == 0 ? -1 : y0 * width + x0);
    row.weight.push_back(static_cast<uint16_t>(f(*rng) | f(*rng) << 8));
  }
  return row;
}

cv::Mat RandomImage(int width, int height, std::mt19937* rng) {
  cv::Mat image(height, width, CV_8UC1);
  cv::randu(image, 0, 256);
  // Flat patches and full-range steps too, not only noise.
  std::uniform_int_distribution<int> level(0, 255);
  for (int y = 0; y < height; y += 7) image.row(y).setTo(level(*rng));
  image.col(width / 2).setTo(255);
  return image;
}

// What the views resample against: cv::remap with the row's fixed-point
// maps (CV_16SC2 neighbourhood corners, CV_16UC1 fy * 32 + fx), unseen
// pixels mapped far outside (BORDER_CONSTANT black).
std::vector<uint8_t> Remapped(const cv::Mat& image, const TableRow& row) {
  const int n = static_cast<int>(row.offset.size());
  if (n == 0) return {};
  cv::Mat map1(1, n, CV_16SC2), map2(1, n, CV_16UC1);
  for (int u = 0; u < n; ++u) {
    const int32_t o = row.offset[u];
    const int fx = row.weight[u] & 0xff, fy = row.weight[u] >> 8;
    map1.at<cv::Vec2s>(0, u) = o < 0 ? cv::Vec2s(-100, -100)
                                     : cv::Vec2s(static_cast<int16_t>(o % image.cols),
                                                 static_cast<int16_t>(o / image.cols));
    map2.at<uint16_t>(0, u) = static_cast<uint16_t>(fy * 32 + fx);
  }
  cv::Mat out;
  cv::remap(image, out, map1, map2, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0));
  return std::vector<uint8_t>(out.ptr<uint8_t>(), out.ptr<uint8_t>() + n);
}

// The image's pairs, row by row, as TagDetector makes them.
std::vector<uint16_t> Pairs(const cv::Mat& image) {
  std::vector<uint16_t> pairs(image.total());
  for (int y = 0; y < image.rows; ++y) {
    MakePairRow(image.ptr<uint8_t>(y), y + 1 < image.rows ? image.ptr<uint8_t>(y + 1) : nullptr,
                image.cols, pairs.data() + static_cast<size_t>(y) * image.cols);
  }
  return pairs;
}

// The row through f, into a buffer with guard bytes after it.
std::vector<uint8_t> RunRow(RowFunction f, const std::vector<uint16_t>& pairs, const TableRow& row,
                            int guard) {
  const int n = static_cast<int>(row.offset.size());
  std::vector<uint8_t> out(n + guard, 0xa5);
  f(pairs.data(), row.offset.data(), row.weight.data(), n, out.data());
  return out;
}

TEST(ViewResample, PairsHoldEachPixelAndTheOneBelow) {
  std::mt19937 rng(5);
  const cv::Mat image = RandomImage(37, 29, &rng);
  const std::vector<uint16_t> pairs = Pairs(image);
  for (int y = 0; y < image.rows; ++y) {
    for (int x = 0; x < image.cols; ++x) {
      const uint16_t p = pairs[static_cast<size_t>(y) * image.cols + x];
      ASSERT_EQ(p & 0xff, image.at<uint8_t>(y, x)) << x << ", " << y;
      ASSERT_EQ(p >> 8, y + 1 < image.rows ? image.at<uint8_t>(y + 1, x) : 0) << x << ", " << y;
    }
  }
}

TEST(ViewResample, ScalarIsCvRemap) {
  std::mt19937 rng(11);
  for (const cv::Size size : {cv::Size(37, 29), cv::Size(101, 64), cv::Size(1023, 7)}) {
    const cv::Mat image = RandomImage(size.width, size.height, &rng);
    const std::vector<uint16_t> pairs = Pairs(image);
    for (int n = 0; n <= 70; ++n) {
      const TableRow row = RandomRow(size.width, size.height, n, &rng);
      const std::vector<uint8_t> out = RunRow(ResampleRowScalar, pairs, row, 0);
      EXPECT_EQ(out, Remapped(image, row)) << size << " n " << n;
    }
  }
}

void ExpectSameAsScalar(RowFunction f, const std::string& name) {
  std::mt19937 rng(23);
  int rows = 0;
  for (const cv::Size size : {cv::Size(37, 29), cv::Size(101, 64), cv::Size(1023, 7)}) {
    const std::vector<uint16_t> pairs = Pairs(RandomImage(size.width, size.height, &rng));
    for (int n = 0; n <= 70; ++n) {
      for (int repeat = 0; repeat < 4; ++repeat, ++rows) {
        const TableRow row = RandomRow(size.width, size.height, n, &rng);
        constexpr int kGuard = 40;  // past a row of a vector's width and more
        const std::vector<uint8_t> want = RunRow(ResampleRowScalar, pairs, row, kGuard);
        ASSERT_EQ(RunRow(f, pairs, row, kGuard), want) << name << " " << size << " n " << n;
      }
    }
  }
  EXPECT_EQ(rows, 3 * 71 * 4);
}

#if defined(__x86_64__) && defined(__GNUC__)
TEST(ViewResample, Avx2IsScalarBitForBit) {
  if (!HasAvx2()) GTEST_SKIP() << "the CPU has no AVX2";
  ExpectSameAsScalar(ResampleRowAvx2, "AVX2");
}

TEST(ViewResample, Avx512IsScalarBitForBit) {
  if (!HasAvx512()) GTEST_SKIP() << "the CPU has no AVX-512 (F, BW, VL)";
  ExpectSameAsScalar(ResampleRowAvx512, "AVX-512");
}
#endif

TEST(ViewResample, DispatchIsScalarBitForBit) { ExpectSameAsScalar(ResampleRow, "dispatch"); }

}  // namespace
}  // namespace corral::internal
