// The collar detector's vectorized pre-test against the per-pixel test it
// stands in for: the floors it derives admit every pixel that test passes,
// and the pixels it skips all fail that test; its box filter of spans against
// cv::blur of the whole image.
#include "colour_prefilter.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <random>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace corral::internal {
namespace {

// CollarDetector::Detect's test of one pixel, without the elevation mask.
bool Passes(int b, int g, int r, float s_floor, float v_floor) {
  const int mx = std::max({r, g, b}), mn = std::min({r, g, b});
  return static_cast<float>(mx) >= v_floor &&
         static_cast<float>(mx - mn) >= s_floor * static_cast<float>(mx) && mx > mn;
}

struct Floors {
  float s, v;  // s_floor [1], v_floor [grey levels]
};
const Floors kFloors[] = {
    {0.3f, 0.06f * 255}, {0.5625f, 0.06f * 255}, {0.0f, 0.0f}, {1.0f, 254.5f}, {0.3f, 255.5f}};

TEST(ColourPrefilter, FloorsAdmitEveryPassingPixelAndAreTight) {
  for (const Floors& f : kFloors) {
    const PassFloor floor = LeastPassing(f.s, f.v);
    bool max_reached = false, spread_reached = false;
    for (int mx = 0; mx < 256; ++mx) {
      for (int mn = 0; mn <= mx; ++mn) {
        if (!Passes(mn, mn, mx, f.s, f.v)) continue;
        EXPECT_GE(mx, floor.max) << f.s << " " << f.v;
        EXPECT_GE(mx - mn, floor.spread) << f.s << " " << f.v;
        EXPECT_GE(256 * (mx - mn), floor.saturation_256 * mx) << f.s << " " << f.v;
        max_reached = max_reached || mx == floor.max;
        spread_reached = spread_reached || mx - mn == floor.spread;
      }
    }
    if (floor.max <= 255) {
      EXPECT_TRUE(max_reached && spread_reached) << f.s << " " << f.v;
    } else {
      EXPECT_FALSE(max_reached || spread_reached) << f.s << " " << f.v;
    }
  }
  EXPECT_EQ(LeastPassing(0.3f, 255.5f).max, 256);
}

// Rows of grey pixels with a few coloured and bright ones: every skipped
// pixel fails the test, and a scan stops only at a block that holds a pixel
// over both floors, or near the row's end; for the SSE2 form and the AVX2
// one (where the CPU has it), each with its block.
using SkipFunction = int (*)(const uint8_t*, int, const PassFloor&);
void ExpectSkipsOnlyFailingPixels(SkipFunction skip_failing, int block) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> level(0, 255), noise(-6, 6), length(1, 200);
  std::uniform_real_distribution<double> unit(0, 1);
  int skipped = 0, stops = 0;
  for (const Floors& f : kFloors) {
    const PassFloor floor = LeastPassing(f.s, f.v);
    for (int trial = 0; trial < 400; ++trial) {
      const int n = length(rng);
      std::vector<uint8_t> row(3 * static_cast<size_t>(n));
      const double coloured = unit(rng) * 0.05;
      for (int x = 0; x < n; ++x) {
        const int grey = level(rng);
        for (int c = 0; c < 3; ++c) {
          const int v = unit(rng) < coloured ? level(rng) : grey + noise(rng);
          row[3 * x + c] = static_cast<uint8_t>(std::clamp(v, 0, 255));
        }
      }
      // Scan as Detect does: skip, then test a block one by one.
      for (int x = 0; x < n;) {
        const int skip = skip_failing(row.data() + 3 * x, n - x, floor);
        ASSERT_GE(skip, 0);
        ASSERT_LE(skip, n - x);
        for (int k = x; k < x + skip; ++k) {
          ASSERT_FALSE(Passes(row[3 * k], row[3 * k + 1], row[3 * k + 2], f.s, f.v))
              << "pixel " << k << " of " << n;
        }
        skipped += skip;
        x += skip;
        if (x >= n) break;
        bool over = false;
        for (int k = x; k < std::min(n, x + block); ++k) {
          const int b = row[3 * k], g = row[3 * k + 1], r = row[3 * k + 2];
          const int mx = std::max({r, g, b}), mn = std::min({r, g, b});
          over = over || (mx >= floor.max && mx - mn >= floor.spread &&
                          256 * (mx - mn) >= floor.saturation_256 * mx);
        }
        EXPECT_TRUE(!kSkipVectorized || over || x + block + 1 > n)
            << "stopped at " << x << " of " << n;
        stops += over;
        x += block;
      }
    }
  }
  if (kSkipVectorized) {
    EXPECT_GT(skipped, 0);
    EXPECT_GT(stops, 0);
  }
}

