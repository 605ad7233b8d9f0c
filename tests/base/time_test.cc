// Tests of the time type's conversions: known answers, truncation toward
// zero, and round trips of whole nanoseconds.
#include "corral/base/time.h"

#include <cstdint>

#include <gtest/gtest.h>

namespace corral {
namespace {

TEST(Time, KnownAnswers) {
  EXPECT_EQ(FromSeconds(1.5).count(), 1'500'000'000);
  EXPECT_EQ(FromSeconds(-0.25).count(), -250'000'000);
  EXPECT_EQ(FromSeconds(0).count(), 0);
  EXPECT_DOUBLE_EQ(ToSeconds(Nanoseconds(2'000'000'001)), 2.000000001);
  EXPECT_DOUBLE_EQ(ToSeconds(std::chrono::milliseconds(-40)), -0.04);
}

TEST(Time, FromSecondsTruncatesTowardZero) {
  EXPECT_EQ(FromSeconds(1.9e-9).count(), 1);
  EXPECT_EQ(FromSeconds(-1.9e-9).count(), -1);
}

TEST(Time, WholeNanosecondsRoundTripWithinOneNanosecond) {
  // Up to a day of stamps: a double holds 2^53 ns (104 days) exactly, so
  // the only loss is the seconds' rounding, under 1 ns.
  for (int64_t ns : {int64_t{1}, int64_t{999'999'999}, int64_t{123'456'789'012},
                     int64_t{86'400'000'000'000}, int64_t{-7'000'000'003}}) {
    const int64_t back = FromSeconds(ToSeconds(Nanoseconds(ns))).count();
    EXPECT_LE(std::abs(back - ns), 1) << ns;
  }
}

}  // namespace
}  // namespace corral
