// HsvBounds' saturation and value tests on a pixel of 8-bit channels as a
// table, so that the collar detector classifies a pixel without dividing.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>

#include "corral/perception/collar_detector.h"

namespace corral::internal {

// For a pixel whose channels' max is mx and min mn: v = mx / 255 lies in
// [v_min, v_max] when v_ok[mx], and s = (mx - mn) / mx in [s_min, s_max]
// when mx - mn lies in [diff_lo[mx], diff_hi[mx]]. s grows with mx - mn
// (the division rounds monotonically), so the passing differences are a
// range; each bound is found by the same division HsvBounds::Contains is
// given, so the verdicts are its own.
struct SaturationValueTable {
  std::array<bool, 256> v_ok{};
  std::array<uint8_t, 256> diff_lo{}, diff_hi{};

  SaturationValueTable() = default;  // passes no pixel
  explicit SaturationValueTable(const HsvBounds& b) {
    for (int mx = 0; mx < 256; ++mx) {
      const double v = mx / 255.0;
      v_ok[mx] = !(v < b.v_min || v > b.v_max);
      int lo = 256, hi = 0;
      for (int diff = 1; diff <= mx; ++diff) {
        const double s = static_cast<double>(diff) / mx;
        if (s < b.s_min || s > b.s_max) continue;
        lo = std::min(lo, diff);
        hi = diff;
      }
      // None passes: the empty range [1, 0].
      diff_lo[mx] = static_cast<uint8_t>(hi >= lo ? lo : 1);
      diff_hi[mx] = static_cast<uint8_t>(hi >= lo ? hi : 0);
    }
  }

  // Whether s and v of a pixel with channel max mx > min mn pass.
  bool Passes(int mx, int mn) const {
    const int diff = mx - mn;
    return v_ok[mx] && diff >= diff_lo[mx] && diff <= diff_hi[mx];
  }
};

}  // namespace corral::internal
