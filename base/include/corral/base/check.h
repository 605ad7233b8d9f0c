// CORRAL_CHECK: a broken documented precondition is a bug; say which and abort.
#pragma once

#include <cstdio>
#include <cstdlib>

#define CORRAL_CHECK(condition, message)                                                    \
  do {                                                                                      \
    if (!(condition)) {                                                                     \
      std::fprintf(stderr, "%s:%d: check failed: %s: %s\n", __FILE__, __LINE__, #condition, \
                   message);                                                                \
      std::abort();                                                                         \
    }                                                                                       \
  } while (false)
