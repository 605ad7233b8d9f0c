// Benchmarks of `corral replay` on a dataset (the shipped sample, or the
// folder in CORRAL_REPLAY_DATASET, e.g. one made with `corral render ...
// --size 1024x768`): BM_Replay/prefetch:0 decodes every PNG on the replay's
// thread, BM_Replay/prefetch:4 four frames ahead on a second thread (the
// default); their peer BM_DecodeFrames decodes the same frames in the same
// order and does nothing else, and its own peer BM_ImreadFrames decodes them
// with cv::imread (the frame reader's decoder against OpenCV's). Real time is the wall time of a
// whole replay, CPU time the main thread's (one core's work: with prefetch the decoding is not in
// it). The counter realtime_factor is the dataset's duration over the wall time. After the table:
// the ratios of each replay to the bare decoding and of prefetch to none.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "corral/datasets/frame_reader.h"
#include "corral/pipeline/replay.h"
#include "ratio_reporter.h"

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

// Every camera frame of the dataset in the order the replay reads them.
std::vector<CameraFrame> ReplayOrder(const Dataset& dataset) {
  std::vector<CameraFrame> frames;
  for (Dataset::Stream s = dataset.MergedFrames(); auto fr = s.Next();) frames.push_back(*fr);
  return frames;
}

// The peer: every frame of the replay decoded in its order, nothing else.
void BM_DecodeFrames(benchmark::State& state) {
  const Fixture& f = GetFixture();
  if (!f.dataset) return state.SkipWithError(f.error.c_str());
  const std::vector<CameraFrame> frames = ReplayOrder(*f.dataset);
  for (auto _ : state) {
    for (const CameraFrame& frame : frames) {
      DecodedFrame d = DecodeFrame(frame);
      if (!d.error.empty()) return state.SkipWithError(d.error.c_str());
      benchmark::DoNotOptimize(d.image.data);
    }
  }
}
BENCHMARK(BM_DecodeFrames)->Iterations(2)->UseRealTime()->Unit(benchmark::kSecond);

// The peer of BM_DecodeFrames: the same frames through cv::imread.
void BM_ImreadFrames(benchmark::State& state) {
  const Fixture& f = GetFixture();
  if (!f.dataset) return state.SkipWithError(f.error.c_str());
  const std::vector<CameraFrame> frames = ReplayOrder(*f.dataset);
  for (auto _ : state) {
    for (const CameraFrame& frame : frames) {
      const cv::Mat image = cv::imread(frame.image.string(), cv::IMREAD_COLOR);
      if (image.empty()) return state.SkipWithError(frame.image.string().c_str());
      benchmark::DoNotOptimize(image.data);
    }
  }
}
BENCHMARK(BM_ImreadFrames)->Iterations(2)->UseRealTime()->Unit(benchmark::kSecond);

}  // namespace
}  // namespace corral

int main(int argc, char** argv) {
  std::printf("dataset %s\n", corral::DatasetDir().string().c_str());
  return corral::RunWithRatios(argc, argv, [](const std::vector<std::string>&) {
    return std::vector<std::pair<std::string, std::string>>{
        {"BM_Replay/prefetch:0", "BM_DecodeFrames"},
        {"BM_Replay/prefetch:4", "BM_DecodeFrames"},
        {"BM_Replay/prefetch:4", "BM_Replay/prefetch:0"},
        {"BM_DecodeFrames", "BM_ImreadFrames"}};
  });
}
