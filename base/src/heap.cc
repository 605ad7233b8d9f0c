// glibc's malloc thresholds (mallopt(3)).
#include "corral/base/heap.h"

#include <cstdlib>  // defines __GLIBC__ with glibc

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace corral {

bool KeepFreedHeapMemory() {
#if defined(__GLIBC__)
  // -1: never trim. 32 MiB: the largest mmap threshold glibc accepts on
  // 64-bit machines (half its heap size); setting either turns off glibc's
  // own adjustment of both.
  return mallopt(M_MMAP_THRESHOLD, 32 << 20) == 1 && mallopt(M_TRIM_THRESHOLD, -1) == 1;
#else
  return false;
#endif
}

}  // namespace corral
