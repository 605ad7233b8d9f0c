// Tests of ThreadCpuSeconds: it advances with this thread's work, not while
// it sleeps nor with another thread's work, never faster than the wall
// clock, and agrees with getrusage(RUSAGE_THREAD), an independent clock.
#include "corral/base/cpu_time.h"

#include <sys/resource.h>

#include <chrono>
#include <thread>

#include <gtest/gtest.h>

namespace corral {
namespace {

using Steady = std::chrono::steady_clock;

// Spins until this thread has used `seconds` of CPU by ThreadCpuSeconds.
void Spin(double seconds) {
  const double until = ThreadCpuSeconds() + seconds;
  volatile double sink = 0;
  while (ThreadCpuSeconds() < until) {
    for (int i = 0; i < 1000; ++i) sink = sink + i;
  }
}

double RusageThreadSeconds() {
  rusage u{};
  getrusage(RUSAGE_THREAD, &u);
  auto s = [](const timeval& t) { return static_cast<double>(t.tv_sec) + 1e-6 * t.tv_usec; };
  return s(u.ru_utime) + s(u.ru_stime);
}

TEST(ThreadCpuSeconds, AdvancesWithWorkAndNeverFasterThanTheWallClock) {
  const auto wall_start = Steady::now();
  const double cpu_start = ThreadCpuSeconds(), rusage_start = RusageThreadSeconds();
  Spin(0.1);
  const double cpu = ThreadCpuSeconds() - cpu_start;
  const double rusage = RusageThreadSeconds() - rusage_start;
  const double wall = std::chrono::duration<double>(Steady::now() - wall_start).count();
  EXPECT_GE(cpu, 0.1);
  EXPECT_LE(cpu, wall + 1e-3);
  // getrusage counts in microseconds, from the same scheduler accounting.
  EXPECT_NEAR(rusage, cpu, 0.01);
}

TEST(ThreadCpuSeconds, StandsStillWhileSleepingAndForAnotherThreadsWork) {
  const double start = ThreadCpuSeconds();
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  double other = 0;
  std::thread worker([&] {
    const double s = ThreadCpuSeconds();
    Spin(0.1);
    other = ThreadCpuSeconds() - s;
  });
  worker.join();
  EXPECT_GE(other, 0.1);
  EXPECT_LT(ThreadCpuSeconds() - start, 0.02);
}

}  // namespace
}  // namespace corral
