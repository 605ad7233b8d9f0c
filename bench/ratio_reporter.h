// The console table of a benchmark binary (coloured on a terminal), then the
// ratios of ours over a peer's time, real and the main thread's CPU time (on
// a loaded machine the one-thread CPU ratio is the steadier figure); with
// --benchmark_repetitions, of the medians (CPU nan for a manual time).
#pragma once

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <benchmark/benchmark.h>

#include "corral/base/heap.h"

namespace corral {

class RatioReporter : public benchmark::ConsoleReporter {
 public:
  // The (ours, peer) pairs to compare, named "BM_Name/args", given the names
  // measured (sorted).
  using Pairs = std::function<std::vector<std::pair<std::string, std::string>>(
      const std::vector<std::string>& measured)>;

  explicit RatioReporter(Pairs pairs)
      : ConsoleReporter(isatty(fileno(stdout)) ? OO_ColorTabular : OO_Tabular),
        pairs_(std::move(pairs)) {}

  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const Run& run : runs) {
      if (run.error_occurred) continue;
      const bool median = run.run_type == Run::RT_Aggregate && run.aggregate_name == "median";
      if (run.run_type != Run::RT_Iteration && !median) continue;
      std::string name = run.run_name.function_name;
      if (!run.run_name.args.empty()) name.append("/").append(run.run_name.args);
      Time& t = times_[name];
      if (t.median && !median) continue;
      t = {run.GetAdjustedRealTime(), run.GetAdjustedCPUTime(), median,
           run.run_name.time_type == "manual_time"};
    }
  }

  void Finalize() override {
    ConsoleReporter::Finalize();
    std::vector<std::string> measured;
    for (const auto& [name, time] : times_) measured.push_back(name);
    for (const auto& [ours, peer] : pairs_(measured)) {
      const auto a = times_.find(ours), b = times_.find(peer);
      if (a == times_.end() || b == times_.end()) continue;
      // A manual time is measured elsewhere (another process): this thread's
      // CPU is not its cost.
      const bool manual = a->second.manual || b->second.manual;
      const double cpu = manual ? std::nan("") : a->second.cpu / b->second.cpu;
      std::printf("ratio %s / %s = %.3f real, %.3f cpu\n", ours.c_str(), peer.c_str(),
                  a->second.real / b->second.real, cpu);
    }
  }

 private:
  struct Time {
    double real = 0, cpu = 0;  // per iteration, in the table's unit
    bool median = false;       // of repetitions, else of the one run
    bool manual = false;       // the benchmark set its own iteration times
  };
  Pairs pairs_;
  std::map<std::string, Time> times_;
};

// A benchmark binary's main(), reporting the ratios of `pairs`; its heap
// keeps freed memory, as `corral`'s does.
inline int RunWithRatios(int argc, char** argv, RatioReporter::Pairs pairs) {
  KeepFreedHeapMemory();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  RatioReporter reporter(std::move(pairs));
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  return 0;
}

}  // namespace corral
