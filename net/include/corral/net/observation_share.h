// One robot's share of the team's detections on corral/observations: its own
// frames go out, some dropped and the rest held back when faults are injected
// (loss and delay where netem is not available); its neighbours' frames come
// in checked by an ObservationFilter and are handed on; the neighbours whose
// node is gone (liveliness lost, RobotLiveness) are its lost robots.
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <ostream>
#include <random>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "corral/net/liveness.h"
#include "corral/net/observations.h"
#include "corral/net/robot_endpoints.h"

namespace corral::net {

class ObservationShare {
 public:
  struct Options {
    int id = 0;  // this robot's
    // The team and how far ahead of the receiver's clock a frame may be.
    ObservationFilter::Options filter;
    double fault_drop = 0.0;                   // the chance a frame is not sent, in [0, 1]
    std::chrono::microseconds fault_delay{0};  // how long each frame is held back, >= 0
    // False, with the reason in *error, for a bad filter, drop chance or delay.
    bool IsValid(std::string* error) const;
  };

  // Over `endpoint` (observations written and read), which must outlive it;
  // a frame that cannot be sent is reported on `err` ("publishing frame
  // STAMP: reason"). The drops are drawn from a generator seeded with the
  // robot's id, so a run's drops repeat. Precondition: options.IsValid().
  ObservationShare(Options options, const Endpoint<corral_Observations>& endpoint,
                   std::ostream& err);

  // The robot's own frame, captured at `captured`, on its way out: dropped,
  // or sent at captured + fault_delay by a later Exchange.
  void Queue(std::chrono::steady_clock::time_point captured, const FrameDetections& own);
  // Sends the frames that are due, then hands each neighbour's frame that
  // arrived and passes the filter (`now` on the frames' clock) to
  // on_frame; a robot heard again is no longer lost, one whose writer is
  // gone becomes lost.
  void Exchange(std::chrono::nanoseconds now,
                const std::function<void(const FrameDetections&)>& on_frame);
  // Frames still held back.
  bool Pending() const { return !outgoing_.empty(); }

  const std::set<int>& lost() const { return lost_; }            // now
  const std::set<int>& ever_lost() const { return ever_lost_; }  // at any time
  const ObservationFilter& filter() const { return filter_; }    // what it received
  int published() const { return published_; }
  int injected_drops() const { return injected_drops_; }

 private:
  void Send();

  const int id_;
  const std::chrono::microseconds delay_;
  const Endpoint<corral_Observations>& endpoint_;
  std::ostream& err_;
  ObservationFilter filter_;
  RobotLiveness liveness_;
  std::set<int> lost_, ever_lost_;
  std::mt19937_64 rng_;
  std::bernoulli_distribution drop_;
  std::deque<std::pair<std::chrono::steady_clock::time_point, FrameDetections>> outgoing_;
  ObservationsMessage message_;
  int published_ = 0, injected_drops_ = 0;
  uint32_t sent_ = 0;
};

}  // namespace corral::net
