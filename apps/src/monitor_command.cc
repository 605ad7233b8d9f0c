// `corral monitor`: a live view of a team on a DDS network, from what the
// robots publish: each robot's mode, closure, margins, observation rate, the
// age of its object orientation estimate (what widens its dT omega_max) and
// of its newest message; a robot silent for a second, or whose writers are
// gone, is marked lost.
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <deque>
#include <map>

#include "corral/apps/commands.h"
#include "corral/net/estimate.h"
#include "corral/net/loopback.h"
#include "corral/net/robot_endpoints.h"
#include "corral/net/status.h"
#include "corral/net/topics.h"
#include "json_writer.h"
#include "security_option.h"

namespace corral {
namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

using Clock = std::chrono::steady_clock;

struct RobotView {
  uint64_t observations = 0, statuses = 0, estimates = 0;
  std::deque<Clock::time_point> recent;  // observation arrivals, last 2 s
  Clock::time_point last;
  std::optional<net::StatusView> status;
  std::optional<net::EstimateView> estimate;
  bool writers_gone = false;
  // Of the newest orientation the robot's estimate holds [s]; NaN without one.
  double OrientationAge() const {
    if (!estimate || !estimate->object) return std::nan("");
    return ToSeconds(estimate->stamp - estimate->object_theta_stamp);
  }
  double Rate(Clock::time_point now) {
    while (!recent.empty() && now - recent.front() > std::chrono::seconds(2)) recent.pop_front();
    return recent.size() / 2.0;
  }
  bool Lost(Clock::time_point now) const {
    return writers_gone || now - last > std::chrono::seconds(1);
  }
};

std::string Table(std::map<int, RobotView>& robots, Clock::time_point now) {
  std::string s =
      "robot  mode             closure  margins [m]              obs [Hz]  theta age [s]  age "
      "[s]\n";
  char line[200];
  for (auto& [id, r] : robots) {
    std::string margins;
    if (r.status) {
      for (const auto& [n, m] : r.status->margins) {
        char b[40];
        std::snprintf(b, sizeof(b), "%s%d: %+.3f", margins.empty() ? "" : ", ", n, m);
        margins += b;
      }
    }
    std::snprintf(line, sizeof(line), "%-6d %-16s %-8s %-24s %8.1f  %13.2f  %7.2f%s\n", id,
                  r.status ? r.status->mode : "-",
                  r.status ? (r.status->closure_satisfied ? "yes" : "no") : "-", margins.c_str(),
                  r.Rate(now), r.OrientationAge(),
                  std::chrono::duration<double>(now - r.last).count(), r.Lost(now) ? "  LOST" : "");
    s += line;
    if (r.status && r.status->controller_mode && !r.status->goal_known) {
      // Caged but no goal estimate: it holds closure rather than carry.
      s.insert(s.size() - 1, "  NO GOAL");
    }
    if (r.status && r.status->blocked_by >= 0) {
      // Ahead of the team, the body of a lost robot: it holds still, caged.
      std::string held = "  HELD before robot ";
      held += std::to_string(r.status->blocked_by);
      s.insert(s.size() - 1, held);
    }
  }
  return s;
}

// Robot id's line of --json at `now` (its rate forgets what is older).
std::string RobotJson(int id, RobotView& r, Clock::time_point now) {
  JsonWriter j;
  j.BeginObject()
      .Key("robot")
      .Int(id)
      .Key("observations")
      .Int(static_cast<long long>(r.observations));
  j.Key("statuses").Int(static_cast<long long>(r.statuses));
  j.Key("estimates").Int(static_cast<long long>(r.estimates));
  j.Key("orientation_age_s").Number(r.OrientationAge());
  j.Key("obs_rate_hz").Number(r.Rate(now));
  j.Key("mode").String(r.status ? r.status->mode : "");
  j.Key("closure").Bool(r.status && r.status->closure_satisfied);
  j.Key("blocked_by").Int(r.status ? r.status->blocked_by : -1);
  j.Key("goal_known").Bool(r.status && r.status->goal_known);
  j.Key("lost").Bool(r.Lost(now)).EndObject();
  return j.str();
}

}  // namespace

int RunMonitor(const MonitorCommand& command, std::ostream& out, std::ostream& err) {
  using namespace corral::net;
  std::string error;
  std::optional<Credentials> credentials;
  if (!LoadCredentials(command.security, kMonitorIdentity, command.domain, &credentials, err)) {
    return kExitRefused;
  }
  // Destroyed in the reverse of their creation: the readers first.
  std::optional<Domain> domain;
  std::optional<Participant> participant = JoinDomain(
      command.domain, command.loopback_tag, &domain, &error, credentials ? &*credentials : nullptr);
  std::optional<TeamReaders> team =
      participant ? TeamReaders::Open(*participant, {}, &error) : std::nullopt;
  std::optional<WaitSet> waitset = team ? WaitSet::Create(*participant, &error) : std::nullopt;
  if (!waitset || !waitset->Attach(team->observations().condition(), 1, &error) ||
      !waitset->Attach(team->status().condition(), 2, &error) ||
      !waitset->Attach(team->estimates().condition(), 3, &error)) {
    err << "DDS: " << error << "\n";
    return kExitFailure;
  }
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  const bool tty = ::isatty(STDOUT_FILENO) && !command.json;
  std::map<int, RobotView> robots;
  uint64_t refused = 0;
  const Clock::time_point started = Clock::now();
  Clock::time_point drawn = started;
  while (!g_stop) {
    const Clock::time_point now = Clock::now();
    if (command.duration && now - started > std::chrono::duration<double>(*command.duration)) {
      break;
    }
    waitset->Wait(std::chrono::milliseconds(100));
    team->observations().Take(
        [&](const corral_Observations& s, const dds_sample_info_t& info) {
          RobotView& r = robots[static_cast<int>(s.robot_id)];
          if (info.instance_state != DDS_IST_ALIVE) r.writers_gone = true;
          if (!info.valid_data) return;
          r.writers_gone = false;
          ++r.observations;
          r.last = Clock::now();
          r.recent.push_back(r.last);
        },
        256);
    team->status().Take(
        [&](const corral_RobotStatus& s, const dds_sample_info_t& info) {
          if (!info.valid_data) return;
          std::optional<StatusView> v = ReadStatus(s, {}, &error);
          if (!v) {
            ++refused;
            return;
          }
          RobotView& r = robots[v->robot];
          ++r.statuses;
          r.status = std::move(v);
        },
        256);
    team->estimates().Take(
        [&](const corral_TeamEstimate& s, const dds_sample_info_t& info) {
          if (!info.valid_data) return;
          std::optional<EstimateView> v = ReadEstimate(s, {}, &error);
          if (!v) {
            ++refused;
            return;
          }
          RobotView& r = robots[v->robot];
          ++r.estimates;
          r.estimate = std::move(v);
        },
        256);
    if (!command.json && Clock::now() - drawn > std::chrono::milliseconds(tty ? 500 : 1000)) {
      drawn = Clock::now();
      out << (tty ? "\033[H\033[2J" : "") << Table(robots, drawn)
          << (refused ? std::to_string(refused) + " malformed status or estimate samples\n" : "")
          << std::flush;
    }
  }
  const Clock::time_point now = Clock::now();
  if (command.json) {
    for (auto& [id, r] : robots) out << RobotJson(id, r, now) << "\n";
  } else {
    out << Table(robots, now);
  }
  return kExitOk;
}

}  // namespace corral
