// Tests of CORRAL_CHECK: a holding condition is evaluated once and passes
// without a word; a broken one aborts naming the file, the line, the
// condition and the message.
#include "corral/base/check.h"

#include <string>

#include <gtest/gtest.h>

namespace corral {
namespace {

TEST(CheckDeathTest, ABrokenConditionAbortsWithFileConditionAndMessage) {
  const int two = 2;
  EXPECT_DEATH(CORRAL_CHECK(two + 1 == 4, "arithmetic holds"),
               "check_test\\.cc:[0-9]+: check failed: two \\+ 1 == 4: arithmetic holds");
  const std::string built = "built at run time";
  EXPECT_DEATH(CORRAL_CHECK(two < 0, built.c_str()), "check failed: two < 0: built at run time");
}

TEST(Check, AHoldingConditionIsEvaluatedOnceAndPasses) {
  int evaluated = 0, messages = 0;
  auto message = [&] {
    ++messages;
    return "never needed";
  };
  CORRAL_CHECK(++evaluated == 1, message());
  EXPECT_EQ(evaluated, 1);
  EXPECT_EQ(messages, 0);  // the message is built only when the check fails
}

}  // namespace
}  // namespace corral
