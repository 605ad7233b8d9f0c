// WorldTruth samples.
#include "corral/net/world_truth.h"

#include <algorithm>
#include <cmath>

#include "corral/base/check.h"

namespace corral::net {
namespace {

corral_EntityPose Entity(uint32_t id, const Pose2& pose) {
  return {id, pose.t.x(), pose.t.y(), pose.theta};
}

bool Finite(const corral_EntityPose& p) {
  return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.theta);
}

}  // namespace

void TruthMessage::Assign(Nanoseconds stamp, uint32_t seq, const Pose2& object,
                          const std::vector<std::pair<int, Pose2>>& robots, bool done) {
  CORRAL_CHECK(robots.size() <= 64, "at most 64 robots in a WorldTruth");
  robots_.clear();
  for (const auto& [id, pose] : robots) robots_.push_back(Entity(static_cast<uint32_t>(id), pose));
  sample_ = {};
  sample_.header.stamp_ns = stamp.count();
  sample_.header.robot_id = 0;
  sample_.header.seq = seq;
  sample_.robots._buffer = robots_.data();
  sample_.robots._length = static_cast<uint32_t>(robots_.size());
  sample_.robots._maximum = static_cast<uint32_t>(robots_.size());
  sample_.robots._release = false;
  sample_.object = Entity(0, object);
  sample_.done = done;
}

std::optional<TruthView> ReadTruth(const corral_WorldTruth& truth, const std::vector<int>& team,
                                   std::string* error) {
  auto fail = [&](const std::string& why) {
    *error = "world truth: " + why;
    return std::nullopt;
  };
  if (truth.header.robot_id != 0) return fail("header.robot_id: not the world's (0)");
  if (!Finite(truth.object)) return fail("object: pose not finite");
  if (truth.robots._length > 0 && !truth.robots._buffer) return fail("robots: malformed");
  TruthView v;
  v.stamp = Nanoseconds(truth.header.stamp_ns);
  v.seq = truth.header.seq;
  v.object = Pose2(truth.object.x, truth.object.y, truth.object.theta);
  v.done = truth.done;
  for (uint32_t i = 0; i < truth.robots._length; ++i) {
    const corral_EntityPose& r = truth.robots._buffer[i];
    const std::string name = "robot " + std::to_string(r.id);
    if (!team.empty() &&
        std::find(team.begin(), team.end(), static_cast<int>(r.id)) == team.end()) {
      return fail(name + ": not in the team");
    }
    if (!Finite(r)) return fail(name + ": pose not finite");
    if (!v.robots.emplace(static_cast<int>(r.id), Pose2(r.x, r.y, r.theta)).second) {
      return fail(name + ": listed twice");
    }
  }
  return v;
}

}  // namespace corral::net
