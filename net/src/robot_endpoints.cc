// The robot's and the listeners' endpoint bundles.
#include "corral/net/robot_endpoints.h"

#include "corral/net/status.h"

namespace corral::net {
namespace {

// The preset of T with `depth` samples per instance (0: the preset's).
template <class T>
QosOptions WithDepth(int depth) {
  QosOptions o = TopicTraits<T>::Qos();
  if (depth > 0) o.history_depth = depth;
  return o;
}

// *endpoint opened on `participant` with `role` and T's preset of `depth`
// samples (WithDepth); false with *error.
template <class T>
bool OpenInto(const Participant& participant, Role role, int depth,
              std::optional<Endpoint<T>>* endpoint, std::string* error) {
  *endpoint = Endpoint<T>::Open(participant, role, error, WithDepth<T>(depth));
  return endpoint->has_value();
}

}  // namespace

std::optional<RobotEndpoints> RobotEndpoints::Open(const Participant& participant, bool world_truth,
                                                   std::string* error) {
  RobotEndpoints e;
  if (!OpenInto(participant, Role::kReadWrite, 0, &e.observations_, error) ||
      !OpenInto(participant, Role::kReadWrite, 0, &e.status_, error) ||
      !OpenInto(participant, Role::kWrite, 0, &e.commands_, error) ||
      !OpenInto(participant, Role::kWrite, 0, &e.estimates_, error) ||
      (world_truth && !OpenInto(participant, Role::kRead, 0, &e.truth_, error)) ||
      !OpenInto(participant, Role::kWrite, 0, &e.images_, error)) {
    return std::nullopt;
  }
  return e;
}

bool RobotEndpoints::PublishControl(int robot, Nanoseconds stamp, uint32_t seq,
                                    const ControllerOutput* output, bool goal_known,
                                    std::string* error) const {
  StatusMessage status;
  status.Assign(robot, stamp, seq, output, goal_known);
  return status_->writer().Write(status.sample(), error) &&
         commands_->writer().Write(MakeCommand(robot, stamp, seq, output), error);
}

std::optional<TeamReaders> TeamReaders::Open(const Participant& participant,
                                             const TeamReadersOptions& options,
                                             std::string* error) {
  TeamReaders r;
  const int depth = options.history_depth;
  if ((options.world_truth && !OpenInto(participant, Role::kRead, depth, &r.truth_, error)) ||
      !OpenInto(participant, Role::kRead, depth, &r.observations_, error) ||
      !OpenInto(participant, Role::kRead, depth, &r.estimates_, error) ||
      !OpenInto(participant, Role::kRead, depth, &r.status_, error) ||
      (options.commands && !OpenInto(participant, Role::kRead, depth, &r.commands_, error)) ||
      (options.images &&
       !OpenInto(participant, Role::kRead, options.image_history_depth, &r.images_, error))) {
    return std::nullopt;
  }
  return r;
}

}  // namespace corral::net
