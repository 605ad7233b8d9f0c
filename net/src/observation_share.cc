// A robot's share of the team's observations.
#include "corral/net/observation_share.h"

#include "corral/base/check.h"

namespace corral::net {
namespace {

// The filter's options of valid share options.
ObservationFilter::Options CheckedFilter(const ObservationShare::Options& options) {
  std::string why;
  CORRAL_CHECK(options.IsValid(&why), "valid observation share options");
  return options.filter;
}

}  // namespace

bool ObservationShare::Options::IsValid(std::string* error) const {
  if (!filter.IsValid(error)) return false;
  if (!(fault_drop >= 0.0 && fault_drop <= 1.0)) {
    *error = "fault_drop must be in [0, 1]";
    return false;
  }
  if (fault_delay.count() < 0) {
    *error = "fault_delay must be >= 0";
    return false;
  }
  return true;
}

ObservationShare::ObservationShare(Options options, const Endpoint<corral_Observations>& endpoint,
                                   std::ostream& err)
    : id_(options.id),
      delay_(options.fault_delay),
      endpoint_(endpoint),
      err_(err),
      filter_(CheckedFilter(options)),
      rng_(static_cast<uint64_t>(options.id)),
      drop_(options.fault_drop) {}

void ObservationShare::Queue(std::chrono::steady_clock::time_point captured,
                             const FrameDetections& own) {
  if (drop_(rng_)) {
    ++injected_drops_;
  } else {
    outgoing_.emplace_back(captured + delay_, own);
  }
}

void ObservationShare::Send() {
  std::string error;
  while (!outgoing_.empty() && outgoing_.front().first <= std::chrono::steady_clock::now()) {
    if (!message_.Assign(outgoing_.front().second, sent_++, &error) ||
        !endpoint_.writer().Write(message_.sample(), &error)) {
      err_ << "publishing frame " << outgoing_.front().second.stamp.count() << ": " << error
           << "\n";
    } else {
      ++published_;
    }
    outgoing_.pop_front();
  }
}

void ObservationShare::Exchange(std::chrono::nanoseconds now,
                                const std::function<void(const FrameDetections&)>& on_frame) {
  Send();
  endpoint_.reader().Take([&](const corral_Observations& s, const dds_sample_info_t& info) {
    liveness_.Observe(s.robot_id, info);
    if (!info.valid_data || s.robot_id == static_cast<uint32_t>(id_)) return;
    if (std::optional<FrameDetections> f = filter_.Accept(s, now)) {
      lost_.erase(f->observer);  // a restarted node is back
      on_frame(*f);
    }
  });
  for (uint32_t id : liveness_.Poll(endpoint_.reader().get())) {
    if (static_cast<int>(id) == id_) continue;
    lost_.insert(static_cast<int>(id));
    ever_lost_.insert(static_cast<int>(id));
  }
}

}  // namespace corral::net
