// QoS presets of Corral's topics (docs/design.md, Formats): per-robot state
// (observations, estimates) best-effort and keep-last, with a deadline that
// flags a silent neighbour and a lifespan that discards stale samples; status
// and commands reliable; all with automatic liveliness on a lease, so a lost
// writer is noticed within that lease. Readers and writers of a topic take the
// same preset, which makes requested and offered QoS compatible.
#pragma once

#include <chrono>
#include <string>

#include <dds/dds.h>

namespace corral::net {

using std::chrono::milliseconds;

// Owns a dds_qos_t.
class Qos {
 public:
  Qos();
  ~Qos();
  Qos(Qos&& other) noexcept;
  Qos& operator=(Qos&& other) noexcept;
  Qos(const Qos&) = delete;
  Qos& operator=(const Qos&) = delete;
  const dds_qos_t* get() const { return qos_; }
  dds_qos_t* get() { return qos_; }

 private:
  dds_qos_t* qos_;
};

struct QosOptions {
  bool reliable = false;
  int history_depth = 1;  // keep-last samples per instance (robot)
  // Longest gap between samples of one instance before the reader's
  // requested-deadline-missed status fires; 0 = none.
  std::chrono::nanoseconds deadline = milliseconds(0);
  // Samples older than this (source stamp to now) are dropped; 0 = forever.
  std::chrono::nanoseconds lifespan = milliseconds(0);
  // Automatic liveliness lease: a writer silent (or dead) this long is lost.
  std::chrono::nanoseconds liveliness_lease = milliseconds(1000);
  // How long a reliable write may block on a full history.
  std::chrono::nanoseconds max_blocking = milliseconds(100);

  bool IsValid(std::string* error) const;
};

// Builds the QoS; precondition: options.IsValid().
Qos MakeQos(const QosOptions& options);

// Presets. Observations: camera frames at 10-30 Hz, a frame older than 0.5 s
// is of no use to the estimator, a neighbour silent for 0.2 s misses its
// deadline. Estimates alike. Status: reliable, latest per robot. Commands:
// reliable, latest per robot, stale after 0.2 s so a base never acts on an old
// command. World truth: reliable, latest. Camera images (for recording):
// reliable so a recorder loses none, keep-last so a slow one never blocks the
// robot's loop (the oldest unacknowledged frame is dropped instead).
QosOptions ObservationsQosOptions();
QosOptions EstimateQosOptions();
QosOptions StatusQosOptions();
QosOptions CommandQosOptions();
QosOptions WorldTruthQosOptions();
QosOptions CameraImageQosOptions();

}  // namespace corral::net
