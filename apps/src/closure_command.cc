// `corral closure` and `corral demo`: closure verdicts of scene files, as
// JSON lines or a table, with figures.
#include <algorithm>
#include <cstdio>
#include <system_error>
#include <vector>

#include "corral/apps/commands.h"
#include "corral/control/oracle.h"
#include "corral/viz/closure_plot.h"
#include "corral/viz/output_path.h"
#include "json_writer.h"

namespace corral {
namespace {

std::string Format(const char* format, double value) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), format, value);
  return buf;
}

const char* YesNo(bool b) { return b ? "yes" : "no"; }

void PrintTable(const Scene& scene, const SceneClosure& c, PolygonMethod method,
                std::ostream& out) {
  out << scene.name << ": " << (c.team.caged ? "caged" : "NOT caged") << " (decentralized, "
      << ToString(method) << " method";
  if (scene.rotation) {
    out << ", theta in [" << Format("%.4g", c.interval.theta_min) << ", "
        << Format("%.4g", c.interval.theta_max) << "] rad";
  }
  out << "); oracle: " << (c.exact ? "caged" : "not caged") << " at theta";
  if (scene.rotation)
    out << ", " << (c.exact_interval ? "caged" : "not caged") << " over the interval";
  out << "\n";
  if (c.team.all_satisfied && !c.team.encloses) {
    out << "  every pair constraint holds, but the ring of robots does not enclose the object\n";
  }
  char line[160];
  std::snprintf(line, sizeof(line), "  %6s %6s %6s  %-9s %11s\n", "robot", "left", "right",
                "satisfied", "margin [m]");
  out << line;
  for (const TeamRobotVerdict& r : c.team.robots) {
    std::snprintf(line, sizeof(line), "  %6d %6d %6d  %-9s %11.6f\n", scene.robots[r.index].id,
                  scene.robots[r.left].id, scene.robots[r.right].id, YesNo(r.closure.satisfied()),
                  r.closure.margin());
    out << line;
  }
}

// OUT, or OUT-<k>.<ext> when the file holds several documents.
std::filesystem::path PlotPath(const std::filesystem::path& plot, int document, bool several) {
  if (!several) return plot;
  std::string name = plot.stem().string();
  name += '-';
  name += std::to_string(document);
  name += plot.extension().string();
  return std::filesystem::path(plot).replace_filename(name);
}

bool Plot(const Scene& scene, const SceneClosure& closure, PolygonMethod method, int robot,
          const std::filesystem::path& path, std::ostream& err) {
  PlotOptions options;
  options.focus_robot = robot;
  options.closure.method = method;
  const OracleRegions regions =
      OracleRegionsAt(ObjectModel(scene.object), scene.object_pose, scene.robots);
  std::string error;
  if (!PlotClosure(scene, closure, regions, options, path, &error)) {
    err << "error: " << error << "\n";
    return false;
  }
  return true;
}

// The document's scene, its warnings on err; nothing (the error on err)
// when the document was refused.
const Scene* AcceptedScene(const SceneDocument& doc, std::ostream& err) {
  for (const SceneError& w : doc.warnings) err << "warning: " << w.Message() << "\n";
  if (doc.error) {
    err << "error: " << doc.error->Message() << "\n";
    return nullptr;
  }
  return &*doc.scene;
}

}  // namespace

std::string ClosureJson(const Scene& scene, const SceneClosure& closure) {
  JsonWriter json;
  json.BeginObject()
      .Key("name")
      .String(scene.name)
      .Key("caged")
      .Bool(closure.team.caged)
      .Key("exact")
      .Bool(closure.exact)
      .Key("exact_interval")
      .Bool(closure.exact_interval)
      .Key("robots")
      .BeginArray();
  for (const TeamRobotVerdict& r : closure.team.robots) {
    json.BeginObject()
        .Key("id")
        .Int(scene.robots[r.index].id)
        .Key("left")
        .Int(scene.robots[r.left].id)
        .Key("right")
        .Int(scene.robots[r.right].id)
        .Key("satisfied")
        .Bool(r.closure.satisfied())
        .Key("margin")
        .Number(r.closure.margin())
        .EndObject();
  }
  json.EndArray().EndObject();
  return json.str();
}

