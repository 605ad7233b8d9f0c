// corral::ControllerOutput -> the IDL's RobotStatus and VelocityCommand (what
// a robot's controller is doing and commanding), and the checks a receiver
// (a neighbour, `corral monitor`) applies before trusting one.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "corral.h"
#include "corral/control/controller.h"

namespace corral::net {

// The status of robot `robot` at `stamp`: its mode, the margins with its
// left and right neighbours (eqs. 10-13), the active constraint and whether
// it knows where the goal is; mode STOPPED without a controller output (no
// object estimate yet). The sample points into this object: keep it alive
// until the write returns.
class StatusMessage {
 public:
  StatusMessage() = default;
  StatusMessage(const StatusMessage&) = delete;
  StatusMessage& operator=(const StatusMessage&) = delete;
  void Assign(int robot, Nanoseconds stamp, uint32_t seq, const ControllerOutput* output,
              bool goal_known);
  const corral_RobotStatus& sample() const { return sample_; }

 private:
  corral_RobotStatus sample_{};
  std::array<corral_NeighbourMargin, 2> margins_{};
};

// u_i of the output in the robot's frame [m/s]; zero without an output.
corral_VelocityCommand MakeCommand(int robot, Nanoseconds stamp, uint32_t seq,
                                   const ControllerOutput* output);

// A status as a receiver reads it.
struct StatusView {
  int robot = 0;
  Nanoseconds stamp{0};
  uint32_t seq = 0;
  const char* mode = "";                // "Enclose", "MaintainClosure", "GoToGoal" or "Stopped"
  std::optional<Mode> controller_mode;  // the same; nothing when Stopped
  std::vector<std::pair<int, double>> margins;  // (neighbour id, margin [m])
  int active_constraint = -1;
  bool closure_satisfied = false;
  int blocked_by = -1;      // the obstacle it holds still before (ControllerOutput::blocked_by)
  bool goal_known = false;  // false: it holds closure rather than carry
};

// Nothing, with the field and reason in *error, for a status whose key and
// header disagree, whose robot or neighbour is not in `team` (empty: any
// id), whose mode is unknown, whose margin is not finite or whose obstacle
// is not in `team`.
std::optional<StatusView> ReadStatus(const corral_RobotStatus& status, const std::vector<int>& team,
                                     std::string* error);

// A velocity command as a receiver (the simulator, a robot base) reads it.
struct CommandView {
  int robot = 0;
  Nanoseconds stamp{0};
  uint32_t seq = 0;
  Vec2 u = Vec2::Zero();  // robot frame [m/s]
  double omega = 0.0;     // [rad/s]
};

// Nothing, with the field and reason in *error, for a command whose key and
// header disagree, whose robot is not in `team` (empty: any id) or whose
// velocity is not finite.
std::optional<CommandView> ReadCommand(const corral_VelocityCommand& command,
                                       const std::vector<int>& team, std::string* error);

}  // namespace corral::net
