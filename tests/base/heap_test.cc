// KeepFreedHeapMemory against glibc's defaults, measured in page faults: a
// second round of the same large allocations faults its pages in again by
// default (a child process, which never calls it, shows that this is what
// the call changes) and not after the call, and the blocks come from the
// heap, not from mappings of their own.
#include "corral/base/heap.h"

#include <malloc.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <vector>

#include <gtest/gtest.h>

namespace corral {
namespace {

constexpr size_t kBlocks = 8, kBlockBytes = size_t{4} << 20;

long MinorFaults() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_minflt;
}

// One round: the blocks allocated, every page written, freed; the number
// of them glibc mapped on their own.
size_t Round() {
  std::vector<void*> blocks;
  const size_t mapped_before = mallinfo2().hblks;
  for (size_t k = 0; k < kBlocks; ++k) {
    void* b = std::malloc(kBlockBytes);
    if (!b) std::abort();
    std::memset(b, static_cast<int>(k + 1), kBlockBytes);
    blocks.push_back(b);
  }
  const size_t mapped = mallinfo2().hblks - mapped_before;
  for (void* b : blocks) std::free(b);
  return mapped;
}

struct Probe {
  size_t mapped = 0;       // blocks of the second round mapped on their own
  long second_faults = 0;  // page faults of the second round
};

Probe Measure() {
  Round();
  Probe p;
  const long before = MinorFaults();
  p.mapped = Round();
  p.second_faults = MinorFaults() - before;
  return p;
}

TEST(KeepFreedHeapMemory, ASecondRoundOfLargeBlocksFaultsNoPageIn) {
  // glibc's defaults, in a child that reports its second round's faults
  // (capped to fit the exit status).
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) _exit(static_cast<int>(std::min<long>(Measure().second_faults, 255)));
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  const int default_faults = WEXITSTATUS(status);
  // At least a page of every block (a huge page each, with transparent huge
  // pages) is faulted in again.
  EXPECT_GE(default_faults, static_cast<int>(kBlocks));

  ASSERT_TRUE(KeepFreedHeapMemory());
  const Probe kept = Measure();
  EXPECT_EQ(kept.mapped, 0u);
  EXPECT_LE(kept.second_faults, 2) << "glibc's defaults: " << default_faults;
}

}  // namespace
}  // namespace corral
