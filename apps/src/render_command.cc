// `corral render`: a closed-loop simulation rendered through every robot's
// omnidirectional camera into a recorded dataset with exact annotations.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <map>

#include "corral/apps/commands.h"
#include "corral/datasets/dataset.h"
#include "corral/pipeline/sim_camera.h"
#include "corral/scene/scenario.h"
#include "corral/sim/renderer.h"
#include "corral/sim/world.h"

namespace corral {
namespace {

namespace fs = std::filesystem;

std::string Number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.6f", v);
  return buf;
}

}  // namespace

int RunRender(const RenderCommand& command, std::ostream& out, std::ostream& err) {
  const auto docs = LoadScenarios(command.file);
  for (const auto& d : docs) {
    for (const SceneError& w : d.warnings) err << "warning: " << w.Message() << "\n";
    if (d.error) err << d.error->Message() << "\n";
  }
  if (docs.size() != 1 || !docs[0].scenario) {
    if (docs.size() > 1) err << command.file.string() << ": render takes one scenario document\n";
    return kExitRefused;
  }
  Scenario scenario = *docs[0].scenario;
  const Team team = *LoadTeams(command.file)[0].team;  // the scenario parsed, so does the team
  if (!TaggedPolygon(team)) {
    err << command.file.string()
        << ": object: render needs an object with a body (a polygon or a circle)\n";
    return kExitRefused;
  }
  if (command.duration) scenario.duration = *command.duration;
  const Camera camera = DownLookingOmniCamera(command.width, command.height);
  RenderOptions options;
  options.supersampling = command.supersampling;
  options.noise_sigma = command.noise_sigma;
  options.blur_sigma = command.blur_sigma;
  options.vignetting = command.vignetting;
  options.exposure = command.exposure;
  options.tag_family = team.object.tags.family;
  RenderFloor floor;
  floor.jitter = command.floor_jitter;
  floor.cell = command.floor_cell;
  std::string error;
  if (!options.IsValid(&error)) {
    err << "render options: " << error << "\n";
    return kExitRefused;
  }
  auto writer = DatasetWriter::Create(command.out, TeamYaml(team), &error);
  if (!writer) {
    err << error << "\n";
    return kExitFailure;
  }
  SimOptions sim;
  sim.record = true;
  sim.oracle = false;  // ground truth is what the dataset records
  const SimResult run = Simulate(scenario, command.seed, sim);
  const Renderer renderer(MakeRenderCamera(camera), options);
  for (const RobotLook& look : team.robots) {
    if (!writer->AddRobot(look.id, DownLookingSensor(camera, look, command.fps), &error)) {
      err << error << "\n";
      return kExitFailure;
    }
  }
  // One rendered instant per 1 / fps, at the recorded control step nearest it.
  std::vector<size_t> picks;
  for (int k = 0;; ++k) {
    const double t = k / command.fps;
    if (run.frames.empty() || t > run.frames.back().t + 1e-9) break;
    size_t best = 0;
    for (size_t i = 0; i < run.frames.size(); ++i) {
      if (std::abs(run.frames[i].t - t) < std::abs(run.frames[best].t - t)) best = i;
    }
    if (picks.empty() || best != picks.back()) picks.push_back(best);
  }
  std::string annotations = "#timestamp [ns],robot,kind,target,corner,u,v\n";
  const bool tty = ::isatty(STDERR_FILENO);
  for (size_t k = 0; k < picks.size(); ++k) {
    const Frame& f = run.frames[picks[k]];
    // Control steps accumulate float rounding (4.0999999999 s); a camera
    // stamps to the microsecond.
    const Nanoseconds stamp(std::llround(f.t * 1e6) * 1000);
    std::map<int, Pose2> robots;
    for (size_t i = 0; i < team.robots.size(); ++i) robots[team.robots[i].id] = f.robots[i];
    const RenderWorld world = TeamRenderWorld(team, floor, f.object, robots);
    if (!renderer.WorldValid(world, &error)) {
      err << command.file.string() << ": cannot be rendered: " << error << "\n";
      return kExitRefused;
    }
    writer->AddGroundTruth({stamp, "object", f.object});
    for (size_t i = 0; i < scenario.scene.robots.size(); ++i) {
      const int id = scenario.scene.robots[i].id;
      writer->AddGroundTruth({stamp, "robot" + std::to_string(id), f.robots[i]});
      const RenderedFrame view =
          renderer.RenderRobotView(world, id, command.seed * 1000003 + k * 101 + i);
      if (!writer->AddFrame(id, stamp, view.image, &error)) {
        err << error << "\n";
        return kExitFailure;
      }
      const std::string head = std::to_string(stamp.count()) + "," + std::to_string(id) + ",";
      for (const TagCornerAnnotation& a : view.tag_corners) {
        annotations += head + "tag," + std::to_string(a.corner.tag_id) + "," +
                       std::to_string(a.corner.corner) + "," + Number(a.px.x()) + "," +
                       Number(a.px.y()) + "\n";
      }
      for (const CollarAnnotation& a : view.collars) {
        annotations += head + "collar," + std::to_string(a.robot_id) + ",-1," + Number(a.px.x()) +
                       "," + Number(a.px.y()) + "\n";
      }
    }
    if (tty || command.progress) {
      err << "\r[" << (k + 1) << "/" << picks.size() << "] t = " << Number(f.t) << " s"
          << (k + 1 == picks.size() ? "\n" : "") << std::flush;
    }
  }
  if (!writer->AddTextFile("annotations.csv", annotations, &error) || !writer->Finish(&error)) {
    err << error << "\n";
    return kExitFailure;
  }
  out << command.out.string() << ": " << picks.size() << " instants x "
      << scenario.scene.robots.size() << " robots, " << Number(run.time) << " s simulated\n";
  return kExitOk;
}

}  // namespace corral
