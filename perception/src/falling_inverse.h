// The inverse of a smooth function that falls as the range grows, from a
// table of its values at increasing ranges (the collar model's depression
// against range): the range at which it takes a given value, by 4-point
// Lagrange interpolation of log range in the value. Its error goes as the
// fourth power of the table's step in log range.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <functional>
#include <optional>
#include <vector>

namespace corral::internal {

class FallingInverse {
 public:
  FallingInverse() = default;  // inverts nothing
  // ranges > 0 increasing, values[i] = f(ranges[i]) strictly decreasing,
  // at least 4 of each (else the inverse inverts nothing).
  FallingInverse(const std::vector<double>& ranges, std::vector<double> values)
      : values_(std::move(values)) {
    if (ranges.size() != values_.size() || ranges.size() < 4) {
      values_.clear();
      return;
    }
    for (const double r : ranges) log_ranges_.push_back(std::log(r));
  }

  // The range where f takes `value`; nullopt outside [f(last), f(first)].
  std::optional<double> RangeFor(double value) const {
    if (values_.empty() || !(value <= values_.front() && value >= values_.back())) {
      return std::nullopt;
    }
    // The first entry at or below the value, and the 4 nodes around it.
    const size_t hi = static_cast<size_t>(
        std::lower_bound(values_.begin(), values_.end(), value, std::greater<double>()) -
        values_.begin());
    const size_t a = std::min(hi < 2 ? 0 : hi - 2, values_.size() - 4);
    double log_range = 0;
    for (size_t k = a; k < a + 4; ++k) {
      double l = 1;
      for (size_t m = a; m < a + 4; ++m) {
        if (m != k) l *= (value - values_[m]) / (values_[k] - values_[m]);
      }
      log_range += l * log_ranges_[k];
    }
    return std::exp(log_range);
  }

 private:
  std::vector<double> log_ranges_;
  std::vector<double> values_;
};

}  // namespace corral::internal
