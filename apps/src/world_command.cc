// `corral world`: the closed-loop simulator of `corral simulate`, its robots
// driven not by built-in controllers on simulated estimates but by robot
// nodes on a DDS network, each seeing only the camera it renders from the
// truth this process publishes.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <thread>

#include "corral/apps/commands.h"
#include "corral/net/lockstep.h"
#include "corral/net/loopback.h"
#include "corral/viz/output_path.h"
#include "corral/viz/trajectory_plot.h"
#include "scenario_file.h"
#include "security_option.h"

namespace corral {
namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

using Steady = std::chrono::steady_clock;

std::string List(const std::vector<int>& ids) {
  std::string s;
  for (int id : ids) s += (s.empty() ? "" : ", ") + std::to_string(id);
  return s;
}

// Gives robot i of `world` its answer: its command (robot -> world frame),
// mode and closure claim; a silent robot stands still and its last claims
// stand too, so that robots carrying on without it are judged on what they
// claim.
void Command(const std::vector<net::LockstepWorld::Answer>& answers, World* world) {
  const std::vector<Pose2> poses = world->RobotPoses();
  for (size_t i = 0; i < answers.size(); ++i) {
    const net::LockstepWorld::Answer& a = answers[i];
    world->Command(i, a.u ? Rotate(*a.u, poses[i].theta) : Vec2::Zero(), a.mode, a.closure);
  }
}

// The world's stamp at its time: a camera stamps to the microsecond (control
// steps accumulate rounding).
Nanoseconds WorldStamp(const World& world) {
  return Nanoseconds(std::llround(world.time() * 1e6) * 1000);
}

// The end of a run: the plot, a signal's interruption and the result.
void ReportWorld(const WorldCommand& command, const Scenario& scenario, const SimResult& result,
                 double time, std::ostream& out, std::ostream& err) {
  if (command.plot) {
    std::string error;
    if (PlotTrajectories(scenario, result, TrajectoryPlotOptions{}, *command.plot, &error)) {
      (command.json ? err : out) << "plot: " << command.plot->string() << "\n";
    } else {
      err << "error: " << error << "\n";
    }
  }
  if (g_stop) err << "interrupted by a signal at " << time << " s simulated\n";
  if (command.json) {
    // A run cut short says so, as node's "stopped" does: the same object
    // with "interrupted": true last.
    std::string json = SimulationJson(result);
    if (g_stop) json.insert(json.rfind('}'), ",\"interrupted\":true");
    out << json << "\n";
  } else {
    PrintSimulation(result, out);
  }
}

}  // namespace

int RunWorld(const WorldCommand& command, std::ostream& out, std::ostream& err) {
  if (!CheckOutputPath(command.plot, "--plot", {".png", ".svg"}, err)) return kExitRefused;
  std::optional<Scenario> scenario = LoadOneScenario(command.file, "world", err);
  if (!scenario) return kExitRefused;
  if (command.duration) scenario->duration = *command.duration;
  net::LockstepWorld::Options lockstep;
  for (const Robot& r : scenario->scene.robots) lockstep.team.push_back(r.id);
  lockstep.join_timeout =
      std::chrono::milliseconds(static_cast<int64_t>(1000 * command.join_timeout));
  lockstep.step_timeout =
      std::chrono::milliseconds(static_cast<int64_t>(1000 * command.step_timeout));
  std::string error;
  if (!lockstep.IsValid(&error)) {
    err << command.file.string() << ": " << error << "\n";
    return kExitRefused;
  }

  std::optional<net::Credentials> credentials;
  if (!LoadCredentials(command.security, net::kWorldIdentity, command.domain, &credentials, err)) {
    return kExitRefused;
  }
  std::optional<net::Domain> domain;
  std::optional<net::Participant> participant = net::JoinDomain(
      command.domain, command.loopback_tag, &domain, &error, credentials ? &*credentials : nullptr);
  std::optional<net::LockstepWorld> answers =
      participant ? net::LockstepWorld::Open(*participant, lockstep, err, &error) : std::nullopt;
  if (!answers) {
    err << "DDS: " << error << "\n";
    return kExitFailure;
  }

  SimOptions options;
  options.external_control = true;
  options.record = command.plot.has_value();
  World world(*scenario, command.seed, options);
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);

  const bool progress = command.progress || ::isatty(STDERR_FILENO);
  const auto started = Steady::now();
  int shown = 0;  // simulated seconds in the progress line
  while (!world.Done() && !g_stop) {
    const Nanoseconds stamp = WorldStamp(world);
    const net::LockstepWorld::StepResult step =
        answers->Step(stamp, world.ObjectPose(), world.RobotPoses(), [] { return g_stop.load(); });
    if (step.outcome == net::LockstepWorld::Outcome::kStopped) break;
    if (step.outcome == net::LockstepWorld::Outcome::kNotJoined) {
      err << command.file.string() << ": robot(s) " << List(step.unanswered)
          << " did not answer within " << command.join_timeout
          << " s; start one `corral node --camera sim` per robot on domain " << command.domain
          << "\n";
      answers->Finish(stamp, world.ObjectPose(), world.RobotPoses(), std::chrono::seconds(1));
      return kExitFailure;
    }
    Command(answers->answers(), &world);
    do {
      world.Step();
    } while (!world.Done() && !world.ControlDue());
    if (command.real_time) {
      std::this_thread::sleep_until(started + std::chrono::duration_cast<Steady::duration>(
                                                  std::chrono::duration<double>(world.time())));
    }
    if (progress && static_cast<int>(world.time()) > shown) {
      shown = static_cast<int>(world.time());
      err << "\r" << scenario->scene.name << ": " << shown << " of " << scenario->duration
          << " s simulated" << std::flush;
    }
  }
  if (progress) err << "\n";
  answers->Finish(WorldStamp(world), world.ObjectPose(), world.RobotPoses(),
                  std::chrono::seconds(2));
  const double wall = std::chrono::duration<double>(Steady::now() - started).count();
  SimResult result = world.Result();
  result.steps_per_s = wall > 0.0 ? result.steps / wall : 0.0;
  answers->Report(err);
  ReportWorld(command, *scenario, result, world.time(), out, err);
  return kExitOk;
}

}  // namespace corral
