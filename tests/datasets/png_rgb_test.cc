// Tests of the frame reader's own PNG decoder (datasets/src/png_rgb.h): on
// 8-bit RGB PNGs it gives cv::imread's pixels (noisy and smooth images, so
// every row filter occurs, and every zlib strategy OpenCV writes); any other
// PNG, and broken data, it declines (false) for cv::imread to handle.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "../datasets/src/png_rgb.h"

namespace corral::internal {
namespace {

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

}  // namespace
}  // namespace corral::internal
