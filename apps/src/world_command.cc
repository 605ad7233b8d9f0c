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
#include "scenario_file.h"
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

// The world's DDS endpoints: its truth out, the robots' commands and
// statuses in, a wait set on both readers (tokens 1 and 2). Members are
// destroyed in the reverse of their creation.
struct WorldEndpoints {
  std::optional<net::Domain> domain;
  std::optional<net::Participant> participant;
  std::optional<net::Topic<corral_WorldTruth>> truth_topic;
  std::optional<net::Writer<corral_WorldTruth>> truth_writer;
  std::optional<net::Topic<corral_VelocityCommand>> command_topic;
  std::optional<net::Reader<corral_VelocityCommand>> command_reader;
  std::optional<net::Topic<corral_RobotStatus>> status_topic;
  std::optional<net::Reader<corral_RobotStatus>> status_reader;
  std::optional<net::WaitSet> waitset;
};

// Joins command.domain and creates the endpoints; false with *error.
bool OpenWorldEndpoints(const WorldCommand& command, const net::Credentials* credentials,
                        WorldEndpoints* e, std::string* error) {
  using namespace corral::net;
  e->participant = JoinDomain(command.domain, command.loopback_tag, &e->domain, error, credentials);
  if (e->participant) e->truth_topic = Topic<corral_WorldTruth>::Create(*e->participant, error);
  if (e->truth_topic) {
    e->truth_writer = Writer<corral_WorldTruth>::Create(*e->participant, *e->truth_topic, error);
  }
  if (e->truth_writer) {
    e->command_topic = Topic<corral_VelocityCommand>::Create(*e->participant, error);
  }
  if (e->command_topic) {
    e->command_reader =
        Reader<corral_VelocityCommand>::Create(*e->participant, *e->command_topic, error);
  }
  if (e->command_reader)
    e->status_topic = Topic<corral_RobotStatus>::Create(*e->participant, error);
  if (e->status_topic) {
    e->status_reader = Reader<corral_RobotStatus>::Create(*e->participant, *e->status_topic, error);
  }
  if (e->status_reader) e->waitset = WaitSet::Create(*e->participant, error);
  return e->waitset && e->waitset->Attach(e->command_reader->condition(), 1, error) &&
         e->waitset->Attach(e->status_reader->condition(), 2, error);
}

// The robots' answers to the truth of one stamp: each one's command and
// status for it, the robots whose node is gone, and per robot the control
// steps it missed, the malformed samples refused and its last mode.
class Answers {
 public:
  explicit Answers(std::vector<int> ids) : ids_(std::move(ids)) {}

  // Forgets the answers: the robots now answer `stamp`.
  void Start(Nanoseconds stamp) {
    stamp_ = stamp;
    answers_.clear();
  }

  // Takes the commands and statuses received, and the robots lost.
  void Take(const WorldEndpoints& e) {
    using namespace corral::net;
    e.command_reader->Take([&](const corral_VelocityCommand& s, const dds_sample_info_t& info) {
      liveness_.Observe(s.robot_id, info);
      if (!info.valid_data) return;
      std::string why;
      const std::optional<CommandView> c = ReadCommand(s, ids_, &why);
      if (!c) {
        ++refused_[static_cast<int>(s.robot_id)];
      } else if (c->stamp == stamp_) {
        answers_[c->robot].command = c;
      }
    });
    e.status_reader->Take([&](const corral_RobotStatus& s, const dds_sample_info_t& info) {
      if (!info.valid_data) return;
      std::string why;
      const std::optional<StatusView> v = ReadStatus(s, ids_, &why);
      if (!v) {
        ++refused_[static_cast<int>(s.robot_id)];
      } else if (v->stamp == stamp_) {
        answers_[v->robot].status = true;
        answers_[v->robot].mode = v->controller_mode;
      }
    });
    for (uint32_t id : liveness_.Poll(e.command_reader->get())) lost_.insert(static_cast<int>(id));
  }

  // The robots still to answer (once joined, the lost ones are not waited
  // for); a robot that answers is no longer lost.
  std::vector<int> Waiting(bool joined) {
    std::vector<int> waiting;
    for (int id : ids_) {
      if (Answered(id)) lost_.erase(id);  // a restarted node is back
      if (!Answered(id) && (!joined || !lost_.count(id))) waiting.push_back(id);
    }
    return waiting;
  }

