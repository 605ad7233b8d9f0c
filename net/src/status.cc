// RobotStatus and VelocityCommand samples.
#include "corral/net/status.h"

#include <algorithm>
#include <cmath>

namespace corral::net {
namespace {

corral_Header Header(int robot, Nanoseconds stamp, uint32_t seq) {
  corral_Header h{};
  h.stamp_ns = stamp.count();
  h.robot_id = static_cast<uint32_t>(robot);
  h.seq = seq;
  return h;
}

corral_ControlMode ModeOf(Mode mode) {
  switch (mode) {
    case Mode::kEnclose:
      return corral_MODE_ENCLOSE;
    case Mode::kMaintainClosure:
      return corral_MODE_MAINTAIN_CLOSURE;
    case Mode::kGoToGoal:
      return corral_MODE_GO_TO_GOAL;
  }
  return corral_MODE_STOPPED;
}

}  // namespace

void StatusMessage::Assign(int robot, Nanoseconds stamp, uint32_t seq,
                           const ControllerOutput* output, bool goal_known) {
  sample_ = {};
  sample_.robot_id = static_cast<uint32_t>(robot);
  sample_.header = Header(robot, stamp, seq);
  sample_.mode = output ? ModeOf(output->mode) : corral_MODE_STOPPED;
  sample_.active_constraint = -1;
  sample_.blocked_by = -1;
  sample_.goal_known = goal_known;
  sample_.margins._buffer = margins_.data();
  sample_.margins._maximum = static_cast<uint32_t>(margins_.size());
  sample_.margins._release = false;
  if (!output) return;
  uint32_t n = 0;
  for (const auto& [id, side] : {std::pair{output->left_id, &output->closure.left},
                                 std::pair{output->right_id, &output->closure.right}}) {
    if (id < 0) continue;
    margins_[n].robot_id = static_cast<uint32_t>(id);
    margins_[n].margin = side->value;
    ++n;
  }
  sample_.margins._length = n;
  sample_.active_constraint = output->closure.active().constraint;
  sample_.closure_satisfied = output->closure_achieved;
  sample_.blocked_by = output->blocked_by;
}

corral_VelocityCommand MakeCommand(int robot, Nanoseconds stamp, uint32_t seq,
                                   const ControllerOutput* output) {
  corral_VelocityCommand c{};
  c.robot_id = static_cast<uint32_t>(robot);
  c.header = Header(robot, stamp, seq);
  if (output) {
    c.vx = output->u.x();
    c.vy = output->u.y();
  }
  return c;
}

namespace {

bool Known(const std::vector<int>& team, uint32_t id) {
  return team.empty() || std::find(team.begin(), team.end(), static_cast<int>(id)) != team.end();
}

}  // namespace

std::optional<StatusView> ReadStatus(const corral_RobotStatus& status, const std::vector<int>& team,
                                     std::string* error) {
  auto fail = [&](const std::string& why) {
    *error = "status of robot " + std::to_string(status.robot_id) + ": " + why;
    return std::nullopt;
  };
  auto known = [&](uint32_t id) { return Known(team, id); };
  if (status.robot_id != status.header.robot_id) return fail("robot_id: differs from the header's");
  if (!known(status.robot_id)) return fail("robot_id: not in the team");
  StatusView v;
  v.robot = static_cast<int>(status.robot_id);
  v.stamp = Nanoseconds(status.header.stamp_ns);
  v.seq = status.header.seq;
  switch (status.mode) {
    case corral_MODE_ENCLOSE:
      v.mode = "Enclose";
      v.controller_mode = Mode::kEnclose;
      break;
    case corral_MODE_MAINTAIN_CLOSURE:
      v.mode = "MaintainClosure";
      v.controller_mode = Mode::kMaintainClosure;
      break;
    case corral_MODE_GO_TO_GOAL:
      v.mode = "GoToGoal";
      v.controller_mode = Mode::kGoToGoal;
      break;
    case corral_MODE_STOPPED:
      v.mode = "Stopped";
      break;
    default:
      return fail("mode: unknown value " + std::to_string(static_cast<int>(status.mode)));
  }
  if (status.margins._length > 2 || (status.margins._length > 0 && !status.margins._buffer)) {
    return fail("margins: malformed");
  }
  for (uint32_t i = 0; i < status.margins._length; ++i) {
    const corral_NeighbourMargin& m = status.margins._buffer[i];
    if (!known(m.robot_id))
      return fail("margins: robot " + std::to_string(m.robot_id) + " not in the team");
    if (!std::isfinite(m.margin)) return fail("margins: not finite");
    v.margins.emplace_back(static_cast<int>(m.robot_id), m.margin);
  }
  v.active_constraint = status.active_constraint;
  v.closure_satisfied = status.closure_satisfied;
  if (status.blocked_by != -1 &&
      (status.blocked_by < 0 || !known(static_cast<uint32_t>(status.blocked_by)))) {
    return fail("blocked_by: robot " + std::to_string(status.blocked_by) + " not in the team");
  }
  v.blocked_by = status.blocked_by;
  v.goal_known = status.goal_known;
  return v;
}

std::optional<CommandView> ReadCommand(const corral_VelocityCommand& command,
                                       const std::vector<int>& team, std::string* error) {
  auto fail = [&](const std::string& why) {
    *error = "command of robot " + std::to_string(command.robot_id) + ": " + why;
    return std::nullopt;
  };
  if (command.robot_id != command.header.robot_id) {
    return fail("robot_id: differs from the header's");
  }
  if (!Known(team, command.robot_id)) return fail("robot_id: not in the team");
  if (!std::isfinite(command.vx) || !std::isfinite(command.vy) || !std::isfinite(command.omega)) {
    return fail("velocity: not finite");
  }
  CommandView v;
  v.robot = static_cast<int>(command.robot_id);
  v.stamp = Nanoseconds(command.header.stamp_ns);
  v.seq = command.header.seq;
  v.u = Vec2(command.vx, command.vy);
  v.omega = command.omega;
  return v;
}

}  // namespace corral::net
