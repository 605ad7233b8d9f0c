// The collar detector's per-pixel stage against what it stands in for: the
// span box smoothing against cv::blur on the detector's region of interest,
// the vectorized pre-test against the per-pixel test (the floors it derives
// admit every pixel that test passes, the pixels it skips all fail it).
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
// over both floors, or near the row's end.
TEST(ColourPrefilter, SkipsOnlyFailingPixels) {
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
        const int skip = SkipFailing(row.data() + 3 * x, n - x, floor);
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
        for (int k = x; k < std::min(n, x + kSkipBlock); ++k) {
          const int b = row[3 * k], g = row[3 * k + 1], r = row[3 * k + 2];
          const int mx = std::max({r, g, b}), mn = std::min({r, g, b});
          over = over || (mx >= floor.max && mx - mn >= floor.spread &&
                          256 * (mx - mn) >= floor.saturation_256 * mx);
        }
        EXPECT_TRUE(!kSkipVectorized || over || x + kSkipBlock + 1 > n)
            << "stopped at " << x << " of " << n;
        stops += over;
        x += kSkipBlock;
      }
    }
  }
  if (kSkipVectorized) {
    EXPECT_GT(skipped, 0);
    EXPECT_GT(stops, 0);
  }
}

// cv::blur with BORDER_REPLICATE on a region of interest (which reads the
// image's pixels around the region, repeating only the image's edge), as
// CollarDetector::Detect ran it, at every pixel of random spans of the region.
TEST(ColourPrefilter, BoxBlurSpansEqualsCvBlur) {
  std::mt19937 rng(11);
  int compared = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const int w = 8 + static_cast<int>(rng() % 120), h = 6 + static_cast<int>(rng() % 90);
    cv::Mat image(h, w, CV_8UC3);
    cv::randu(image, 0, 256);
    const int x = static_cast<int>(rng() % w), y = static_cast<int>(rng() % h);
    const cv::Rect roi(x, y, 1 + static_cast<int>(rng() % (w - x)),
                       1 + static_cast<int>(rng() % (h - y)));
    const int radius = 1 + trial % 5;  // smoothing_px 1..5
    cv::Mat expected;
    cv::blur(image(roi), expected, cv::Size(2 * radius + 1, 2 * radius + 1), cv::Point(-1, -1),
             cv::BORDER_REPLICATE);
    std::vector<std::vector<Span>> spans(roi.height);
    for (std::vector<Span>& row : spans) {
      for (int a = roi.x; a < roi.x + roi.width;) {
        const int b = std::min(roi.x + roi.width - 1, a + static_cast<int>(rng() % 40));
        if (rng() % 3) row.push_back({a, b});
        a = b + 1 + static_cast<int>(rng() % 5);
      }
    }
    cv::Mat smoothed;
    BoxBlurSpans(image, roi.y, spans, radius, &smoothed);
    ASSERT_EQ(smoothed.rows, roi.height);
    ASSERT_EQ(smoothed.cols, w);
    for (int r = 0; r < roi.height; ++r) {
      for (const Span& span : spans[r]) {
        for (int c = span.x0; c <= span.x1; ++c) {
          ASSERT_EQ(smoothed.at<cv::Vec3b>(r, c), expected.at<cv::Vec3b>(r, c - roi.x))
              << "trial " << trial << " pixel " << c << ", " << roi.y + r;
          ++compared;
        }
      }
    }
  }
  EXPECT_GT(compared, 10000);
}

// Every 3 x 3 sum through BoxBlurSpans: a uniform image of each grey level
// g gives g, and a single bright pixel of level v over 0 gives round(v / 9),
// the sums 0..9 * 255 all reached as g * 9 and v.
TEST(ColourPrefilter, BoxBlurSpansRoundsEverySumToNearest) {
  const std::vector<std::vector<Span>> spans(3, std::vector<Span>{{0, 4}});
  cv::Mat smoothed;
  for (int g = 0; g < 256; ++g) {
    const cv::Mat uniform(3, 5, CV_8UC3, cv::Scalar(g, g, g));
    BoxBlurSpans(uniform, 0, spans, 1, &smoothed);
    ASSERT_EQ(smoothed.at<cv::Vec3b>(1, 2), cv::Vec3b(g, g, g));
  }
  for (int sum = 0; sum <= 9 * 255; ++sum) {
    // A 3 x 3 image whose nine pixels sum to `sum` in each channel.
    cv::Mat image(3, 3, CV_8UC3, cv::Scalar(0, 0, 0));
    for (int i = 0, left = sum; i < 9; ++i) {
      const int v = std::min(left, 255);
      image.at<cv::Vec3b>(i / 3, i % 3) = cv::Vec3b(v, v, v);
      left -= v;
    }
    BoxBlurSpans(image, 0, std::vector<std::vector<Span>>{{}, {{1, 1}}, {}}, 1, &smoothed);
    const int expected = (2 * sum + 9) / 18;
    ASSERT_EQ(smoothed.at<cv::Vec3b>(1, 1)[0], expected) << "sum " << sum;
  }
}

}  // namespace
}  // namespace corral::internal
