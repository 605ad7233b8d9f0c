// Both halves of the world/robot lockstep.
#include "corral/net/lockstep.h"

#include <algorithm>
#include <thread>

namespace corral::net {

bool LockstepWorld::Options::IsValid(std::string* error) const {
  std::vector<int> sorted = team;
  std::sort(sorted.begin(), sorted.end());
  if (team.empty() || team.size() > 64) {
    *error = "a lockstep team holds 1 to 64 robots, not " + std::to_string(team.size());
  } else if (std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end()) {
    *error = "robot " + std::to_string(*std::adjacent_find(sorted.begin(), sorted.end())) +
             " is in the team twice";
  } else if (join_timeout.count() < 0 || step_timeout.count() < 0 || resend.count() <= 0) {
    *error = "the timeouts must not be negative and the resend period must be positive";
  } else {
    return true;
  }
  return false;
}

LockstepWorld::LockstepWorld(Options options, Endpoint<corral_WorldTruth> truth,
                             Endpoint<corral_VelocityCommand> commands,
                             Endpoint<corral_RobotStatus> status, WaitSet waitset,
                             std::ostream& err)
    : options_(std::move(options)),
      truth_(std::move(truth)),
      commands_(std::move(commands)),
      status_(std::move(status)),
      waitset_(std::move(waitset)),
      err_(&err),
      answers_(options_.team.size()) {}

std::optional<LockstepWorld> LockstepWorld::Open(const Participant& participant, Options options,
                                                 std::ostream& err, std::string* error) {
  std::string why;
  CORRAL_CHECK(options.IsValid(&why), "valid lockstep options");
  auto truth = Endpoint<corral_WorldTruth>::Open(participant, Role::kWrite, error);
  auto commands = truth ? Endpoint<corral_VelocityCommand>::Open(participant, Role::kRead, error)
                        : std::nullopt;
  auto status =
      commands ? Endpoint<corral_RobotStatus>::Open(participant, Role::kRead, error) : std::nullopt;
  auto waitset = status ? WaitSet::Create(participant, error) : std::nullopt;
  if (!waitset || !waitset->Attach(commands->reader().condition(), 1, error) ||
      !waitset->Attach(status->reader().condition(), 2, error)) {
    return std::nullopt;
  }
  return LockstepWorld(std::move(options), std::move(*truth), std::move(*commands),
                       std::move(*status), std::move(*waitset), err);
}

void LockstepWorld::Publish(Nanoseconds stamp, const Pose2& object,
                            const std::vector<Pose2>& robots, bool done) {
  CORRAL_CHECK(robots.size() == options_.team.size(), "a pose for every team robot");
  std::vector<std::pair<int, Pose2>> poses;
  for (size_t i = 0; i < robots.size(); ++i) poses.emplace_back(options_.team[i], robots[i]);
  TruthMessage truth;
  truth.Assign(stamp, seq_++, object, poses, done);
  std::string error;
  if (!truth_.writer().Write(truth.sample(), &error)) *err_ << "publishing: " << error << "\n";
}

void LockstepWorld::Take(Nanoseconds stamp) {
  commands_.reader().Take([&](const corral_VelocityCommand& s, const dds_sample_info_t& info) {
    liveness_.Observe(s.robot_id, info);
    if (!info.valid_data) return;
    std::string why;
    const std::optional<CommandView> c = ReadCommand(s, options_.team, &why);
    if (!c) {
      ++refused_[static_cast<int>(s.robot_id)];
    } else if (c->stamp == stamp) {
      received_[c->robot].command = true;
      received_[c->robot].u = c->u;
    }
  });
  status_.reader().Take([&](const corral_RobotStatus& s, const dds_sample_info_t& info) {
    if (!info.valid_data) return;
    std::string why;
    const std::optional<StatusView> v = ReadStatus(s, options_.team, &why);
    if (!v) {
      ++refused_[static_cast<int>(s.robot_id)];
    } else if (v->stamp == stamp) {
      received_[v->robot].status = true;
      received_[v->robot].mode = v->controller_mode;
      received_[v->robot].closure = v->closure_satisfied;
    }
  });
  for (uint32_t id : liveness_.Poll(commands_.reader().get())) lost_.insert(static_cast<int>(id));
}

bool LockstepWorld::Answered(int id) const {
  const auto r = received_.find(id);
  return r != received_.end() && r->second.command && r->second.status;
}

std::vector<int> LockstepWorld::Waiting() {
  std::vector<int> waiting;
  for (int id : options_.team) {
    if (Answered(id)) lost_.erase(id);  // a restarted node is back
    if (!Answered(id) && (!joined_ || !lost_.count(id))) waiting.push_back(id);
  }
  return waiting;
}

void LockstepWorld::Settle() {
  for (size_t i = 0; i < options_.team.size(); ++i) {
    const int id = options_.team[i];
    Answer& a = answers_[i];
    if (!Answered(id)) {
      ++missed_[id];
      a.u.reset();
      continue;
    }
    const Received& r = received_.at(id);
    a.u = r.u;
    a.mode = r.mode.value_or(Mode::kEnclose);
    a.closure = r.closure;
  }
}

LockstepWorld::StepResult LockstepWorld::Step(Nanoseconds stamp, const Pose2& object,
                                              const std::vector<Pose2>& robots,
                                              const std::function<bool()>& stop) {
  using Steady = std::chrono::steady_clock;
  received_.clear();
  Publish(stamp, object, robots, false);
  const auto start = Steady::now();
  const auto deadline = start + (joined_ ? options_.step_timeout : options_.join_timeout);
  auto resent = start;
  StepResult result;
  for (;;) {
    Take(stamp);
    result.unanswered = Waiting();
    if (result.unanswered.empty() || stop() || Steady::now() > deadline) break;
    if (Steady::now() - resent > options_.resend) {
      Publish(stamp, object, robots, false);
      resent = Steady::now();
    }
    waitset_.Wait(std::chrono::milliseconds(5));
  }
  if (stop()) {
    result.outcome = Outcome::kStopped;
  } else if (!joined_ && !result.unanswered.empty()) {
    result.outcome = Outcome::kNotJoined;
  } else {
    joined_ = true;
    Settle();
  }
  return result;
}

void LockstepWorld::Finish(Nanoseconds stamp, const Pose2& object, const std::vector<Pose2>& robots,
                           std::chrono::milliseconds ack_timeout) {
  Publish(stamp, object, robots, true);
  truth_.writer().WaitForAcks(ack_timeout);
}

void LockstepWorld::Report(std::ostream& out) const {
  for (int id : options_.team) {
    const auto missed = missed_.find(id);
    const auto refused = refused_.find(id);
    const int m = missed == missed_.end() ? 0 : missed->second;
    const int r = refused == refused_.end() ? 0 : refused->second;
    if (m || r) {
      out << "robot " << id << ": " << m << " control step(s) without its command, " << r
          << " malformed sample(s) refused\n";
    }
  }
}

LockstepRobot::LockstepRobot(const RobotEndpoints& endpoints, std::vector<int> team)
    : endpoints_(endpoints), team_(std::move(team)) {}

bool LockstepRobot::WaitForTeam(std::chrono::milliseconds timeout,
                                const std::function<bool()>& go_on, std::string* why) const {
  const Writer<corral_Observations>& writer = endpoints_.observations().writer();
  const Reader<corral_Observations>& reader = endpoints_.observations().reader();
  const int team = static_cast<int>(team_.size());
  const auto met = [&] {
    return writer.MatchedReaders() >= team && reader.MatchedWriters() >= team;
  };
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (go_on() && std::chrono::steady_clock::now() < until && !met()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (met()) return true;
  *why = "observations matched to " + std::to_string(writer.MatchedReaders() - 1) + " and from " +
         std::to_string(reader.MatchedWriters() - 1) + " of " + std::to_string(team - 1) +
         " teammates";
  return false;
}

std::optional<TruthView> LockstepRobot::Poll() {
  std::optional<TruthView> newest;
  endpoints_.truth().reader().Take([&](const corral_WorldTruth& s, const dds_sample_info_t& info) {
    if (!info.valid_data) return;
    std::string why;
    std::optional<TruthView> v = ReadTruth(s, team_, &why);
    if (!v) {
      ++refused_;
      return;
    }
    if (v->stamp > last_ && (!newest || v->stamp > newest->stamp)) newest = std::move(v);
  });
  if (newest) last_ = newest->stamp;
  return newest;
}

}  // namespace corral::net
