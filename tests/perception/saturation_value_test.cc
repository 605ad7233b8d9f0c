// The collar detector's tabulated saturation and value tests
// (perception/src/saturation_value.h) against HsvBounds::Contains on every
// pixel max and min, for bounds on and between the levels 8-bit channels
// give.
#include "saturation_value.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

namespace corral::internal {
namespace {

// Whether HsvBounds::Contains passes s and v of a pixel with channel max mx
// and min mn (its hue set inside the bounds).
bool ContainsPixel(const HsvBounds& b, int mx, int mn) {
  const double hue = b.h_min <= b.h_max ? (b.h_min + b.h_max) / 2 : b.h_min;
  return b.Contains(hue, static_cast<double>(mx - mn) / mx, mx / 255.0);
}

TEST(SaturationValueTable, GivesHsvBoundsVerdictOnEveryPixel) {
  std::vector<HsvBounds> all;
  // Whole ranges, nothing, exact levels (k / 255, k / mx) and their
  // neighbours, and random bounds.
  all.push_back(HsvBounds{});
  all.push_back(HsvBounds{0, 360, 1, 1, 1, 1});
  all.push_back(HsvBounds{0, 360, 0, 0, 0, 0});
  all.push_back(HsvBounds{10, 50, 0.5, 0.5, 100 / 255.0, 100 / 255.0});
  all.push_back(HsvBounds{300, 20, 1 / 3.0, 2 / 3.0, 0.2, 0.8});
  all.push_back(HsvBounds{0, 360, std::nextafter(0.5, 1.0), 1, std::nextafter(0.4, 0.0), 1});
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> unit(0, 1);
  for (int k = 0; k < 40; ++k) {
    double s0 = unit(rng), s1 = unit(rng), v0 = unit(rng), v1 = unit(rng);
    if (s0 > s1) std::swap(s0, s1);
    if (v0 > v1) std::swap(v0, v1);
    if (k % 2) {  // bounds on the levels themselves
      s0 = std::round(s0 * 37) / 37, s1 = std::round(s1 * 37) / 37;
      v0 = std::round(v0 * 255) / 255, v1 = std::round(v1 * 255) / 255;
    }
    all.push_back(HsvBounds{0, 360, s0, s1, v0, v1});
  }
  for (size_t k = 0; k < all.size(); ++k) {
    const HsvBounds& b = all[k];
    const SaturationValueTable table(b);
    int passed = 0, wrong = 0;
    for (int mx = 1; mx < 256; ++mx) {
      for (int mn = 0; mn < mx; ++mn) {
        const bool want = ContainsPixel(b, mx, mn);
        passed += want;
        if (table.Passes(mx, mn) != want) {
          ++wrong;
          ADD_FAILURE() << "bounds " << k << " (s " << b.s_min << ".." << b.s_max << ", v "
                        << b.v_min << ".." << b.v_max << "): mx " << mx << " mn " << mn
                        << ": table " << table.Passes(mx, mn) << ", Contains " << want;
        }
        if (wrong > 5) return;
      }
    }
    if (k == 0) {
      EXPECT_EQ(passed, 255 * 256 / 2);  // every pixel with mx > mn
    }
    if (k == 2) {
      EXPECT_EQ(passed, 0);  // s = 0 needs mx == mn
    }
  }
  EXPECT_FALSE(SaturationValueTable().Passes(200, 10));  // the default passes nothing
}

}  // namespace
}  // namespace corral::internal
