// The tag views' row resampling (perception/src/view_resample.h): the scalar
// reference against cv::remap with the same fixed-point maps, and its AVX2
// and AVX-512 forms against the reference bit for bit, on random images of
// odd widths, random tables (unseen pixels among them) and rows of every
// length from 0 to past two vector widths, none writing past its row.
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

using RowFunction = void (*)(const uint8_t*, int, const int32_t*, const uint16_t*, int, uint8_t*);

// A random table row of n pixels for a width x height image, as
// TagDetector's tables are: the neighbourhood's rows 4 bytes each inside the
// image, about one pixel in 8 unseen (-1).
struct TableRow {
  std::vector<int32_t> offset;
  std::vector<uint16_t> weight;
};
TableRow RandomRow(int width, int height, int n, std::mt19937* rng) {
  std::uniform_int_distribution<int> x(0, width - 2), y(0, height - 2), f(0, 31), unseen(0, 7);
  TableRow row;
  while (static_cast<int>(row.offset.size()) < n) {
    const int x0 = x(*rng), y0 = y(*rng);
    if ((y0 + 1) * width + x0 + 4 > width * height) continue;
    row.offset.push_back(unseen(*rng) == 0 ? -1 : y0 * width + x0);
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

// The row through f, into a buffer with guard bytes after it.
std::vector<uint8_t> RunRow(RowFunction f, const cv::Mat& image, const TableRow& row, int guard) {
  const int n = static_cast<int>(row.offset.size());
  std::vector<uint8_t> out(n + guard, 0xa5);
  f(image.data, image.cols, row.offset.data(), row.weight.data(), n, out.data());
  return out;
}

TEST(ViewResample, ScalarIsCvRemap) {
  std::mt19937 rng(11);
  for (const cv::Size size : {cv::Size(37, 29), cv::Size(101, 64), cv::Size(1023, 7)}) {
    const cv::Mat image = RandomImage(size.width, size.height, &rng);
    for (int n = 0; n <= 70; ++n) {
      const TableRow row = RandomRow(size.width, size.height, n, &rng);
      const std::vector<uint8_t> out = RunRow(ResampleRowScalar, image, row, 0);
      EXPECT_EQ(out, Remapped(image, row)) << size << " n " << n;
    }
  }
}

void ExpectSameAsScalar(RowFunction f, const std::string& name) {
  std::mt19937 rng(23);
  int rows = 0;
  for (const cv::Size size : {cv::Size(37, 29), cv::Size(101, 64), cv::Size(1023, 7)}) {
    const cv::Mat image = RandomImage(size.width, size.height, &rng);
    for (int n = 0; n <= 70; ++n) {
      for (int repeat = 0; repeat < 4; ++repeat, ++rows) {
        const TableRow row = RandomRow(size.width, size.height, n, &rng);
        constexpr int kGuard = 40;  // past a row of a vector's width and more
        const std::vector<uint8_t> want = RunRow(ResampleRowScalar, image, row, kGuard);
        ASSERT_EQ(RunRow(f, image, row, kGuard), want) << name << " " << size << " n " << n;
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
