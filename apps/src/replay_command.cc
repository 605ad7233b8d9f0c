// `corral replay`: the main job on a recorded dataset.
#include <unistd.h>

#include <cstdio>

#include "corral/apps/commands.h"
#include "corral/base/statistics.h"
#include "corral/datasets/dataset.h"
#include "corral/datasets/mcap.h"
#include "corral/pipeline/replay.h"
#include "corral/viz/output_path.h"
#include "json_writer.h"
#include "replay_pictures.h"
#include "tag_flags.h"

namespace corral {
namespace {

void PercentilesJson(JsonWriter& j, const char* key, const Percentiles& p) {
  j.Key(key).BeginObject().Key("median").Number(p.median).Key("p95").Number(p.p95).EndObject();
}

std::string ScoreJson(const ReplayScore& s, const ReplayReport* summary_of) {
  JsonWriter j;
  j.BeginObject();
  if (summary_of) j.Key("summary").BeginObject();
  if (!summary_of) j.Key("robot").Int(s.robot);
  j.Key("frames").Int(s.frames);
  PercentilesJson(j, "position_err_cm", s.position_err_cm);
  PercentilesJson(j, "orientation_err_deg", s.orientation_err_deg);
  j.Key("bound_coverage").Number(s.bound_coverage);
  j.Key("closure_agreement").Number(s.closure_agreement);
  j.Key("false_caged").Int(s.false_caged);
  j.Key("fps").Number(s.fps);
  PercentilesJson(j, "object_position_err_cm", s.object_position_err_cm);
  PercentilesJson(j, "object_orientation_err_deg", s.object_orientation_err_deg);
  j.Key("object_frames").Int(s.object_frames).Key("object_nees").Number(s.object_nees);
  j.Key("caged_frames").Int(s.caged_frames);
  if (summary_of) {
    j.Key("robots").Int(static_cast<long long>(summary_of->robots.size()));
    j.Key("duration_s").Number(summary_of->duration_s);
    j.Key("realtime_factor").Number(summary_of->realtime_factor);
    j.Key("setup_s").Number(summary_of->setup_s);
    j.Key("cpu_realtime_factor").Number(summary_of->cpu_realtime_factor);
    j.Key("decode_cpu_s").Number(summary_of->decode_cpu_s);
    j.Key("stage_cpu_s").BeginObject();
    j.Key("read").Number(summary_of->read_cpu_s);
    j.Key("perception").Number(summary_of->perception_cpu_s);
    j.Key("estimation").Number(summary_of->estimation_cpu_s);
    j.EndObject();
    j.Key("whole_tag_searches").Int(summary_of->whole_tag_searches);
    j.Key("warnings").BeginArray();
    for (const std::string& w : summary_of->warnings) j.String(w);
    j.EndArray();
    j.EndObject();
  }
  j.EndObject();
  return j.str();
}

std::string ScoreLine(const ReplayScore& s) {
  char line[400];
  std::snprintf(line, sizeof(line),
                "%-8s %6d  %7.2f %7.2f  %6.2f %6.2f  %7.2f %6.2f  %8.3f  %8.3f  %6d  %7.1f",
                s.robot < 0 ? "all" : ("robot " + std::to_string(s.robot)).c_str(), s.frames,
                s.position_err_cm.median, s.position_err_cm.p95, s.orientation_err_deg.median,
                s.orientation_err_deg.p95, s.object_position_err_cm.median,
                s.object_orientation_err_deg.median, s.bound_coverage, s.closure_agreement,
                s.false_caged, s.fps);
  return line;
}

// A folder removed with everything in it when the owner goes.
class TemporaryFolder {
 public:
  explicit TemporaryFolder(std::filesystem::path path) : path_(std::move(path)) {}
  ~TemporaryFolder() {
    std::error_code ignored;
    std::filesystem::remove_all(path_, ignored);
  }
  TemporaryFolder(const TemporaryFolder&) = delete;
  TemporaryFolder& operator=(const TemporaryFolder&) = delete;
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

}  // namespace

int RunReplay(const ReplayCommand& command, std::ostream& out, std::ostream& err) {
  if (!CheckOutputPath(command.plot, "--plot", {".png"}, err)) return kExitRefused;
  if (!CheckVideoPath(command.video, "--video", err)) return kExitRefused;
  std::filesystem::path dir = command.dataset;
  if (dir.empty()) {
    dir = std::filesystem::path(CORRAL_SOURCE_DIR) / "datasets" / "sample";
    if (!std::filesystem::is_directory(dir)) dir = "datasets/sample";
  }
  // An MCAP file (a `corral dataset export`, whose attachments carry the
  // team file and sensors) is imported into a temporary dataset first.
  std::optional<TemporaryFolder> imported;
  if (dir.extension() == ".mcap" && !std::filesystem::is_directory(dir)) {
    imported.emplace(std::filesystem::temp_directory_path() /
                     ("corral-replay-" + std::to_string(::getpid())));
    std::filesystem::remove_all(imported->path());
    McapTransferSummary summary;
    std::string error;
    if (!ImportMcap(dir, imported->path(), McapImportOptions{}, &summary, &error)) {
      err << error << "\n";
      err << dir.string()
          << ": not replayed; a recording without Corral's attachments needs `corral dataset "
             "import FILE --out DIR --team ... --camera ...` first\n";
      return kExitRefused;
    }
    err << dir.string() << ": " << summary.frames << " frames imported\n";
    dir = imported->path();
  }
  std::vector<DatasetProblem> problems;
  const std::optional<Dataset> dataset = Dataset::Open(dir, &problems);
  if (!dataset) {
    for (const DatasetProblem& p : problems) err << p.Message() << "\n";
    err << dir.string() << ": cannot be opened; `corral dataset check` lists every problem\n";
    return kExitRefused;
  }
  std::vector<TeamDocument> teams = LoadTeams(dir / "team.yaml");
  if (teams.empty() || !teams[0].team) {
    err << (teams.empty() ? (dir / "team.yaml").string() + ": no team document"
                          : teams[0].error->Message())
        << "\n";
    return kExitRefused;
  }
  for (const SceneError& w : teams[0].warnings) err << "warning: " << w.Message() << "\n";
  const Team& team = *teams[0].team;
  // A live recording has no ground truth: the estimates, verdicts and speed
  // are still reported, the errors and agreement are not (null).
  if (dataset->GroundTruth().empty()) {
    err << dir.string() << ": no groundtruth.csv; errors and closure agreement are not scored\n";
  }
  ReplayOptions options;
  if (command.robot >= 0) options.robots = {command.robot};
  options.share_delay = command.share_delay;
  options.estimator.skip_search_when_warm_agrees = command.warm_seed;
  ApplyTagFlags(command.tags, &options.eyes.tags);
  options.eyes.expect_tags = command.expect_tags;
  options.frames.prefetch = command.prefetch;
  options.keep_steps = command.plot || command.video;
  const bool bar = command.progress || ::isatty(STDERR_FILENO);
  const auto progress = [&](size_t done, size_t total) {
    if (!bar) return;
    const int width = 30, filled = static_cast<int>(width * done / std::max<size_t>(total, 1));
    err << "\r[" << std::string(filled, '#') << std::string(width - filled, ' ') << "] " << done
        << "/" << total << " frames" << (done == total ? "\n" : "") << std::flush;
  };
  std::string error;
  const std::optional<ReplayReport> report = Replay(*dataset, team, options, progress, &error);
  if (!report) {
    err << error << "\n";
    return kExitRefused;
  }
  for (const std::string& w : report->warnings) err << "warning: " << w << "\n";
  if (command.json) {
    for (const ReplayScore& s : report->robots) out << ScoreJson(s, nullptr) << "\n";
    out << ScoreJson(report->summary, &*report) << "\n";
  } else {
    out << dir.string() << ": " << report->robots.size() << " robot(s), " << report->duration_s
        << " s recorded, replayed " << report->realtime_factor << "x faster than real time (after "
        << report->setup_s << " s of setup)\n";
    out << "            frames  pos_cm  (p95)  ori_deg (p95)  obj_cm obj_deg  coverage  "
           "agreement  false   fps\n";
    for (const ReplayScore& s : report->robots) out << ScoreLine(s) << "\n";
    out << ScoreLine(report->summary) << "\n";
  }
  if (command.plot && !PlotReplay(*report, options.bound_k, *command.plot, &error)) {
    err << error << "\n";
    return kExitFailure;
  }
  if (command.video && !WriteReplayVideo(*report, *dataset, team, *command.video, &error)) {
    err << error << "\n";
    return kExitFailure;
  }
  return kExitOk;
}

}  // namespace corral
