// HsvBounds' saturation and value tests on a pixel of 8-bit channels as a
// table, so that the collar detector classifies a pixel without dividing.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>

#include "corral/perception/collar_detector.h"

namespace corral::internal {

// For a pixel whose channels' max is mx and min mn: v = mx / 255 lies in
// [v_min, v_max] and s = (mx - mn) / mx in [s_min, s_max] when mx - mn lies
// in [lo, hi] of entry[mx] = lo | hi << 8 (the empty [1, 0] where v fails).
// s grows with mx - mn (the division rounds monotonically), so the passing
// differences are a range; each bound is found by the same division
// HsvBounds::Contains is given, so the verdicts are its own. One int32 an
// entry, so that a vector form gathers them.
struct SaturationValueTable {
  std::array<int32_t, 256> entry{};

  SaturationValueTable() = default;  // passes no pixel
  explicit SaturationValueTable(const HsvBounds& b) {
    for (int mx = 0; mx < 256; ++mx) {
      const double v = mx / 255.0;
      int lo = 256, hi = 0;
      for (int diff = 1; diff <= mx && !(v < b.v_min || v > b.v_max); ++diff) {
        const double s = static_cast<double>(diff) / mx;
        if (s < b.s_min || s > b.s_max) continue;
        lo = std::min(lo, diff);
        hi = diff;
      }
      entry[mx] = hi >= lo ? lo | hi << 8 : 1;
    }
  }

  // Whether s and v of a pixel with channel max mx > min mn pass.
  bool Passes(int mx, int mn) const {
    const int diff = mx - mn;
    return diff >= (entry[mx] & 0xff) && diff <= (entry[mx] >> 8);
  }
};

}  // namespace corral::internal
