// QoS presets of Corral's topics.
#include "corral/net/qos.h"

#include <utility>

#include "corral/net/entity.h"

namespace corral::net {

Qos::Qos() : qos_(dds_create_qos()) {}
Qos::~Qos() {
  if (qos_) dds_delete_qos(qos_);
}
Qos::Qos(Qos&& other) noexcept : qos_(std::exchange(other.qos_, nullptr)) {}
Qos& Qos::operator=(Qos&& other) noexcept {
  if (this != &other) {
    if (qos_) dds_delete_qos(qos_);
    qos_ = std::exchange(other.qos_, nullptr);
  }
  return *this;
}

bool QosOptions::IsValid(std::string* error) const {
  auto fail = [error](const char* message) {
    if (error) *error = message;
    return false;
  };
  if (history_depth < 1) return fail("history_depth must be >= 1");
  if (deadline.count() < 0) return fail("deadline must be >= 0 (0 = none)");
  if (lifespan.count() < 0) return fail("lifespan must be >= 0 (0 = forever)");
  if (liveliness_lease.count() <= 0) return fail("liveliness_lease must be > 0");
  if (reliable && max_blocking.count() < 0) return fail("max_blocking must be >= 0");
  return true;
}

Qos MakeQos(const QosOptions& o) {
  Qos qos;
  dds_qset_reliability(qos.get(),
                       o.reliable ? DDS_RELIABILITY_RELIABLE : DDS_RELIABILITY_BEST_EFFORT,
                       ToDds(o.max_blocking));
  dds_qset_durability(qos.get(), DDS_DURABILITY_VOLATILE);
  dds_qset_history(qos.get(), DDS_HISTORY_KEEP_LAST, o.history_depth);
  dds_qset_deadline(qos.get(), o.deadline.count() > 0 ? ToDds(o.deadline) : DDS_INFINITY);
  dds_qset_lifespan(qos.get(), o.lifespan.count() > 0 ? ToDds(o.lifespan) : DDS_INFINITY);
  dds_qset_liveliness(qos.get(), DDS_LIVELINESS_AUTOMATIC, ToDds(o.liveliness_lease));
  // A writer that goes away unregisters its robot rather than disposing it, so
  // readers see NOT_ALIVE_NO_WRITERS whether it left cleanly or died.
  dds_qset_writer_data_lifecycle(qos.get(), false);
  return qos;
}

QosOptions ObservationsQosOptions() {
  QosOptions o;
  o.reliable = false;
  o.history_depth = 4;  // the estimator's window may lag a few frames behind
  o.deadline = milliseconds(200);
  o.lifespan = milliseconds(500);
  o.liveliness_lease = milliseconds(1000);
  return o;
}

QosOptions EstimateQosOptions() {
  QosOptions o = ObservationsQosOptions();
  o.history_depth = 1;
  return o;
}

QosOptions StatusQosOptions() {
  QosOptions o;
  o.reliable = true;
  o.history_depth = 1;
  o.liveliness_lease = milliseconds(1000);
  return o;
}

QosOptions CommandQosOptions() {
  QosOptions o;
  o.reliable = true;
  o.history_depth = 1;
  o.deadline = milliseconds(200);
  o.lifespan = milliseconds(200);
  o.liveliness_lease = milliseconds(1000);
  return o;
}

QosOptions WorldTruthQosOptions() { return StatusQosOptions(); }

QosOptions CameraImageQosOptions() {
  QosOptions o = StatusQosOptions();
  o.history_depth = 8;
  return o;
}

}  // namespace corral::net