int RunClosure(const ClosureCommand& command, std::ostream& out, std::ostream& err) {
  if (!CheckOutputPath(command.plot, "--plot", {".png", ".svg"}, err)) return kExitRefused;
  ClosureOptions options;
  options.method = command.method;
  const std::vector<SceneDocument> docs = LoadScenes(command.file);
  const bool several = docs.size() > 1;
  bool refused = false, failed = false;
  for (const SceneDocument& doc : docs) {
    const Scene* accepted = AcceptedScene(doc, err);
    if (!accepted) {
      refused = true;
      continue;
    }
    const Scene& scene = *accepted;
    const SceneClosure closure = EvaluateClosure(scene, options);
    if (command.json) {
      out << ClosureJson(scene, closure) << "\n";
    } else {
      PrintTable(scene, closure, command.method, out);
    }
    if (command.plot) {
      const auto path = PlotPath(*command.plot, doc.document, several);
      if (Plot(scene, closure, command.method, command.plot_robot, path, err)) {
        (command.json ? err : out) << "plot: " << path.string() << "\n";
      } else {
        failed = true;
      }
    }
    out.flush();
  }
  return refused ? kExitRefused : failed ? kExitFailure : kExitOk;
}

int RunDemo(const DemoCommand& command, std::ostream& out, std::ostream& err) {
  namespace fs = std::filesystem;
  fs::path examples = command.examples;
  if (examples.empty()) {
    examples = fs::path(CORRAL_SOURCE_DIR) / "examples";
    if (!fs::is_directory(examples)) examples = "examples";
  }
  std::error_code ec;
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(examples, ec)) {
    if (entry.path().extension() == ".yaml") files.push_back(entry.path());
  }
  if (ec || files.empty()) {
    err << "error: " << examples.string() << ": no example scenes (*.yaml)"
        << (ec ? ": " + ec.message() : "") << "; pass --examples DIR\n";
    return kExitFailure;
  }
  std::sort(files.begin(), files.end());
  if (!MakeOutputFolder(command.out_dir, "--out", err)) return kExitRefused;
  ClosureOptions options;
  options.method = command.method;
  bool refused = false, failed = false;
  int scenes = 0, caged = 0, mismatches = 0;
  char line[256];
  std::snprintf(line, sizeof(line), "%-24s %-9s %-9s %-14s %-8s %s\n", "scene", "caged", "exact",
                "exact_interval", "expected", "plot");
  out << line;
  for (size_t k = 0; k < files.size(); ++k) {
    err << "[" << k + 1 << "/" << files.size() << "] " << files[k].string() << "\n";
    const std::vector<SceneDocument> docs = LoadScenes(files[k]);
    for (const SceneDocument& doc : docs) {
      const Scene* accepted = AcceptedScene(doc, err);
      if (!accepted) {
        refused = true;
        continue;
      }
      const Scene& scene = *accepted;
      const SceneClosure closure = EvaluateClosure(scene, options);
      ++scenes;
      caged += closure.team.caged ? 1 : 0;
      std::string why;
      const bool as_expected = closure.MeetsExpectation(scene.expect, &why);
      if (!as_expected) {
        ++mismatches;
        err << "error: " << files[k].string() << ": document " << doc.document << ": " << why
            << "\n";
      }
      const fs::path plot =
          PlotPath(command.out_dir / files[k].filename().replace_extension(".png"), doc.document,
                   docs.size() > 1);
      const bool plotted = Plot(scene, closure, command.method, -1, plot, err);
      failed = failed || !plotted;
      std::snprintf(line, sizeof(line), "%-24s %-9s %-9s %-14s %-8s %s\n", scene.name.c_str(),
                    YesNo(closure.team.caged), YesNo(closure.exact), YesNo(closure.exact_interval),
                    as_expected ? "ok" : "MISMATCH",
                    plotted ? plot.string().c_str() : "(not written)");
      out << line;
      out.flush();
    }
  }
  out << scenes << " scenes from " << files.size() << " files in " << examples.string() << ": "
      << caged << " caged by the decentralized test; "
      << (mismatches == 0 ? "every verdict as expected"
                          : std::to_string(mismatches) + " not as expected")
      << "; plots in " << command.out_dir.string() << "\n";
  if (refused) return kExitRefused;
  return failed || mismatches > 0 ? kExitFailure : kExitOk;
}

}  // namespace corral
