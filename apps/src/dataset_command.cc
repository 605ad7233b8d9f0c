// `corral dataset check`, `info`, `export` and `import`: validate, summarize
// and convert a recorded dataset (docs/design.md, Formats) to and from MCAP.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <fstream>

#include "corral/apps/commands.h"
#include "corral/datasets/dataset.h"
#include "corral/datasets/mcap.h"
#include "corral/pipeline/replay.h"
#include "corral/scene/team.h"
#include "json_writer.h"

namespace corral {

int RunDatasetCheck(const DatasetCommand& command, std::ostream& out, std::ostream& err) {
  std::vector<DatasetProblem> problems = CheckDataset(command.dir);
  if (problems.empty()) {
    // Every file passes: what replay (and node, one robot of it) refuses
    // before its first frame is still a problem.
    const std::optional<Dataset> dataset = Dataset::Open(command.dir, &problems);
    const std::vector<TeamDocument> teams = LoadTeams(dataset->dir() / "team.yaml");
    std::vector<std::string> warnings;
    std::string why;
    if (!CanReplay(*dataset, *teams.at(0).team, ReplayOptions{}, &warnings, &why)) {
      problems.push_back({{}, 0, why});
    }
    for (const std::string& w : warnings) err << "warning: " << w << "\n";
  }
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

namespace {

// A progress bar on stderr, drawn when it is a terminal or when asked.
std::function<void(size_t, size_t)> ProgressBar(bool asked, std::ostream& err) {
  if (!asked && !::isatty(STDERR_FILENO)) return nullptr;
  return [&err](size_t done, size_t total) {
    const int width = 30, filled = static_cast<int>(width * done / std::max<size_t>(total, 1));
    err << "\r[" << std::string(filled, '#') << std::string(width - filled, ' ') << "] " << done
        << "/" << total << " frames" << (done == total ? "\n" : "") << std::flush;
  };
}

// "FILE: N frames, M ground-truth poses, S MB in T s (R frames/s)".
std::string TransferLine(const std::string& what, const McapTransferSummary& s, double seconds) {
  char line[256];
  std::snprintf(line, sizeof(line),
                "%s: %zu frames, %zu ground-truth poses, %.2f MB MCAP in %.2f s (%.0f frames/s)\n",
                what.c_str(), s.frames, s.ground_truth, static_cast<double>(s.bytes) / 1e6, seconds,
                seconds > 0 ? static_cast<double>(s.frames) / seconds : 0.0);
  return line;
}

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

int RunDatasetExport(const DatasetExportCommand& command, std::ostream& out, std::ostream& err) {
  McapExportOptions options;
  options.progress = ProgressBar(command.progress, err);
  McapTransferSummary summary;
  std::string error;
  const auto start = std::chrono::steady_clock::now();
  if (!ExportMcap(command.dir, command.mcap, options, &summary, &error)) {
    err << error << "\n";
    return kExitRefused;
  }
  out << TransferLine(command.mcap.string(), summary, SecondsSince(start));
  return kExitOk;
}

int RunDatasetImport(const DatasetImportCommand& command, std::ostream& out, std::ostream& err) {
  McapImportOptions options;
  if (command.team) {
    std::ifstream in(*command.team, std::ios::binary);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (!in && !in.eof()) {
      err << command.team->string() << ": --team: cannot be read\n";
      return kExitRefused;
    }
    if (text.empty()) {
      err << command.team->string() << ": --team: missing or empty\n";
      return kExitRefused;
    }
    options.team_yaml = std::move(text);
  }
  for (const std::string& spec : command.cameras) {
    const size_t eq = spec.find('=');
    int robot = -1;
    std::string path = spec;
    if (eq != std::string::npos) {
      const std::string id = spec.substr(0, eq);
      if (id.empty() || id.size() > 9 || id.find_first_not_of("0123456789") != std::string::npos) {
        err << "--camera " << spec << ": '" << id << "' is not a robot id (ID=sensor.yaml)\n";
        return kExitRefused;
      }
      robot = std::stoi(id);
      path = spec.substr(eq + 1);
    }
    std::vector<DatasetProblem> problems;
    const std::optional<CameraSensor> sensor = LoadSensor(path, &problems);
    if (!sensor) {
      for (const DatasetProblem& p : problems) err << p.Message() << "\n";
      err << "--camera " << spec << ": not a usable sensor.yaml\n";
      return kExitRefused;
    }
    if (robot < 0) {
      if (options.camera) {
        err << "--camera " << spec << ": a second camera for every robot (use ID=sensor.yaml)\n";
        return kExitRefused;
      }
      options.camera = *sensor;
    } else if (!options.cameras.emplace(robot, *sensor).second) {
      err << "--camera " << spec << ": robot " << robot << " has a camera already\n";
      return kExitRefused;
    }
  }
  options.progress = ProgressBar(command.progress, err);
  McapTransferSummary summary;
  std::string error;
  const auto start = std::chrono::steady_clock::now();
  if (!ImportMcap(command.file, command.out, options, &summary, &error)) {
    err << error << "\n";
    return kExitRefused;
  }
  out << TransferLine(command.out.string(), summary, SecondsSince(start));
  return kExitOk;
}

}  // namespace corral
