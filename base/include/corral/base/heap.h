// How the process's heap hands memory back: kept, for loops that free and
// allocate the same large buffers every step.
#pragma once

namespace corral {

// From the call on, freed heap memory stays with the process for its next
// allocations: glibc's malloc returns nothing from the top of its heaps to
// the system and serves blocks up to 32 MiB from its heaps rather than from
// fresh mappings of their own. Each page the system maps afresh costs a page
// fault when first touched, and the estimator's solver builds and frees its
// Jacobians and normal equations on every update, so with glibc's defaults
// every update faults them in again. The process holds its peak heap
// instead. Call it once at the start of a program, before its threads;
// false, and nothing changed, with another C library or when glibc refuses.
bool KeepFreedHeapMemory();

}  // namespace corral
