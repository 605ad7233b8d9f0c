// The collar model's range inversion (perception/src/falling_inverse.h)
// against a function whose inverse is known: the depression atan(h / r) of
// a point at range r seen from height h, inverted as h / tan(depression).
#include "falling_inverse.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace corral::internal {
namespace {

constexpr double kHeight = 0.3;  // [m]

double Depression(double range) { return std::atan2(kHeight, range); }

// n ranges log-spaced over [lo, hi] and their depressions.
FallingInverse Table(int n, double lo, double hi, std::vector<double>* ranges = nullptr,
                     std::vector<double>* values = nullptr) {
  std::vector<double> r, v;
  for (int i = 0; i < n; ++i) {
    r.push_back(lo * std::pow(hi / lo, i / (n - 1.0)));
    v.push_back(Depression(r.back()));
  }
  if (ranges) *ranges = r;
  if (values) *values = v;
  return FallingInverse(r, v);
}

TEST(FallingInverse, InvertsWithinItsFourthOrderError) {
  // The collar tables' spacing: 320 ranges over 0.24 .. 6.25 m.
  std::vector<double> ranges, values;
  const FallingInverse inverse = Table(320, 0.24, 6.25, &ranges, &values);
  double worst = 0;
  for (int i = 1; i < 20000; ++i) {
    const double d = values.front() + (values.back() - values.front()) * i / 20000.0;
    const std::optional<double> r = inverse.RangeFor(d);
    ASSERT_TRUE(r) << d;
    const double truth = kHeight / std::tan(d);
    worst = std::max(worst, std::abs(*r - truth) / truth);
  }
  EXPECT_LT(worst, 1e-8);
  // Halving the step cuts the error about 16-fold (at least 8-fold here).
  const FallingInverse coarse = Table(160, 0.24, 6.25);
  double coarse_worst = 0;
  for (int i = 1; i < 20000; ++i) {
    const double d = values.front() + (values.back() - values.front()) * i / 20000.0;
    const double truth = kHeight / std::tan(d);
    coarse_worst = std::max(coarse_worst, std::abs(*coarse.RangeFor(d) - truth) / truth);
  }
  EXPECT_GT(coarse_worst, 8 * worst);
}

TEST(FallingInverse, GivesTheTableRangesAtTheirValues) {
  std::vector<double> ranges, values;
  const FallingInverse inverse = Table(12, 0.5, 3.0, &ranges, &values);
  for (size_t i = 0; i < ranges.size(); ++i) {
    EXPECT_NEAR(*inverse.RangeFor(values[i]), ranges[i], 1e-15 * ranges[i]) << i;
  }
}

TEST(FallingInverse, RefusesValuesOutsideTheTable) {
  std::vector<double> ranges, values;
  const FallingInverse inverse = Table(12, 0.5, 3.0, &ranges, &values);
  EXPECT_FALSE(inverse.RangeFor(std::nextafter(values.front(), 10.0)));
  EXPECT_FALSE(inverse.RangeFor(std::nextafter(values.back(), -10.0)));
  EXPECT_FALSE(inverse.RangeFor(std::nan("")));
  EXPECT_TRUE(inverse.RangeFor(values.front()));
  EXPECT_TRUE(inverse.RangeFor(values.back()));
  // Fewer than 4 entries, or mismatched lengths: nothing inverts.
  EXPECT_FALSE(Table(3, 0.5, 3.0).RangeFor(Depression(1.0)));
  EXPECT_FALSE(FallingInverse(ranges, {values.begin(), values.end() - 1}).RangeFor(values[3]));
  EXPECT_FALSE(FallingInverse().RangeFor(0.1));
}

}  // namespace
}  // namespace corral::internal
