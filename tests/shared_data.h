// For tests that read the real-image data sets kept outside the repository
// (the CORRAL_DATA_DIR cache variable, CMakeLists.txt): skip when the
// data is missing, except under CI=true, where that is a failure.
#pragma once

#include <cstdlib>
#include <string>

#include <gtest/gtest.h>

namespace corral::testing {

// Whether the tests run under CI (CI=true), where nothing may be skipped for
// want of data.
inline bool UnderCi() {
  const char* ci = std::getenv("CI");
  return ci && std::string(ci) == "true";
}

}  // namespace corral::testing

// In a test body: unless `present`, fails the test under CI and skips it
// otherwise, naming `what` (the file or folder missing).
#define CORRAL_SKIP_WITHOUT_DATA(present, what)                                    \
  do {                                                                             \
    if (!(present)) {                                                              \
      if (::corral::testing::UnderCi()) FAIL() << "test data missing: " << (what); \
      GTEST_SKIP() << "test data missing: " << (what) << " (set CORRAL_DATA_DIR)"; \
    }                                                                              \
  } while (0)
