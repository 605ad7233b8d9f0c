// CPU time, for the stage times the replay and the node report.
#pragma once

namespace corral {

// The calling thread's CPU time [s] (CLOCK_THREAD_CPUTIME_ID): user and
// system time of this thread alone, not of the process.
double ThreadCpuSeconds();

}  // namespace corral
