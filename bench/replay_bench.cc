// Benchmarks of `corral replay` on a dataset (the shipped sample, or the
// folder in CORRAL_REPLAY_DATASET, e.g. one made with `corral render ...
// --size 1024x768`): BM_Replay/prefetch:0 decodes every PNG on the replay's
// thread, BM_Replay/prefetch:4 four frames ahead on a second thread (the
// default); their peer BM_DecodeFrames decodes the same frames in the same
// order and does nothing else. Real time is the wall time of a whole replay,
// CPU time the main thread's (one core's work: with prefetch the decoding is
// not in it). The counter realtime_factor is the dataset's duration over the
// wall time. After the table: the ratios of each replay to the bare decoding
// and of prefetch to none.
#include <benchmark/benchmark.h>

#include <unistd.h>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <optional>
#include <string>

#include "corral/datasets/frame_reader.h"
#include "corral/pipeline/replay.h"

namespace corral {
namespace {

namespace fs = std::filesystem;

fs::path DatasetDir() {
  const char* dir = std::getenv("CORRAL_REPLAY_DATASET");
  return dir && *dir ? fs::path(dir) : fs::path(CORRAL_SOURCE_DIR) / "datasets" / "sample";
}

struct Fixture {
  std::optional<Dataset> dataset;
  std::optional<Team> team;
  std::string error;  // why the dataset could not be used
};

const Fixture& GetFixture() {
  static const Fixture f = [] {
    Fixture f;
    std::vector<DatasetProblem> problems;
    f.dataset = Dataset::Open(DatasetDir(), &problems);
    if (!f.dataset) {
      f.error = problems.empty() ? DatasetDir().string() : problems[0].Message();
      return f;
    }
    std::vector<TeamDocument> teams = LoadTeams(DatasetDir() / "team.yaml");
    if (teams.empty() || !teams[0].team) {
      f.error = (DatasetDir() / "team.yaml").string() + ": no team";
      return f;
    }
    f.team = *teams[0].team;
    return f;
  }();
  return f;
}

// The whole replay per iteration, with the given prefetch.
void BM_Replay(benchmark::State& state) {
  const Fixture& f = GetFixture();
  if (!f.team) return state.SkipWithError(f.error.c_str());
  ReplayOptions options;
  options.frames.prefetch = static_cast<int>(state.range(0));
  double realtime_factor = 0;
  for (auto _ : state) {
    std::string error;
    const std::optional<ReplayReport> r = Replay(*f.dataset, *f.team, options, nullptr, &error);
    if (!r) return state.SkipWithError(error.c_str());
    realtime_factor = r->realtime_factor;
  }
  state.counters["realtime_factor"] = realtime_factor;
}
BENCHMARK(BM_Replay)
    ->ArgName("prefetch")
    ->Arg(0)
    ->Arg(4)
    ->Iterations(2)
    ->UseRealTime()
    ->Unit(benchmark::kSecond);

// The peer: every frame of the replay decoded in its order, nothing else.
void BM_DecodeFrames(benchmark::State& state) {
  const Fixture& f = GetFixture();
  if (!f.dataset) return state.SkipWithError(f.error.c_str());
  std::vector<CameraFrame> frames;
  for (Dataset::Stream s = f.dataset->MergedFrames(); auto fr = s.Next();) frames.push_back(*fr);
  for (auto _ : state) {
    for (const CameraFrame& frame : frames) {
      DecodedFrame d = DecodeFrame(frame);
      if (!d.error.empty()) return state.SkipWithError(d.error.c_str());
      benchmark::DoNotOptimize(d.image.data);
    }
  }
}
BENCHMARK(BM_DecodeFrames)->Iterations(2)->UseRealTime()->Unit(benchmark::kSecond);

// The console table, then the ratios (real and main-thread CPU time).
class RatioReporter : public benchmark::ConsoleReporter {
 public:
  RatioReporter() : ConsoleReporter(isatty(fileno(stdout)) ? OO_ColorTabular : OO_Tabular) {}
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const Run& run : runs) {
      if (run.error_occurred || run.run_type != Run::RT_Iteration) continue;
      const std::string& args = run.run_name.args;
      times_[run.run_name.function_name + (args.empty() ? "" : "/" + args)] = {
          run.GetAdjustedRealTime(), run.GetAdjustedCPUTime()};
    }
  }
  void Finalize() override {
    ConsoleReporter::Finalize();
    auto print = [&](const std::string& a, const std::string& b) {
      const auto x = times_.find(a), y = times_.find(b);
      if (x == times_.end() || y == times_.end()) return;
      std::printf("ratio %s / %s = %.3f real, %.3f cpu\n", a.c_str(), b.c_str(),
                  x->second.real / y->second.real, x->second.cpu / y->second.cpu);
    };
    std::printf("dataset %s\n", DatasetDir().string().c_str());
    print("BM_Replay/prefetch:0", "BM_DecodeFrames");
    print("BM_Replay/prefetch:4", "BM_DecodeFrames");
    print("BM_Replay/prefetch:4", "BM_Replay/prefetch:0");
  }

 private:
  struct Time {
    double real = 0, cpu = 0;  // per iteration, in the table's unit
  };
  std::map<std::string, Time> times_;  // by name and arguments
};

}  // namespace
}  // namespace corral

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  corral::RatioReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  return 0;
}