  // Gives robot i of `world` its command (robot -> world frame) and mode;
  // a silent robot stands still and its last claim stands too, so that
  // robots carrying on without it are judged on what they claim.
  void Command(World* world) {
    const std::vector<Pose2> poses = world->RobotPoses();
    for (size_t i = 0; i < ids_.size(); ++i) {
      const int id = ids_[i];
      if (!Answered(id)) {
        ++missed_[id];
        world->Command(i, Vec2::Zero(), last_mode_[id]);
        continue;
      }
      const Answer& a = answers_.at(id);
      last_mode_[id] = a.mode.value_or(Mode::kEnclose);
      world->Command(i, Rotate(a.command->u, poses[i].theta), last_mode_[id]);
    }
  }

  // The robots that missed steps or sent malformed samples, one line each.
  void Report(std::ostream& err) {
    for (int id : ids_) {
      if (missed_[id] || refused_[id]) {
        err << "robot " << id << ": " << missed_[id] << " control step(s) without its command, "
            << refused_[id] << " malformed sample(s) refused\n";
      }
    }
  }

 private:
  bool Answered(int id) const {
    const auto a = answers_.find(id);
    return a != answers_.end() && a->second.command && a->second.status;
  }

  std::vector<int> ids_;
  Nanoseconds stamp_{0};
  net::RobotLiveness liveness_;
  std::set<int> lost_;
  std::map<int, int> missed_, refused_;
  std::map<int, Answer> answers_;
  std::map<int, Mode> last_mode_;  // Stopped: Enclose
};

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
  std::vector<int> ids;
  for (const Robot& r : scenario->scene.robots) ids.push_back(r.id);

  std::string error;
  std::optional<net::Credentials> credentials;
  if (!LoadCredentials(command.security, net::kWorldIdentity, command.domain, &credentials, err)) {
    return kExitRefused;
  }
  WorldEndpoints e;
  if (!OpenWorldEndpoints(command, credentials ? &*credentials : nullptr, &e, &error)) {
    err << "DDS: " << error << "\n";
    return kExitFailure;
  }

  SimOptions options;
  options.external_control = true;
  options.record = command.plot.has_value();
  World world(*scenario, command.seed, options);
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);

  net::TruthMessage truth;
  uint32_t seq = 0;
  auto publish = [&](Nanoseconds stamp, bool done) {
    std::vector<std::pair<int, Pose2>> robots;
    const std::vector<Pose2> poses = world.RobotPoses();
    for (size_t i = 0; i < ids.size(); ++i) robots.emplace_back(ids[i], poses[i]);
    truth.Assign(stamp, seq++, world.ObjectPose(), robots, done);
    if (!e.truth_writer->Write(truth.sample(), &error)) err << "publishing: " << error << "\n";
  };

  Answers answers(ids);
  const bool progress = command.progress || ::isatty(STDERR_FILENO);
  const auto started = Steady::now();
  bool joined = false;
  int shown = 0;  // simulated seconds in the progress line
  while (!world.Done() && !g_stop) {
    const Nanoseconds stamp = WorldStamp(world);
    answers.Start(stamp);
    publish(stamp, false);
    const auto step_start = Steady::now();
    const auto deadline =
        step_start + std::chrono::milliseconds(static_cast<int64_t>(
                         1000 * (joined ? command.step_timeout : command.join_timeout)));
    auto resent = step_start;
    std::vector<int> waiting;
    for (;;) {
      answers.Take(e);
      waiting = answers.Waiting(joined);
      if (waiting.empty() || g_stop || Steady::now() > deadline) break;
      // A node that joined after the write missed it (the truth is not kept
      // for late joiners): say it again now and then.
      if (Steady::now() - resent > std::chrono::milliseconds(200)) {
        publish(stamp, false);
        resent = Steady::now();
      }
      e.waitset->Wait(std::chrono::milliseconds(5));
    }
    if (g_stop) break;
    if (!joined && !waiting.empty()) {
      err << command.file.string() << ": robot(s) " << List(waiting) << " did not answer within "
          << command.join_timeout << " s; start one `corral node --camera sim` per robot on domain "
          << command.domain << "\n";
      publish(stamp, true);
      e.truth_writer->WaitForAcks(std::chrono::seconds(1));
      return kExitFailure;
    }
    joined = true;
    answers.Command(&world);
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
  publish(WorldStamp(world), true);
  e.truth_writer->WaitForAcks(std::chrono::seconds(2));
  const double wall = std::chrono::duration<double>(Steady::now() - started).count();
  SimResult result = world.Result();
  result.steps_per_s = wall > 0.0 ? result.steps / wall : 0.0;
  answers.Report(err);
  ReportWorld(command, *scenario, result, world.time(), out, err);
  return kExitOk;
}

}  // namespace corral
