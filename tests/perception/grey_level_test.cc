// The detector's single-pixel grey level (perception/src/grey_level.h)
// against cv::cvtColor over every 8-bit BGR triple, with and without alpha;
// the histogram of chosen pixels' levels against one counted from
// cv::cvtColor's image, and its AVX-512 form against the scalar reference on
// random images of odd widths, the last pixel among the chosen.
#include "grey_level.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <vector>

namespace corral::internal {
namespace {

// A 4096 x 4096 image holding each of the 2^24 triples once.
cv::Mat EveryTriple(int channels) {
  cv::Mat image(4096, 4096, CV_8UC(channels));
  for (uint32_t i = 0; i < (1u << 24); ++i) {
    uint8_t* p = image.data + static_cast<size_t>(channels) * i;
    p[0] = static_cast<uint8_t>(i);
    p[1] = static_cast<uint8_t>(i >> 8);
    p[2] = static_cast<uint8_t>(i >> 16);
    if (channels == 4) p[3] = static_cast<uint8_t>(i * 7919u >> 5);  // alpha ignored
  }
  return image;
}

void ExpectEveryTripleAgrees(int channels, int code) {
  const cv::Mat image = EveryTriple(channels);
  cv::Mat grey;
  cv::cvtColor(image, grey, code);
  int64_t wrong = 0;
  for (uint32_t i = 0; i < (1u << 24); ++i) {
    const uint8_t* p = image.data + static_cast<size_t>(channels) * i;
    wrong += GreyLevel(p[0], p[1], p[2]) != grey.data[i];
  }
  EXPECT_EQ(wrong, 0) << "of 2^24 triples, channels " << channels;
}

TEST(GreyLevel, EveryBgrTripleAsCvtColor) { ExpectEveryTripleAgrees(3, cv::COLOR_BGR2GRAY); }

TEST(GreyLevel, EveryBgraTripleAsCvtColor) { ExpectEveryTripleAgrees(4, cv::COLOR_BGRA2GRAY); }

// The formula is not a near miss that only the rounding hides: a known
// answer per channel and the extremes.
TEST(GreyLevel, KnownAnswers) {
  EXPECT_EQ(GreyLevel(0, 0, 0), 0);
  EXPECT_EQ(GreyLevel(255, 255, 255), 255);
  EXPECT_EQ(GreyLevel(255, 0, 0), 29);   // 0.114 * 255 = 29.07
  EXPECT_EQ(GreyLevel(0, 255, 0), 150);  // 0.587 * 255 = 149.7
  EXPECT_EQ(GreyLevel(0, 0, 255), 76);   // 0.299 * 255 = 76.2
}

// Random pixels of a random image (grey, BGR or BGRA) of odd width, sorted
// as the detector's samples are, the first and last pixel always among them.
struct Sampled {
  cv::Mat image;
  std::vector<int32_t> index;
};
Sampled RandomSamples(int channels, int width, int height, size_t n, std::mt19937* rng) {
  Sampled s;
  s.image.create(height, width, CV_8UC(channels));
  cv::randu(s.image, 0, 256);
  std::uniform_int_distribution<int32_t> pixel(0, width * height - 1);
  s.index = {0, width * height - 1};
  while (s.index.size() < n) s.index.push_back(pixel(*rng));
  std::sort(s.index.begin(), s.index.end());
  return s;
}

using Histogram = std::array<int, 256>;

Histogram Scalar(const Sampled& s) {
  Histogram h{};
  GreyHistogramScalar(s.image.data, s.image.channels(), s.index.data(), s.index.size(), h.data());
  return h;
}

TEST(GreyHistogram, ScalarCountsCvtColorsLevels) {
  std::mt19937 rng(3);
  for (const int channels : {1, 3, 4}) {
    const Sampled s = RandomSamples(channels, 101, 37, 500, &rng);
    cv::Mat grey = s.image;
    if (channels == 3) cv::cvtColor(s.image, grey, cv::COLOR_BGR2GRAY);
    if (channels == 4) cv::cvtColor(s.image, grey, cv::COLOR_BGRA2GRAY);
    Histogram want{};
    for (const int32_t i : s.index) ++want[grey.data[i]];
    EXPECT_EQ(Scalar(s), want) << "channels " << channels;
  }
}

#if defined(__x86_64__) && defined(__GNUC__)
TEST(GreyHistogram, Avx512IsScalar) {
  if (!GreyHistogramHasAvx512()) GTEST_SKIP() << "the CPU has no AVX-512 (F, BW)";
  std::mt19937 rng(5);
  int cases = 0;
  for (const int channels : {1, 3, 4}) {
    for (const cv::Size size : {cv::Size(1, 1), cv::Size(17, 3), cv::Size(101, 37)}) {
      for (size_t n = 1; n <= 70; ++n, ++cases) {
        const Sampled s = RandomSamples(channels, size.width, size.height, n, &rng);
        Histogram h{};
        GreyHistogramAvx512(s.image.data, channels, s.image.total(), s.index.data(), s.index.size(),
                            h.data());
        ASSERT_EQ(h, Scalar(s)) << "channels " << channels << " " << size << " n " << n;
      }
    }
  }
  EXPECT_EQ(cases, 3 * 3 * 70);
}
#endif

}  // namespace
}  // namespace corral::internal
