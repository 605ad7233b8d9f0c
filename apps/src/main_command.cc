// The `corral` command line: CLI11 subcommands dispatched to the RunX()
// functions.
#include <CLI/CLI.hpp>

#include <map>

#include "corral/apps/commands.h"

namespace corral {

int RunMain(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  CLI::App app{"Corral: decentralized multi-robot manipulation via caging (object closure).",
               "corral"};
  app.set_version_flag("--version", std::string("corral ") + CORRAL_VERSION);
  app.require_subcommand(1, 1);
  const std::map<std::string, PolygonMethod> methods = {{"exact", PolygonMethod::kExact},
                                                        {"virtual", PolygonMethod::kVirtualPoints}};
  std::string closure_method = "exact", demo_method = "exact";
  const std::string method_help =
      "Pair test for circular and polygonal robots: exact (C_OBJ overlap by Minkowski sums) or "
      "virtual (the paper's Prop. 3, point robots at the closest points; conservative)";

  ClosureCommand closure;
  CLI::App* closure_app = app.add_subcommand(
      "closure",
      "Test object closure for every scene (YAML document) of FILE: the decentralized test of "
      "each robot and the exact oracle. Exit status 2 when a document was refused.");
  closure_app->add_option("FILE", closure.file, "Scene file (YAML, one or more documents)")
      ->required();
  closure_app->add_flag("--json", closure.json,
                        "One JSON line per document: name, caged, exact, exact_interval, "
                        "robots[] (id, left, right, satisfied, margin [m])");
  closure_app->add_option("--plot", closure.plot,
                          "Write a figure OUT.png or OUT.svg (OUT-<k>.<ext> per document when "
                          "the file holds several)");
  closure_app->add_option("--plot-robot", closure.plot_robot,
                          "Robot id whose I_i / J_i the figure shows [default: the one closest "
                          "to losing closure]");
  closure_app->add_option("--method", closure_method, method_help)
      ->check(CLI::IsMember({"exact", "virtual"}))
      ->capture_default_str();

  DemoCommand demo;
  CLI::App* demo_app = app.add_subcommand(
      "demo", "Run the closure test on the shipped example scenes and draw a figure of each.");
  demo_app->add_option("--examples", demo.examples,
                       "Folder of scene files *.yaml [default: the source tree's examples/]");
  demo_app->add_option("--out", demo.out_dir, "Folder for the figures (PNG)")
      ->capture_default_str();
  demo_app->add_option("--method", demo_method, method_help)
      ->check(CLI::IsMember({"exact", "virtual"}))
      ->capture_default_str();

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e, out, err);
  }
  closure.method = methods.at(closure_method);
  demo.method = methods.at(demo_method);
  if (closure_app->parsed()) return RunClosure(closure, out, err);
  return RunDemo(demo, out, err);
}

}  // namespace corral
