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
#include <map>
#include <set>
#include <thread>

#include "corral/apps/commands.h"
#include "corral/net/liveness.h"
#include "corral/net/loopback.h"
#include "corral/net/status.h"
#include "corral/net/topics.h"
#include "corral/net/world_truth.h"
#include "corral/viz/output_path.h"
#include "corral/viz/trajectory_plot.h"
#include "security_option.h"

namespace corral {
namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

using Steady = std::chrono::steady_clock;

// What robot i answered for the current stamp.
struct Answer {
  std::optional<net::CommandView> command;
  bool status = false;
  std::optional<Mode> mode;  // nothing while the robot is Stopped
};

std::string List(const std::vector<int>& ids) {
  std::string s;
  for (int id : ids) s += (s.empty() ? "" : ", ") + std::to_string(id);
  return s;
}

}  // namespace

int RunWorld(const WorldCommand& command, std::ostream& out, std::ostream& err) {
  if (!CheckOutputPath(command.plot, "--plot", {".png", ".svg"}, err)) return kExitRefused;
  const std::vector<ScenarioDocument> docs = LoadScenarios(command.file);
  for (const ScenarioDocument& d : docs) {
    for (const SceneError& w : d.warnings) err << "warning: " << w.Message() << "\n";
    if (d.error) err << d.error->Message() << "\n";
  }
  if (docs.size() != 1 || !docs[0].scenario) {
    if (docs.size() > 1) err << command.file.string() << ": world takes one scenario document\n";
    return kExitRefused;
  }
  Scenario scenario = *docs[0].scenario;
  if (command.duration) scenario.duration = *command.duration;
  std::vector<int> ids;
  for (const Robot& r : scenario.scene.robots) ids.push_back(r.id);

  using namespace corral::net;
  std::string error;
  std::optional<Credentials> credentials;
  if (!LoadCredentials(command.security, kWorldIdentity, command.domain, &credentials, err)) {
    return kExitRefused;
  }
  std::optional<Domain> domain;
  auto participant = JoinDomain(command.domain, command.loopback_tag, &domain, &error,
                                credentials ? &*credentials : nullptr);
  auto truth_topic =
      participant ? Topic<corral_WorldTruth>::Create(*participant, &error) : std::nullopt;
  auto truth_writer = truth_topic
                          ? Writer<corral_WorldTruth>::Create(*participant, *truth_topic, &error)
                          : std::nullopt;
  auto command_topic =
      truth_writer ? Topic<corral_VelocityCommand>::Create(*participant, &error) : std::nullopt;
  auto command_reader =
      command_topic ? Reader<corral_VelocityCommand>::Create(*participant, *command_topic, &error)
                    : std::nullopt;
  auto status_topic =
      command_reader ? Topic<corral_RobotStatus>::Create(*participant, &error) : std::nullopt;
  auto status_reader = status_topic
                           ? Reader<corral_RobotStatus>::Create(*participant, *status_topic, &error)
                           : std::nullopt;
  auto waitset = status_reader ? WaitSet::Create(*participant, &error) : std::nullopt;
  if (!waitset || !waitset->Attach(command_reader->condition(), 1, &error) ||
      !waitset->Attach(status_reader->condition(), 2, &error)) {
    err << "DDS: " << error << "\n";
    return kExitFailure;
  }

  SimOptions options;
  options.external_control = true;
  options.record = command.plot.has_value();
  World world(scenario, command.seed, options);
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);

  TruthMessage truth;
  uint32_t seq = 0;
  auto publish = [&](Nanoseconds stamp, bool done) {
    std::vector<std::pair<int, Pose2>> robots;
    const std::vector<Pose2> poses = world.RobotPoses();
    for (size_t i = 0; i < ids.size(); ++i) robots.emplace_back(ids[i], poses[i]);
    truth.Assign(stamp, seq++, world.ObjectPose(), robots, done);
    if (!truth_writer->Write(truth.sample(), &error)) err << "publishing: " << error << "\n";
  };

  RobotLiveness liveness;
  std::set<int> lost;             // robots whose node is gone: not waited for
  std::map<int, int> missed;      // control steps a robot did not answer in time
  std::map<int, int> refused;     // malformed commands and statuses
  std::map<int, Answer> answers;  // for `stamp`
  std::map<int, Mode> last_mode;  // each robot's last reported (Stopped: Enclose)
  Nanoseconds stamp{0};
  auto take = [&] {
    command_reader->Take([&](const corral_VelocityCommand& s, const dds_sample_info_t& info) {
      liveness.Observe(s.robot_id, info);
      if (!info.valid_data) return;
      std::string why;
      const std::optional<CommandView> c = ReadCommand(s, ids, &why);
      if (!c) {
        ++refused[static_cast<int>(s.robot_id)];
      } else if (c->stamp == stamp) {
        answers[c->robot].command = c;
      }
    });
    status_reader->Take([&](const corral_RobotStatus& s, const dds_sample_info_t& info) {
      if (!info.valid_data) return;
      std::string why;
      const std::optional<StatusView> v = ReadStatus(s, ids, &why);
      if (!v) {
        ++refused[static_cast<int>(s.robot_id)];
      } else if (v->stamp == stamp) {
        answers[v->robot].status = true;
        answers[v->robot].mode = v->controller_mode;
      }
    });
    for (uint32_t id : liveness.Poll(command_reader->get())) lost.insert(static_cast<int>(id));
  };
  auto answered = [&](int id) {
    const auto a = answers.find(id);
    return a != answers.end() && a->second.command && a->second.status;
  };

  const bool progress = command.progress || ::isatty(STDERR_FILENO);
  const auto started = Steady::now();
  bool joined = false;
  int shown = 0;  // simulated seconds in the progress line
  while (!world.Done() && !g_stop) {
    // A camera stamps to the microsecond (control steps accumulate rounding).
    stamp = Nanoseconds(std::llround(world.time() * 1e6) * 1000);
    answers.clear();
    publish(stamp, false);
    const auto step_start = Steady::now();
    const auto deadline =
        step_start + std::chrono::milliseconds(static_cast<int64_t>(
                         1000 * (joined ? command.step_timeout : command.join_timeout)));
    auto resent = step_start;
    std::vector<int> waiting;
    for (;;) {
      take();
      waiting.clear();
      for (int id : ids) {
        if (answered(id)) lost.erase(id);  // a restarted node is back
        if (!answered(id) && (!joined || !lost.count(id))) waiting.push_back(id);
      }
      if (waiting.empty() || g_stop || Steady::now() > deadline) break;
      // A node that joined after the write missed it (the truth is not kept
      // for late joiners): say it again now and then.
      if (Steady::now() - resent > std::chrono::milliseconds(200)) {
        publish(stamp, false);
        resent = Steady::now();
      }
      waitset->Wait(std::chrono::milliseconds(5));
    }
    if (g_stop) break;
    if (!joined && !waiting.empty()) {
      err << command.file.string() << ": robot(s) " << List(waiting) << " did not answer within "
          << command.join_timeout << " s; start one `corral node --camera sim` per robot on domain "
          << command.domain << "\n";
      publish(stamp, true);
      truth_writer->WaitForAcks(std::chrono::seconds(1));
      return kExitFailure;
    }
    joined = true;
    const std::vector<Pose2> poses = world.RobotPoses();
    for (size_t i = 0; i < ids.size(); ++i) {
      const auto a = answers.find(ids[i]);
      if (!answered(ids[i])) {
        // A silent robot stands still; its last claim stands too, so that
        // robots carrying on without it are judged on what they claim.
        ++missed[ids[i]];
        world.Command(i, Vec2::Zero(), last_mode[ids[i]]);
        continue;
      }
      const Vec2 u = Rotate(a->second.command->u, poses[i].theta);  // robot -> world frame
      last_mode[ids[i]] = a->second.mode.value_or(Mode::kEnclose);
      world.Command(i, u, last_mode[ids[i]]);
    }
    do {
      world.Step();
    } while (!world.Done() && !world.ControlDue());
    if (command.real_time) {
      std::this_thread::sleep_until(started + std::chrono::duration_cast<Steady::duration>(
                                                  std::chrono::duration<double>(world.time())));
    }
    if (progress && static_cast<int>(world.time()) > shown) {
      shown = static_cast<int>(world.time());
      err << "\r" << scenario.scene.name << ": " << shown << " of " << scenario.duration
          << " s simulated" << std::flush;
    }
  }
  if (progress) err << "\n";
  publish(Nanoseconds(std::llround(world.time() * 1e6) * 1000), true);
  truth_writer->WaitForAcks(std::chrono::seconds(2));
  const double wall = std::chrono::duration<double>(Steady::now() - started).count();
  SimResult result = world.Result();
  result.steps_per_s = wall > 0.0 ? result.steps / wall : 0.0;
  for (int id : ids) {
    if (missed[id] || refused[id]) {
      err << "robot " << id << ": " << missed[id] << " control step(s) without its command, "
          << refused[id] << " malformed sample(s) refused\n";
    }
  }
  if (command.plot) {
    if (PlotTrajectories(scenario, result, TrajectoryPlotOptions{}, *command.plot, &error)) {
      (command.json ? err : out) << "plot: " << command.plot->string() << "\n";
    } else {
      err << "error: " << error << "\n";
    }
  }
  if (g_stop) err << "interrupted by a signal at " << world.time() << " s simulated\n";
  if (command.json) {
    // A run cut short says so, as node's "stopped" does: the same object
    // with "interrupted": true last.
    std::string json = SimulationJson(result);
    if (g_stop) json.insert(json.rfind('}'), ",\"interrupted\":true");
    out << json << "\n";
  } else {
    PrintSimulation(result, out);
  }
  return kExitOk;
}

}  // namespace corral
