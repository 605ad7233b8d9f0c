// `corral dataset check` and `corral dataset info`: validate and summarize a
// recorded dataset (DESIGN.md §5).
#include <cstdio>

#include "corral/apps/commands.h"
#include "corral/datasets/dataset.h"
#include "json_writer.h"

namespace corral {

int RunDatasetCheck(const DatasetCommand& command, std::ostream& out, std::ostream& err) {
  const std::vector<DatasetProblem> problems = CheckDataset(command.dir);
  for (const DatasetProblem& p : problems) err << p.Message() << "\n";
  if (command.json) {
    JsonWriter j;
    j.BeginObject().Key("dataset").String(command.dir.string());
    j.Key("ok").Bool(problems.empty()).Key("problems").BeginArray();
    for (const DatasetProblem& p : problems) {
      j.BeginObject().Key("file").String(p.file.string()).Key("line").Int(p.line);
      j.Key("message").String(p.message).EndObject();
    }
    j.EndArray().EndObject();
    out << j.str() << "\n";
  } else {
    out << command.dir.string() << ": "
        << (problems.empty() ? "ok" : std::to_string(problems.size()) + " problem(s)") << "\n";
  }
  return problems.empty() ? kExitOk : kExitFailure;
}

int RunDatasetInfo(const DatasetCommand& command, std::ostream& out, std::ostream& err) {
  std::vector<DatasetProblem> problems;
  const auto dataset = Dataset::Open(command.dir, &problems);
  if (!dataset) {
    for (const DatasetProblem& p : problems) err << p.Message() << "\n";
    err << command.dir.string()
        << ": cannot be opened; `corral dataset check` lists every problem\n";
    return kExitFailure;
  }
  const DatasetSummary s = Summarize(*dataset);
  if (command.json) {
    JsonWriter j;
    j.BeginObject().Key("dataset").String(command.dir.string());
    j.Key("start_s").Number(s.start_s).Key("duration_s").Number(s.duration_s);
    j.Key("ground_truth_samples").Int(static_cast<long long>(s.ground_truth_samples));
    j.Key("robots").BeginArray();
    for (const auto& r : s.robots) {
      j.BeginObject().Key("id").Int(r.id).Key("frames").Int(static_cast<long long>(r.frames));
      j.Key("duration_s").Number(r.duration_s).Key("rate_hz").Number(r.rate_hz);
      j.Key("gaps").Int(r.gaps).Key("largest_gap_s").Number(r.largest_gap_s);
      j.Key("camera_model").String(r.camera_model);
      j.Key("resolution").BeginArray().Int(r.width).Int(r.height).EndArray().EndObject();
    }
    j.EndArray().EndObject();
    out << j.str() << "\n";
    return kExitOk;
  }
  char line[200];
  std::snprintf(line, sizeof(line),
                "%s: %zu robots, %.3f s from t = %.3f s, %zu ground-truth rows\n",
                command.dir.string().c_str(), s.robots.size(), s.duration_s, s.start_s,
                s.ground_truth_samples);
  out << line;
  std::snprintf(line, sizeof(line), "  %5s %7s %9s %9s %5s %10s  %s\n", "robot", "frames",
                "span [s]", "rate [Hz]", "gaps", "max gap[s]", "camera");
  out << line;
  for (const auto& r : s.robots) {
    std::snprintf(line, sizeof(line), "  %5d %7zu %9.3f %9.2f %5d %10.3f  %s %dx%d\n", r.id,
                  r.frames, r.duration_s, r.rate_hz, r.gaps, r.largest_gap_s,
                  r.camera_model.c_str(), r.width, r.height);
    out << line;
  }
  return kExitOk;
}

}  // namespace corral
