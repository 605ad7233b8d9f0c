// The subcommands of the `corral` tool as functions that tests can call:
// each takes its parsed options and the streams to write to, and returns the
// process exit status.
#pragma once

#include <filesystem>
#include <optional>
#include <ostream>
#include <string>

#include "corral/control/closure.h"
#include "corral/scene/scene.h"
#include "corral/scene/scene_closure.h"

namespace corral {

// Exit statuses shared by every subcommand.
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;  // a result could not be produced or was wrong
inline constexpr int kExitRefused = 2;  // an input (a scene document) was refused

struct ClosureCommand {
  std::filesystem::path file;
  bool json = false;  // one JSON line per document instead of a table
  // A figure per answered document, .png or .svg; with several documents in
  // the file, OUT-<k>.<ext> for document k.
  std::optional<std::filesystem::path> plot;
  int plot_robot = -1;  // the robot whose I_i / J_i the figure shows (id); -1 the most at risk
  PolygonMethod method = PolygonMethod::kExact;
};

// `corral closure`: the decentralized test and the oracle on every document.
// kExitRefused when any document was refused (the others are still answered),
// kExitFailure when a figure could not be written.
int RunClosure(const ClosureCommand& command, std::ostream& out, std::ostream& err);

struct DemoCommand {
  // Scene files (*.yaml); empty: the source tree's examples/, else ./examples.
  std::filesystem::path examples;
  std::filesystem::path out_dir = "corral-demo";  // one PNG per scene
  PolygonMethod method = PolygonMethod::kExact;
};

// `corral demo`: the closure test on every example scene, with a figure each;
// checks every verdict the scenes' `expect:` names (kExitFailure on a
// mismatch).
int RunDemo(const DemoCommand& command, std::ostream& out, std::ostream& err);

// The JSON line of DESIGN.md §5 for one answered scene (no newline):
// {"name", "caged", "exact", "exact_interval", "robots": [{"id", "left",
// "right", "satisfied", "margin"}]}, robots in counter-clockwise order,
// margins in metres.
std::string ClosureJson(const Scene& scene, const SceneClosure& closure);

// The `corral` command line (CLI11): parses argv and runs the subcommand.
int RunMain(int argc, const char* const* argv, std::ostream& out, std::ostream& err);

}  // namespace corral
