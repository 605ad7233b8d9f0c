// The time type of every stamp and duration: int64 nanoseconds on
// std::chrono, converted to seconds only at the edges.
#pragma once

#include <chrono>

namespace corral {

// Time since the start of a run, in nanoseconds (converted at the edges).
using Nanoseconds = std::chrono::nanoseconds;

// t [s] as a double.
inline double ToSeconds(Nanoseconds t) { return std::chrono::duration<double>(t).count(); }

// s [s] truncated toward zero to whole nanoseconds.
inline Nanoseconds FromSeconds(double s) {
  return std::chrono::duration_cast<Nanoseconds>(std::chrono::duration<double>(s));
}

}  // namespace corral
