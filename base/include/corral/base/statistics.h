// Summary statistics of a sample.
#pragma once

#include <cstddef>
#include <vector>

namespace corral {

// Median and 95th percentile of a sample; NaN when it is empty.
struct Percentiles {
  double median = 0.0;
  double p95 = 0.0;
  size_t count = 0;
};

// The median and 95th percentile of `values` (any order), each by linear
// interpolation between the order statistics (Hyndman and Fan's type 7, R's
// and NumPy's default): quantile q of the sorted x_0..x_{n-1} is
// x_lo + (h - lo) (x_hi - x_lo) at h = q (n - 1), lo = floor(h), hi = lo + 1
// (or n - 1).
Percentiles ComputePercentiles(std::vector<double> values);

}  // namespace corral
