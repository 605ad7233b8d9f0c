// The lockstep of a simulated run between `corral world` and the robots'
// `corral node --camera sim`, both halves here. For each control step the
// world publishes its truth at the step's stamp t on corral/world_truth
// (LockstepWorld::Step) and waits until every robot has answered with its
// status and velocity command stamped t (corral/status, corral/cmd_vel); only
// then does it step its physics, so a run is the same at any speed and a slow
// or paused robot makes the whole team wait. A robot takes the newest truth
// (LockstepRobot::Poll), renders its camera at t, runs its pipeline and
// answers (RobotEndpoints::PublishControl with stamp t).
//
// Joining: the first step waits for every robot up to the join timeout; a
// robot missing then makes it kNotJoined (`corral world` ends its run). Once
// joined, a step waits up to the step timeout and not for robots whose node
// is lost (liveliness, RobotLiveness); a robot that has not answered has no
// command (`corral world` stands it still) and its last mode stands.
// The truth is not kept for late joiners, so a step's truth is published
// again every `resend` while the world waits.
#pragma once

#include <chrono>
#include <functional>
#include <map>
#include <optional>
#include <ostream>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "corral/base/time.h"
#include "corral/control/controller.h"
#include "corral/net/liveness.h"
#include "corral/net/robot_endpoints.h"
#include "corral/net/status.h"
#include "corral/net/world_truth.h"

namespace corral::net {

class LockstepWorld {
 public:
  struct Options {
    std::vector<int> team;                          // robot ids, at most 64 (the truth's bound)
    std::chrono::milliseconds join_timeout{60000};  // the first step's wait
    std::chrono::milliseconds step_timeout{2000};   // every later step's
    std::chrono::milliseconds resend{200};          // the truth again while waiting
    // False, with the reason in *error, for an empty or too large team or a
    // timeout that is not positive.
    bool IsValid(std::string* error) const;
  };

  // What robot i answered at the last step.
  struct Answer {
    std::optional<Vec2> u;       // its command, robot frame [m/s]; nothing: it did not answer
    Mode mode = Mode::kEnclose;  // its last claimed mode (Enclose while Stopped or silent)
    bool closure = false;        // its last status's closure_satisfied (silent: kept)
  };

  enum class Outcome {
    kStep,       // step the physics with answers(); `unanswered` robots stand still
    kStopped,    // stop() asked for it while waiting
    kNotJoined,  // the first step: `unanswered` robots never answered
  };
  struct StepResult {
    Outcome outcome = Outcome::kStep;
    std::vector<int> unanswered;  // robots waited for that did not answer in time
  };

  // The world's truth writer and its readers of the robots' commands and
  // statuses on `participant`, which must outlive them; a truth that cannot
  // be written is reported on `err` ("publishing: reason"), which must
  // outlive it too. Nothing, with the reason in *error, when DDS refuses an
  // endpoint. Precondition: options.IsValid().
  static std::optional<LockstepWorld> Open(const Participant& participant, Options options,
                                           std::ostream& err, std::string* error);

  // Publishes the world at `stamp` (the object and every team robot's world
  // pose, in team order) and waits for the answers to it, calling stop()
  // between waits of at most 5 ms. Precondition: `robots` holds the team.
  StepResult Step(Nanoseconds stamp, const Pose2& object, const std::vector<Pose2>& robots,
                  const std::function<bool()>& stop);
  // Per team robot, in team order, its answer to the last kStep.
  const std::vector<Answer>& answers() const { return answers_; }
  bool joined() const { return joined_; }

  // Publishes the world's last state at `stamp` (done: no robot renders it)
  // and waits up to `ack_timeout` for the robots' readers to have it.
  void Finish(Nanoseconds stamp, const Pose2& object, const std::vector<Pose2>& robots,
              std::chrono::milliseconds ack_timeout);

  // One line per robot that missed steps or sent malformed samples.
  void Report(std::ostream& out) const;

 private:
  struct Received {
    bool command = false, status = false;
    Vec2 u = Vec2::Zero();
    std::optional<Mode> mode;  // nothing while Stopped
    bool closure = false;
  };
  LockstepWorld(Options options, Endpoint<corral_WorldTruth> truth,
                Endpoint<corral_VelocityCommand> commands, Endpoint<corral_RobotStatus> status,
                WaitSet waitset, std::ostream& err);
  void Publish(Nanoseconds stamp, const Pose2& object, const std::vector<Pose2>& robots, bool done);
  void Take(Nanoseconds stamp);
  bool Answered(int id) const;
  std::vector<int> Waiting();
  void Settle();

  Options options_;
  Endpoint<corral_WorldTruth> truth_;
  Endpoint<corral_VelocityCommand> commands_;
  Endpoint<corral_RobotStatus> status_;
  WaitSet waitset_;  // on the command and status readers
  std::ostream* err_;
  uint32_t seq_ = 0;
  bool joined_ = false;
  RobotLiveness liveness_;  // of the command writers
  std::set<int> lost_;
  std::map<int, Received> received_;  // at the current stamp
  std::map<int, int> missed_, refused_;
  std::vector<Answer> answers_;
};

// A robot's half: the team met before the first step, then the world's
// truths as they come. Over endpoints opened with the world truth
// (RobotEndpoints::Open), which must outlive it.
class LockstepRobot {
 public:
  LockstepRobot(const RobotEndpoints& endpoints, std::vector<int> team);

  // Waits until this robot's observation writer and reader have matched
  // every teammate's, its own included, so that its first frames reach
  // them: the world steps as soon as every robot answers, and discovery
  // (under DDS Security, seconds on a loaded machine) may be slower than
  // that. Gives up after `timeout` or when go_on() returns false; then
  // false, with *why saying how many matched ("observations matched to 1
  // and from 2 of 2 teammates").
  bool WaitForTeam(std::chrono::milliseconds timeout, const std::function<bool()>& go_on,
                   std::string* why) const;

  // The newest world instant published since the last one handed out
  // (stamps only increase; a resend is not new), or nothing. Truths that
  // fail ReadTruth against the team are refused and counted.
  std::optional<TruthView> Poll();
  int refused() const { return refused_; }

 private:
  const RobotEndpoints& endpoints_;
  std::vector<int> team_;
  Nanoseconds last_{-1};
  int refused_ = 0;
};

}  // namespace corral::net