TEST(ColourPrefilter, SkipsOnlyFailingPixels) {
  ExpectSkipsOnlyFailingPixels(SkipFailing, kSkipBlock);
}

#if defined(__x86_64__) && defined(__GNUC__)
TEST(ColourPrefilter, SkipsOnlyFailingPixelsAvx2) {
  if (!HasAvx2()) GTEST_SKIP() << "the CPU has no AVX2";
  ExpectSkipsOnlyFailingPixels(SkipFailingAvx2, kSkipBlockAvx2);
}
#endif

// Every window sum (uniform noise, saturated blocks, flat areas), spans at
// the image's edges, in the middle and a pixel wide, every radius: each
// filtered byte equals cv::blur's at that pixel, from the baseline copy and
// from the AVX2 one (where the CPU has it) alike.
void ExpectBoxFilterSpanIsCvBlur(bool avx2) {
  std::mt19937 rng(11);
  cv::Mat image(37, 53, CV_8UC3);
  cv::randu(image, cv::Scalar::all(0), cv::Scalar::all(256));
  image(cv::Rect(10, 5, 14, 12)).setTo(cv::Scalar(255, 255, 255));
  image(cv::Rect(30, 20, 12, 12)).setTo(cv::Scalar(0, 7, 255));
  std::uniform_int_distribution<int> column(0, image.cols - 1);
  for (int radius = 1; radius <= 5; ++radius) {
    const int k = 2 * radius + 1;
    cv::Mat want;
    cv::blur(image, want, cv::Size(k, k), cv::Point(-1, -1), cv::BORDER_REPLICATE);
    std::vector<Span> spans = {{0, image.cols - 1}, {0, 0}, {image.cols - 1, image.cols - 1}};
    for (int i = 0; i < 20; ++i) {
      const int a = column(rng), b = column(rng);
      spans.push_back({std::min(a, b), std::max(a, b)});
    }
    for (int y = 0; y < image.rows; ++y) {
      for (const Span& span : spans) {
        const int n = span.x1 - span.x0 + 1;
        std::vector<uint16_t> sums(3 * (n + 2 * radius));
        std::vector<uint8_t> got(3 * n);
        BoxFilterSpan(image.data, image.step, image.cols, image.rows, y, span, radius, sums.data(),
                      got.data(), avx2);
        const uint8_t* row = want.ptr<uint8_t>(y) + 3 * span.x0;
        for (int j = 0; j < 3 * n; ++j) {
          ASSERT_EQ(got[j], row[j])
              << (avx2 ? "AVX2" : "baseline") << " radius " << radius << " row " << y << " pixel "
              << span.x0 + j / 3 << " channel " << j % 3;
        }
      }
    }
  }
}

TEST(ColourPrefilter, BoxFilterSpanIsCvBlurBitForBit) { ExpectBoxFilterSpanIsCvBlur(false); }

#if defined(__x86_64__) && defined(__GNUC__)
TEST(ColourPrefilter, BoxFilterSpanAvx2IsCvBlurBitForBit) {
  if (!HasAvx2()) GTEST_SKIP() << "the CPU has no AVX2";
  ExpectBoxFilterSpanIsCvBlur(true);
}
#endif

}  // namespace
}  // namespace corral::internal
