// Which robots a reader still hears.
#include "corral/net/liveness.h"

#include <algorithm>

namespace corral::net {

void RobotLiveness::Lose(uint32_t robot_id, std::vector<uint32_t>* lost) {
  if (writers_.erase(robot_id) > 0) lost->push_back(robot_id);
}

void RobotLiveness::Observe(uint32_t robot_id, const dds_sample_info_t& info) {
  if (info.instance_state == DDS_NOT_ALIVE_NO_WRITERS_INSTANCE_STATE ||
      info.instance_state == DDS_NOT_ALIVE_DISPOSED_INSTANCE_STATE) {
    Lose(robot_id, &lost_);
  } else if (info.valid_data) {
    writers_[robot_id] = info.publication_handle;
    lost_.erase(std::remove(lost_.begin(), lost_.end(), robot_id), lost_.end());
  }
}

std::vector<uint32_t> RobotLiveness::Poll(dds_entity_t reader) {
  std::vector<uint32_t> lost;
  lost.swap(lost_);
  dds_liveliness_changed_status_t status{};
  if (dds_get_liveliness_changed_status(reader, &status) == DDS_RETCODE_OK &&
      status.not_alive_count_change > 0) {
    for (auto it = writers_.begin(); it != writers_.end(); ++it) {
      if (it->second == status.last_publication_handle) {
        Lose(it->first, &lost);
        break;
      }
    }
  }
  std::vector<dds_instance_handle_t> matched(64);
  dds_return_t n = dds_get_matched_publications(reader, matched.data(), matched.size());
  if (n > static_cast<dds_return_t>(matched.size())) {
    matched.resize(static_cast<size_t>(n));
    n = dds_get_matched_publications(reader, matched.data(), matched.size());
  }
  if (n >= 0) {
    matched.resize(std::min(matched.size(), static_cast<size_t>(n)));
    std::vector<uint32_t> gone;
    for (const auto& [robot, handle] : writers_)
      if (std::find(matched.begin(), matched.end(), handle) == matched.end()) gone.push_back(robot);
    for (uint32_t robot : gone) Lose(robot, &lost);
  }
  return lost;
}

std::vector<uint32_t> RobotLiveness::alive_robots() const {
  std::vector<uint32_t> robots;
  for (const auto& [robot, handle] : writers_) robots.push_back(robot);
  return robots;
}

}  // namespace corral::net
