// The grey level of a BGR pixel as cv::cvtColor's COLOR_BGR2GRAY (and
// COLOR_BGRA2GRAY) computes it for 8-bit images, so that a detector can read
// single pixels of a colour frame without converting it whole.
#pragma once

#include <cstdint>

namespace corral::internal {

// cv::cvtColor's fixed-point luma for 8 bits: 0.114 B + 0.587 G + 0.299 R in
// units of 2^-15 (3735, 19235, 9798, summing to 2^15), rounded to nearest.
inline uint8_t GreyLevel(uint8_t b, uint8_t g, uint8_t r) {
  return static_cast<uint8_t>((b * 3735 + g * 19235 + r * 9798 + (1 << 14)) >> 15);
}

}  // namespace corral::internal
