// `corral simulate`: closed-loop runs of scenario files, as JSON lines or a
// summary, with trajectory figures and videos.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <set>

#include "corral/apps/commands.h"
#include "corral/scene/team.h"
#include "corral/viz/output_path.h"
#include "corral/viz/trajectory_plot.h"
#include "json_writer.h"

namespace corral {
namespace {

// Seconds, or null when the event never happened (stored as a negative).
void Time(JsonWriter& json, double t) {
  json.Number(t >= 0.0 ? t : std::numeric_limits<double>::quiet_NaN());
}

void Robots(JsonWriter& json, const std::vector<RobotStats>& robots) {
  json.Key("robots").BeginArray();
  for (const RobotStats& r : robots) {
    json.BeginObject().Key("id").Int(r.id).Key("model").String(ToString(r.model)).Key("modes");
    json.BeginObject();
    for (Mode m : {Mode::kEnclose, Mode::kMaintainClosure, Mode::kGoToGoal}) {
      json.Key(ToString(m)).Number(r.mode_share[static_cast<int>(m)]);
    }
    json.EndObject().Key("switches").Int(r.switches);
    if (r.goal_seen >= 0.0) {
      json.Key("goal_seen").Number(r.goal_seen).Key("goal_shared").Number(r.goal_shared);
    }
    json.EndObject();
  }
  json.EndArray();
}

std::string Seconds(double t) {
  if (t < 0.0) return "-";
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.2f s", t);
  return buf;
}

}  // namespace

void PrintSimulation(const SimResult& r, std::ostream& out) {
  char margin[32];
  std::snprintf(margin, sizeof(margin), "%.4f m", r.min_margin);
  out << r.name << " (seed " << r.seed
      << "): " << (r.success ? "reached the goal" : "did NOT reach the goal") << " in "
      << Seconds(r.time_to_goal) << "; closure at " << Seconds(r.time_to_closure)
      << "; closure lost " << r.closure_lost_steps << " of " << r.steps << " steps"
      << (r.false_claim_steps > 0
              ? "; closure claimed falsely in " + std::to_string(r.false_claim_steps) + " steps"
              : "")
      << (r.escaped ? "; the object ESCAPED" : "") << "; min margin "
      << (std::isnan(r.min_margin) ? "-" : margin);
  for (size_t k = 0; k < r.risks.size(); ++k) out << (k ? ", " : "; RISKY: ") << r.risks[k];
  out << "\n";
  char line[160];
  std::snprintf(line, sizeof(line), "  %6s %-9s %8s %16s %9s %9s\n", "robot", "model", "Enclose",
                "MaintainClosure", "GoToGoal", "switches");
  out << line;
  for (const RobotStats& s : r.robots) {
    std::snprintf(line, sizeof(line), "  %6d %-9s %7.1f%% %15.1f%% %8.1f%% %9d\n", s.id,
                  ToString(s.model), 100 * s.mode_share[0], 100 * s.mode_share[1],
                  100 * s.mode_share[2], s.switches);
    out << line;
  }
}

namespace {

void PrintTrials(const TrialsSummary& s, std::ostream& out) {
  char line[256];
  std::snprintf(line, sizeof(line),
                "%s: %d/%d trials reached the goal (seeds %llu..%llu); time to goal mean %s, max "
                "%s; closure lost in %d trials (worst %lld steps); closure claimed falsely in %d "
                "trials (worst %lld steps); %d escapes; min margin %.4f m\n",
                s.name.c_str(), s.successes, s.trials,
                static_cast<unsigned long long>(s.first_seed),
                static_cast<unsigned long long>(s.first_seed + s.trials - 1),
                Seconds(s.time_to_goal_mean).c_str(), Seconds(s.time_to_goal_max).c_str(),
                s.closure_lost_trials, static_cast<long long>(s.closure_lost_steps_worst),
                s.false_claim_trials, static_cast<long long>(s.false_claim_steps_worst), s.escapes,
                s.min_margin);
  out << line;
}

// OUT, or OUT-<k>.<ext> when the file holds several documents.
std::filesystem::path PerDocument(const std::filesystem::path& path, int document, bool several) {
  if (!several) return path;
  return std::filesystem::path(path).replace_filename(
      path.stem().string() + "-" + std::to_string(document) + path.extension().string());
}

}  // namespace

std::string SimulationJson(const SimResult& r) {
  JsonWriter json;
  json.BeginObject().Key("name").String(r.name).Key("seed").Int(static_cast<long long>(r.seed));
  json.Key("success").Bool(r.success).Key("time_to_goal");
  Time(json, r.time_to_goal);
  json.Key("time").Number(r.time).Key("steps").Int(r.steps);
  json.Key("closure_lost_steps").Int(r.closure_lost_steps);
  json.Key("false_claim_steps").Int(r.false_claim_steps).Key("escaped").Bool(r.escaped);
  json.Key("closure_achieved").Bool(r.closure_achieved).Key("time_to_closure");
  Time(json, r.time_to_closure);
  json.Key("min_margin").Number(r.min_margin).Key("max_contact_depth").Number(r.max_contact_depth);
  json.Key("risky").Bool(!r.risks.empty()).Key("risks").BeginArray();
  for (const std::string& risk : r.risks) json.String(risk);
  json.EndArray();
  Robots(json, r.robots);
  json.Key("steps_per_s").Number(r.steps_per_s).EndObject();
  return json.str();
}

std::string TrialsJson(const TrialsSummary& s) {
  JsonWriter json;
  json.BeginObject().Key("name").String(s.name).Key("trials").Int(s.trials);
  json.Key("first_seed").Int(static_cast<long long>(s.first_seed));
  json.Key("successes").Int(s.successes).Key("success_rate").Number(s.success_rate);
  json.Key("time_to_goal").BeginObject().Key("mean");
  Time(json, s.time_to_goal_mean);
  json.Key("max");
  Time(json, s.time_to_goal_max);
  json.EndObject();
  json.Key("closure_lost_steps").BeginObject().Key("worst").Int(s.closure_lost_steps_worst);
  json.Key("trials").Int(s.closure_lost_trials).EndObject();
  json.Key("false_claim_steps").BeginObject().Key("worst").Int(s.false_claim_steps_worst);
  json.Key("trials").Int(s.false_claim_trials).EndObject();
  json.Key("escapes").Int(s.escapes).Key("min_margin").Number(s.min_margin);
  json.Key("max_contact_depth").Number(s.max_contact_depth);
  Robots(json, s.robots);
  json.Key("steps_per_s").Number(s.steps_per_s).EndObject();
  return json.str();
}

int RunSimulate(const SimulateCommand& command, std::ostream& out, std::ostream& err) {
  if (!CheckOutputPath(command.plot, "--plot", {".png", ".svg"}, err)) return kExitRefused;
  if (!CheckVideoPath(command.video, "--video", err)) return kExitRefused;
  if (command.trials < 1) {
    err << "error: --trials must be at least 1\n";
    return kExitRefused;
  }
  const bool progress = command.progress || ::isatty(STDERR_FILENO);
  const std::vector<ScenarioDocument> docs = LoadScenarios(command.file);
  // The sensing model gives every robot its identity; the live collar
  // detector cannot tell robots apart whose collars look alike.
  std::set<int> look_alike;
  for (const TeamDocument& team : LoadTeams(command.file)) {
    if (team.team && !LookAlikeCollars(*team.team).empty()) look_alike.insert(team.document);
  }
  const bool several = docs.size() > 1;
  bool refused = false, failed = false;
  for (const ScenarioDocument& doc : docs) {
    for (const SceneError& w : doc.warnings) err << "warning: " << w.Message() << "\n";
    if (doc.error) {
      err << "error: " << doc.error->Message() << "\n";
      refused = true;
      continue;
    }
    const Scenario& scenario = *doc.scenario;
    std::vector<SimResult> results;
    for (int k = 0; k < command.trials; ++k) {
      SimOptions options;
      options.record = k == 0 && (command.plot || command.video);
      const uint64_t seed = command.seed + static_cast<uint64_t>(k);
      std::function<void(double)> tick;
      if (progress && command.trials == 1) {
        tick = [&](double t) {
          err << "\r" << scenario.scene.name << ": "
              << static_cast<int>(100.0 * t / scenario.duration) << "%" << std::flush;
        };
      }
      results.push_back(Simulate(scenario, seed, options, tick));
      if (look_alike.count(doc.document)) results.back().risks.push_back("collars");
      if (progress) {
        const SimResult& r = results.back();
        err << (command.trials == 1 ? "\r" : "") << "[" << k + 1 << "/" << command.trials << "] "
            << scenario.scene.name << " seed " << seed << ": "
            << (r.success ? "goal at " + Seconds(r.time_to_goal) : std::string("no goal"))
            << ", closure lost " << r.closure_lost_steps << " steps"
            << (r.false_claim_steps > 0
                    ? ", claimed falsely " + std::to_string(r.false_claim_steps) + " steps"
                    : "")
            << (r.escaped ? ", escaped" : "") << "\n";
      }
    }
    const SimResult& first = results.front();
    std::string error;
    if (command.plot) {
      const auto path = PerDocument(*command.plot, doc.document, several);
      if (PlotTrajectories(scenario, first, TrajectoryPlotOptions{}, path, &error)) {
        (command.json ? err : out) << "plot: " << path.string() << "\n";
      } else {
        err << "error: " << error << "\n";
        failed = true;
      }
    }
    if (command.video) {
      const auto path = PerDocument(*command.video, doc.document, several);
      if (WriteVideo(scenario, first, VideoOptions{}, path, &error)) {
        (command.json ? err : out) << "video: " << path.string() << "\n";
      } else {
        err << "error: " << error << "\n";
        failed = true;
      }
    }
    if (command.trials == 1) {
      if (command.json) {
        out << SimulationJson(first) << "\n";
      } else {
        PrintSimulation(first, out);
      }
    } else {
      const TrialsSummary summary = Summarize(results, command.seed);
      if (command.json) {
        out << TrialsJson(summary) << "\n";
      } else {
        PrintTrials(summary, out);
      }
    }
    out.flush();
  }
  return refused ? kExitRefused : failed ? kExitFailure : kExitOk;
}

}  // namespace corral
