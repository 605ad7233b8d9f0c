// The simulator's ground truth on corral/world_truth: what `corral world`
// publishes once per control step, from which robots with a simulated camera
// render their own view and tools evaluate a run. No controller reads it.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "corral.h"
#include "corral/base/time.h"
#include "corral/control/geometry.h"

namespace corral::net {

// The world at `stamp`: the object and every robot (id, world pose). The
// sample points into this object: keep it alive until the write returns.
class TruthMessage {
 public:
  TruthMessage() = default;
  TruthMessage(const TruthMessage&) = delete;
  TruthMessage& operator=(const TruthMessage&) = delete;
  // Precondition: at most 64 robots (the IDL's bound).
  void Assign(Nanoseconds stamp, uint32_t seq, const Pose2& object,
              const std::vector<std::pair<int, Pose2>>& robots, bool done);
  const corral_WorldTruth& sample() const { return sample_; }

 private:
  corral_WorldTruth sample_{};
  std::vector<corral_EntityPose> robots_;
};

struct TruthView {
  Nanoseconds stamp{0};
  uint32_t seq = 0;
  Pose2 object;
  std::map<int, Pose2> robots;  // id -> world pose
  bool done = false;
};

// Nothing, with the field and reason in *error, for a sample not from the
// world (header robot 0), with a robot outside `team` (empty: any id) or
// listed twice, or a pose that is not finite.
std::optional<TruthView> ReadTruth(const corral_WorldTruth& truth, const std::vector<int>& team,
                                   std::string* error);

}  // namespace corral::net
