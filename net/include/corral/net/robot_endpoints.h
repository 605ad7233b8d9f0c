// The DDS endpoints Corral's tools open, each topic with its name and QoS
// preset from TopicTraits: Endpoint<T> (one topic with its writer, reader or
// both), RobotEndpoints (all one robot's node reads and writes) and
// TeamReaders (what a listener such as `corral monitor` or `corral record`
// reads of a team). The world's side of a simulated run is LockstepWorld
// (lockstep.h).
#pragma once

#include <optional>
#include <string>

#include "corral/base/check.h"
#include "corral/base/time.h"
#include "corral/control/controller.h"
#include "corral/net/entity.h"
#include "corral/net/topics.h"

namespace corral::net {

enum class Role { kWrite, kRead, kReadWrite };

// Topic T on one participant with a writer, a reader or both, each with
// `qos`. Move-only; the reader and writer are deleted before their topic.
template <class T>
class Endpoint {
 public:
  // Nothing, with the reason in *error, when DDS refuses the topic, the
  // writer or the reader (or `qos` is invalid).
  static std::optional<Endpoint> Open(const Participant& participant, Role role, std::string* error,
                                      const QosOptions& qos = TopicTraits<T>::Qos()) {
    std::optional<Topic<T>> topic = Topic<T>::Create(participant, error);
    if (!topic) return std::nullopt;
    Endpoint e(std::move(*topic));
    if (role != Role::kRead) {
      e.writer_ = Writer<T>::Create(participant, e.topic_, error, qos);
      if (!e.writer_) return std::nullopt;
    }
    if (role != Role::kWrite) {
      e.reader_ = Reader<T>::Create(participant, e.topic_, error, qos);
      if (!e.reader_) return std::nullopt;
    }
    return e;
  }

  // Preconditions: opened with a writer, a reader.
  const Writer<T>& writer() const {
    CORRAL_CHECK(writer_, "an endpoint opened to write");
    return *writer_;
  }
  const Reader<T>& reader() const {
    CORRAL_CHECK(reader_, "an endpoint opened to read");
    return *reader_;
  }

 private:
  explicit Endpoint(Topic<T> topic) : topic_(std::move(topic)) {}
  Topic<T> topic_;
  std::optional<Writer<T>> writer_;
  std::optional<Reader<T>> reader_;
};

// What one robot's node reads and writes: its detections out and its
// neighbours' in (corral/observations, written and read; a robot's liveness
// is its observation writer's, RobotLiveness on the reader), its status out
// and its teammates' in (corral/status, written and read), its estimate and
// velocity command out (corral/team_estimate, corral/cmd_vel), its camera
// frames out for a recorder (corral/camera) and, with a simulated camera,
// the world's truth in (corral/world_truth).
class RobotEndpoints {
 public:
  // Opened in that order on `participant`, which must outlive them; the
  // world truth only when `world_truth`. Nothing, with the reason in *error,
  // when DDS refuses one.
  static std::optional<RobotEndpoints> Open(const Participant& participant, bool world_truth,
                                            std::string* error);

  const Endpoint<corral_Observations>& observations() const { return *observations_; }
  const Endpoint<corral_RobotStatus>& status() const { return *status_; }
  const Endpoint<corral_VelocityCommand>& commands() const { return *commands_; }
  const Endpoint<corral_TeamEstimate>& estimates() const { return *estimates_; }
  const Endpoint<corral_CameraImage>& images() const { return *images_; }
  // Precondition: opened with the world truth.
  const Endpoint<corral_WorldTruth>& truth() const {
    CORRAL_CHECK(truth_, "robot endpoints opened with the world truth");
    return *truth_;
  }

  // Publishes robot `robot`'s status and velocity command of its frame at
  // `stamp` (mode Stopped and zero velocity without an output: no object
  // estimate yet). In a lockstep run this is the robot's answer to the
  // world's step at `stamp` (lockstep.h). False, with the reason in *error,
  // when either write fails.
  bool PublishControl(int robot, Nanoseconds stamp, uint32_t seq, const ControllerOutput* output,
                      bool goal_known, std::string* error) const;

 private:
  RobotEndpoints() = default;
  std::optional<Endpoint<corral_Observations>> observations_;
  std::optional<Endpoint<corral_RobotStatus>> status_;
  std::optional<Endpoint<corral_VelocityCommand>> commands_;
  std::optional<Endpoint<corral_TeamEstimate>> estimates_;
  std::optional<Endpoint<corral_WorldTruth>> truth_;
  std::optional<Endpoint<corral_CameraImage>> images_;
};

// What a listener reads of a team: observations, estimates and statuses,
// and on request the velocity commands, the world's truth and the camera
// frames.
struct TeamReadersOptions {
  // Samples kept per robot until taken; 0: the topics' presets (the latest).
  int history_depth = 0;
  bool commands = false;
  bool world_truth = false;
  bool images = false;
  int image_history_depth = 0;  // 0: the preset
};

class TeamReaders {
 public:
  // The readers on `participant`, which must outlive them. Nothing, with the
  // reason in *error, when DDS refuses one.
  static std::optional<TeamReaders> Open(const Participant& participant,
                                         const TeamReadersOptions& options, std::string* error);

  const Reader<corral_Observations>& observations() const { return observations_->reader(); }
  const Reader<corral_TeamEstimate>& estimates() const { return estimates_->reader(); }
  const Reader<corral_RobotStatus>& status() const { return status_->reader(); }
  // Preconditions: opened with them.
  const Reader<corral_VelocityCommand>& commands() const { return Opened(commands_).reader(); }
  const Reader<corral_WorldTruth>& truth() const { return Opened(truth_).reader(); }
  const Reader<corral_CameraImage>& images() const { return Opened(images_).reader(); }

 private:
  TeamReaders() = default;
  template <class T>
  static const Endpoint<T>& Opened(const std::optional<Endpoint<T>>& e) {
    CORRAL_CHECK(e, "team readers opened with this topic");
    return *e;
  }
  std::optional<Endpoint<corral_WorldTruth>> truth_;
  std::optional<Endpoint<corral_Observations>> observations_;
  std::optional<Endpoint<corral_TeamEstimate>> estimates_;
  std::optional<Endpoint<corral_RobotStatus>> status_;
  std::optional<Endpoint<corral_VelocityCommand>> commands_;
  std::optional<Endpoint<corral_CameraImage>> images_;
};

}  // namespace corral::net
