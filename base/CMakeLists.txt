# corral_base: what every module may use and nothing of ours underlies: the
# time type (time.h), CORRAL_CHECK (check.h), sample percentiles
# (statistics.h), a thread's CPU time (cpu_time.h), what SIMD the CPU runs
# (cpu_features.h), the blocking queue between two threads
# (blocking_queue.h) and the heap's policy (heap.h).
# The queue's header uses the standard threads, so Threads is public.
find_package(Threads REQUIRED)
add_library(corral_base
  src/cpu_time.cc
  src/heap.cc
  src/statistics.cc)
add_library(corral::base ALIAS corral_base)
target_include_directories(corral_base PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(corral_base PUBLIC Threads::Threads)
