// Tests of ComputePercentiles: known answers (the replay's contract, type 7
// as NumPy's and R's default), and random samples against an independent
// oracle: Hyndman and Fan's formula for type 7 (1-based j = floor(n p + m),
// m = 1 - p) on order statistics found with nth_element, and the textbook
// median (middle value, or the mean of the two middle ones).
#include "corral/base/statistics.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace corral {
namespace {

// The k-th smallest (1-based) of `values`.
double OrderStatistic(std::vector<double> values, size_t k) {
  std::nth_element(values.begin(), values.begin() + (k - 1), values.end());
  return values[k - 1];
}

// Type 7 by Hyndman and Fan's definition, Q(p) = (1 - g) x_(j) + g x_(j+1).
double Type7(const std::vector<double>& values, double p) {
  const double n = static_cast<double>(values.size());
  const double m = 1 - p;
  const double j = std::floor(n * p + m);
  const double g = n * p + m - j;
  const size_t lo = static_cast<size_t>(j);
  const double x_lo = OrderStatistic(values, lo);
  const double x_hi = lo < values.size() ? OrderStatistic(values, lo + 1) : x_lo;
  return (1 - g) * x_lo + g * x_hi;
}

double TextbookMedian(const std::vector<double>& values) {
  const size_t n = values.size();
  if (n % 2 == 1) return OrderStatistic(values, n / 2 + 1);
  return 0.5 * (OrderStatistic(values, n / 2) + OrderStatistic(values, n / 2 + 1));
}

TEST(Percentiles, InterpolateBetweenOrderStatistics) {
  const Percentiles p = ComputePercentiles({4, 1, 3, 2, 5});
  EXPECT_DOUBLE_EQ(p.median, 3);
  EXPECT_DOUBLE_EQ(p.p95, 4.8);  // h = 0.95 * 4 = 3.8: between 4 and 5
  EXPECT_EQ(p.count, 5u);
  // NumPy: np.percentile(range(1, 11), [50, 95]) = [5.5, 9.55].
  const Percentiles ten = ComputePercentiles({10, 9, 8, 7, 6, 5, 4, 3, 2, 1});
  EXPECT_DOUBLE_EQ(ten.median, 5.5);
  EXPECT_DOUBLE_EQ(ten.p95, 9.55);
}

TEST(Percentiles, EmptyIsNaNAndOneValueIsItself) {
  const Percentiles empty = ComputePercentiles({});
  EXPECT_TRUE(std::isnan(empty.median));
  EXPECT_TRUE(std::isnan(empty.p95));
  EXPECT_EQ(empty.count, 0u);
  const Percentiles one = ComputePercentiles({-2.5});
  EXPECT_EQ(one.median, -2.5);
  EXPECT_EQ(one.p95, -2.5);
  EXPECT_EQ(one.count, 1u);
}

TEST(Percentiles, AgreeWithAnIndependentOracleOnRandomSamples) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> size(1, 60), level(-5, 5);
  std::normal_distribution<double> noise(0, 3);
  for (int trial = 0; trial < 500; ++trial) {
    std::vector<double> values(static_cast<size_t>(size(rng)));
    // Every third sample with ties (integer levels), the rest continuous.
    for (double& v : values) v = trial % 3 == 0 ? level(rng) : noise(rng);
    const Percentiles p = ComputePercentiles(values);
    EXPECT_EQ(p.count, values.size());
    EXPECT_NEAR(p.median, Type7(values, 0.5), 1e-12) << "trial " << trial;
    EXPECT_NEAR(p.median, TextbookMedian(values), 1e-12) << "trial " << trial;
    EXPECT_NEAR(p.p95, Type7(values, 0.95), 1e-12) << "trial " << trial;
    EXPECT_LE(p.median, p.p95);
    EXPECT_LE(p.p95, *std::max_element(values.begin(), values.end()));
  }
}

}  // namespace
}  // namespace corral
