// Sample percentiles by interpolation between order statistics.
#include "corral/base/statistics.h"

#include <algorithm>
#include <cmath>

namespace corral {

Percentiles ComputePercentiles(std::vector<double> values) {
  Percentiles p;
  p.count = values.size();
  if (values.empty()) {
    p.median = p.p95 = NAN;
    return p;
  }
  std::sort(values.begin(), values.end());
  auto at = [&](double q) {
    const double h = q * (values.size() - 1);
    const size_t lo = static_cast<size_t>(std::floor(h));
    const size_t hi = std::min(lo + 1, values.size() - 1);
    return values[lo] + (h - lo) * (values[hi] - values[lo]);
  };
  p.median = at(0.5);
  p.p95 = at(0.95);
  return p;
}

}  // namespace corral
