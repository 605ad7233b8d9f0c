// The `corral` command-line tool.
#include <iostream>

#include "corral/apps/commands.h"
#include "corral/base/heap.h"

int main(int argc, char** argv) {
  corral::KeepFreedHeapMemory();  // no page faults for the buffers each step frees
  return corral::RunMain(argc, argv, std::cout, std::cerr);
}
