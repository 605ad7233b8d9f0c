// The detector's single-pixel grey level (perception/src/grey_level.h)
// against cv::cvtColor over every 8-bit BGR triple, with and without alpha.
#include "grey_level.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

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

}  // namespace
}  // namespace corral::internal
